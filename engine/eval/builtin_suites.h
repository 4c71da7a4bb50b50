// The case files of suites/ (suites/<name>/<case>.json), compiled into the binary by
// scripts/embed_files.cmake, so `skl eval tabletop-1` needs no data directory.
#pragma once

#include <string_view>
#include <vector>

namespace skl::engine {

struct EmbeddedSuiteFile {
  std::string_view name;  // "<suite>/<case>.json"
  std::string_view text;
};

// Sorted by name.
const std::vector<EmbeddedSuiteFile>& embedded_suite_files();

}  // namespace skl::engine
