// The files of prompts/templates/, compiled into the binary by scripts/embed_files.cmake (so
// an installed skl needs no data directory and a prompt's version is fixed by the build).
#pragma once

#include <string_view>
#include <vector>

namespace skl::prompts {

struct EmbeddedTemplate {
  std::string_view name;  // file name in prompts/templates/, e.g. "actor.user.txt"
  std::string_view text;  // the file's bytes
};

// Sorted by name.
const std::vector<EmbeddedTemplate>& embedded_templates();

}  // namespace skl::prompts
