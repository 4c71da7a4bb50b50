// History queries: the event log (from the index) and diffs of skill sources.
#pragma once

#include <string>
#include <vector>

#include "engine/index.h"
#include "engine/repo.h"
#include "engine/skills.h"

namespace skl::engine {

struct LogRequest {
  std::string skill;   // a skill name: only events that changed it (across renames)
  std::string event;   // only this event kind
  std::string branch;  // default: the current branch
  size_t limit = 0;    // 0 = all
  bool with_body = true;
};

struct LogResult {
  std::vector<LogRow> rows;  // newest first
  std::string branch_ref;
  std::string head;          // tip of the branch
  int64_t commit_count = 0;  // commits in the index (for abbreviating ids)
};
Result<LogResult> log(Repo& repo, const LogRequest& req);

struct DiffLine {
  char origin;  // ' ', '+', '-'
  std::string content;
};
struct DiffHunk {
  std::string header;
  std::vector<DiffLine> lines;
};
struct SkillDiff {
  SkillVersion from, to;
  std::string from_path, to_path;  // skills/<name>.py on each side
  std::string patch;  // unified diff text
  std::vector<DiffHunk> hunks;
  size_t added = 0, removed = 0;
};
// `to` with an empty rev is the branch tip; `from` with an empty rev and `to` the tip means the
// version before the current one.
Result<SkillDiff> diff_skill(Repo& repo, const SkillRef& from, const SkillRef& to, bool from_previous);

}  // namespace skl::engine
