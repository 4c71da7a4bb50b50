// Reading the working tree the way skl writes it (engine/workdir.cpp): one path component at a
// time from the working tree's directory, never through a symbolic link, so a link put there by
// a pulled tree, another program or the user cannot make skl read a file elsewhere.
#pragma once

#include <optional>
#include <string>

#include "engine/repo.h"

namespace skl::engine {

// The content of `path` (relative to the working tree, '/'-separated, e.g. "scenes/two.json"):
// nullopt when there is no such file or the path has a component no tree may hold
// (format::path_component_problem); an invalid error naming the path when a directory on the way
// or the file itself is a symbolic link or not a plain file.
Result<std::optional<std::string>> read_working_file(const Repo& repo, const std::string& path);

}  // namespace skl::engine
