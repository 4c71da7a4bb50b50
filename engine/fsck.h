// skl fsck and skl index rebuild: check the repository against itself.
#pragma once

#include <string>
#include <vector>

#include "engine/repo.h"

namespace skl::engine {

struct FsckReport {
  size_t commits = 0, trees = 0, blobs = 0;
  std::vector<std::string> problems;  // each one line, path or object first
  bool index_rebuilt = false;         // the index differed from history and was replaced
};
// Reads every object reachable from every ref, validates the records at every branch tip, and
// compares the index with one rebuilt from history.
Result<FsckReport> fsck(Repo& repo);

struct IndexStats {
  std::string path;
  int64_t commits = 0;
};
Result<IndexStats> rebuild_index(Repo& repo);
// The index's content as text (for tests: a rebuilt index equals the incremental one).
Result<std::string> dump_index(Repo& repo);

}  // namespace skl::engine
