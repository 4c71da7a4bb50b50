// Files outside the history. Reading those that come from outside the repository (a cap_options
// memory, an evaluation suite): untrusted, so never through a symbolic link, only regular files,
// and never more than a bound whatever the file's size says (a /proc file has no end).
#pragma once

#include <cstddef>
#include <string>

#include "repo_format/result.h"

namespace skl::engine {

// The bytes of `path`; ErrorKind::invalid naming the path when it is a link, not a regular file,
// unreadable or larger than `max_bytes` ("<path> is larger than <what>").
Result<std::string> read_untrusted_file(const std::string& path, size_t max_bytes, const std::string& what);

// Writes `bytes` to PATH.tmp and renames it over `path`: a reader sees the old file or the whole
// new one. ErrorKind::environment naming the path when it cannot be written.
Status write_file_atomic(const std::string& path, const std::string& bytes);

// Creates WORKDIR/.skl/ (pictures, artifacts, the test cache's neighbours) with a .gitignore of
// '*', so what runs leave behind never shows up as a change to commit, with skl or with plain git.
void ensure_skl_dir(const std::string& workdir);

}  // namespace skl::engine
