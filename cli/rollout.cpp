#include "cli/rollout.h"

#include <filesystem>
#include <fstream>

#include "cli/common.h"
#include "engine/workdir.h"
#include "repo_format/json_io.h"
#include "sim/scene_spec.h"

namespace skl::cli {

namespace fs = std::filesystem;

namespace {
// A scene file that is not there: one word with a slash or a .json ending. Words with a slash in
// them ("the left/right halves") are a description, not a path.
bool looks_like_path(const std::string& arg) {
  return arg.find_first_of(" \t\n") == std::string::npos && (arg.find('/') != std::string::npos || arg.ends_with(".json"));
}
}  // namespace

Result<format::Scene> load_scene(const std::string& arg, engine::Repo* repo, std::uint64_t seed) {
  std::error_code ec;
  if (arg == "-" || fs::is_regular_file(arg, ec)) {
    SKL_TRY(std::string text, read_input_file(arg));
    SKL_TRY(format::Json j, format::parse_json(text, arg == "-" ? "<stdin>" : arg));
    return format::scene_from_json(j, arg == "-" ? "<stdin>" : arg);
  }
  // A saved scene may be named like a file ("two.json"); a path-like argument that is neither is
  // a missing file.
  auto named = engine::named_scene(repo, arg, seed);
  if (named || !looks_like_path(arg)) return named;
  return Error::not_found("no scene file '" + arg + "'", "give a scene file, a saved scene's name, or a spec such as \"3 red blocks\"");
}

Result<SceneArg> scene_arg(const std::string& arg, engine::Repo* repo, std::uint64_t seed) {
  std::error_code ec;
  if (arg == "-" || looks_like_path(arg) || fs::exists(arg, ec)) {
    SKL_TRY(format::Scene scene, load_scene(arg, repo, seed));
    return SceneArg{std::move(scene), false};
  }
  return engine::scene_or_words(repo, arg, seed);
}

Result<std::optional<engine::SceneSetup>> setup_words_scene(SceneArg& scene, engine::TeachContext& ctx, const std::string& words,
                                                            const std::string& instruction, std::uint64_t seed, bool quiet) {
  if (!scene.words) return std::optional<engine::SceneSetup>{};
  SKL_TRY(engine::SceneSetup su, engine::setup_scene(ctx, words, instruction, seed));
  scene.scene = su.scene;
  if (!quiet) note(scene_note(su));
  return std::optional<engine::SceneSetup>{std::move(su)};
}

std::string scene_note(const engine::SceneSetup& setup) {
  std::string x = "the scene, set up from your words" + (setup.spec.empty() ? std::string() : " as \"" + setup.spec + "\"") + ":";
  char b[160];
  for (const auto& o : setup.scene.objects) {
    std::snprintf(b, sizeof b, "\n  %s (%s%s%s) at (%.3f, %.3f, %.3f)", o.id.c_str(), o.type.c_str(), o.color.empty() ? "" : ", ",
                  o.color.c_str(), o.position[0], o.position[1], o.position[2]);
    x += b;
  }
  return x;
}

std::string error_text(const runtime::CodeError& e) {
  std::string what = e.kind == "syntax"  ? "the code does not compile"
                     : e.kind == "limit" ? "the rollout was stopped"
                     : e.kind == "exit"  ? "the code ended the rollout"
                     : e.kind == "crash" ? "the code crashed the interpreter"
                                         : "the code raised " + e.type;
  std::string s = what + ": " + e.message;
  if (e.kind == "syntax" && !e.file.empty())
    s += "\n  at " + e.file + " line " + std::to_string(e.line) + ", column " + std::to_string(e.column);
  for (auto it = e.frames.rbegin(); it != e.frames.rend(); ++it) {
    s += std::string(it == e.frames.rbegin() ? "\n  at " : "\n  called from ") + it->file + " line " +
         std::to_string(it->line) + (it->function == "<module>" ? "" : ", in " + it->function);
    if (!it->text.empty()) s += "\n      " + it->text;
  }
  return s;
}

}  // namespace skl::cli
