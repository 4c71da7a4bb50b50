// Shared by the commands that roll code out (exec, task add, test): where a scene comes from and
// how a code error reads.
#pragma once

#include <cstdint>
#include <string>

#include "engine/repo.h"
#include "repo_format/records.h"
#include "repo_format/result.h"
#include "runtime/runtime.h"

namespace skl::cli {

// A scene file, "-" (stdin), a saved scene's name (scenes/NAME.json, with a repository) or a
// compact spec ("3 red blocks, 1 zone"), laid out with `seed`.
Result<format::Scene> load_scene(const std::string& arg, engine::Repo* repo, std::uint64_t seed);

// Creates WORKDIR/.skl/ (pictures, artifacts) with a .gitignore of '*', so what runs leave behind
// never shows up as a change to commit, with skl or with plain git.
void ensure_skl_dir(const std::string& workdir);

// "the code raised NameError: …" with the failing lines, innermost last.
std::string error_text(const runtime::CodeError& e);

}  // namespace skl::cli
