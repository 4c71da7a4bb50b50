// Shared by the commands that roll code out (exec, task add, test): where a scene comes from and
// how a code error reads.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "engine/repo.h"
#include "engine/teach.h"
#include "repo_format/records.h"
#include "repo_format/result.h"
#include "runtime/runtime.h"

namespace skl::cli {

// A scene file, "-" (stdin), a saved scene's name (scenes/NAME.json, with a repository) or a
// compact spec ("3 red blocks, 1 zone"), laid out with `seed`.
Result<format::Scene> load_scene(const std::string& arg, engine::Repo* repo, std::uint64_t seed);

// What skl teach and skl run make of --scene, in this order: a scene file or "-", a saved
// scene's name, a compact spec; a text that looks like a spec but does not read
// (sim::looks_like_spec: "4 blu blocks") is load_scene's error; anything else is words for the
// task-setup prompt (`words` true, `scene` empty).
using SceneArg = engine::SceneChoice;
Result<SceneArg> scene_arg(const std::string& arg, engine::Repo* repo, std::uint64_t seed);

// "the scene, set up from your words: red_block (block, red) at (0.500, 0.000, 0.019), …", for
// stderr: what the task-setup prompt made of the words, before the first rollout.
std::string scene_note(const engine::SceneSetup& setup);

// When `scene` is words, sets it up through the task-setup prompt (engine::setup_scene) and says
// so on stderr unless `quiet`; the setup, to be recorded with the turn. Nothing when it is not.
Result<std::optional<engine::SceneSetup>> setup_words_scene(SceneArg& scene, engine::TeachContext& ctx, const std::string& words,
                                                            const std::string& instruction, std::uint64_t seed, bool quiet);

// "the code raised NameError: …" with the failing lines, innermost last.
std::string error_text(const runtime::CodeError& e);

}  // namespace skl::cli
