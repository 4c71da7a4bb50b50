// The files of scripts/demo/ that skl demo needs (its cassette), compiled into the binary by
// scripts/embed_files.cmake so the demo runs from an installed skl with no data directory.
#pragma once

#include <string_view>
#include <vector>

namespace skl::cli {

struct DemoFile {
  std::string_view name;  // e.g. "cassette.jsonl"
  std::string_view text;
};
const std::vector<DemoFile>& demo_files();

}  // namespace skl::cli
