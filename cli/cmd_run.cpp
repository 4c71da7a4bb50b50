// skl run "INSTRUCTION" --scene SCENE: use the library without learning (SPEC §3): retrieve
// examples and skills, generate flat task code, roll it out; --save keeps a good result as an
// accepted task.
#include <csignal>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/rollout.h"
#include "cli/settings.h"
#include "engine/files.h"
#include "engine/teach.h"
#include "repo_format/json_io.h"
#include "runtime/runtime.h"

namespace skl::cli {
namespace {

struct RunOptions {
  std::string instruction, scene, hint;
  std::uint64_t seed = 0;
  bool save = false, json = false;
};

void on_sigint(int) { engine::llm_interrupt_flag().store(true); }

int run_run(const RunOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto scene = scene_arg(o.scene, &*repo, o.seed);
  if (!scene) return report(scene.error());
  auto config = llm_config();
  if (!config) return report(config.error());
  auto llm = engine::LlmClient::create(*config);
  if (!llm) return report(llm.error());
  auto rt = runtime::Runtime::start();
  if (!rt) return report(rt.error());
  engine::ensure_skl_dir(repo->workdir());
  engine::TeachContext ctx;
  ctx.llm = &*llm;
  ctx.runtime = &*rt;
  ctx.pictures_dir = repo->workdir() + ".skl/runs";
  ctx.progress = [&](const std::string& s) {
    if (!o.json) note(s);
  };
  std::signal(SIGINT, on_sigint);
  auto su = setup_words_scene(*scene, ctx, o.scene, o.instruction, o.seed, o.json);
  if (!su) {
    std::signal(SIGINT, SIG_DFL);
    return report(su.error());
  }
  std::optional<engine::SceneSetup> setup = std::move(*su);
  auto r = engine::run_instruction(*repo, ctx, o.instruction, scene->scene, o.seed, o.hint, setup ? &*setup : nullptr);
  std::signal(SIGINT, SIG_DFL);
  if (!r) return report(r.error());
  std::string task_id;
  std::optional<engine::CommitResult> saved;
  if (o.save) {
    auto c = engine::save_run(*repo, *r, &task_id);
    if (!c) return report(c.error());
    saved = *c;
  }
  print_warnings(*repo);
  if (o.json) {
    format::Json j = {{"instruction", r->instruction}, {"code", r->code}, {"ok", r->rollout.ok}, {"error", r->rollout.error},
                      {"account", r->rollout.account}, {"messages", r->rollout.messages}, {"pictures", r->rollout.pictures},
                      {"skills_offered", r->skills_offered}, {"skills_called", r->skills_called}, {"model", r->model},
                      {"prompt", r->prompt_sha}};
    if (saved) j["saved"] = {{"task", task_id}, {"commit", saved->commit}, {"subject", saved->subject}};
    if (setup) j["scene_setup"] = setup->transcript;
    out_json(j);
    return r->rollout.ok ? 0 : 1;
  }
  std::string x = "task: " + r->instruction + "\nskills offered:";
  for (const auto& s : r->skills_offered) x += " " + s;
  x += "\ncode:\n";
  for (size_t start = 0; start < r->code.size();) {
    size_t nl = r->code.find('\n', start);
    x += "  " + r->code.substr(start, nl == std::string::npos ? std::string::npos : nl - start) + "\n";
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  x += "what the robot did:\n";
  if (r->rollout.account.empty()) x += "  nothing moved\n";
  for (const auto& a : r->rollout.account) x += "  " + a + "\n";
  for (const auto& m : r->rollout.messages) x += "  robot says: " + m + "\n";
  if (!r->rollout.ok) x += "  error: " + r->rollout.error + "\n";
  if (r->rollout.pictures.size() == 3) x += "  pictures: " + r->rollout.pictures[0] + ", " + r->rollout.pictures[1] + ", " + r->rollout.pictures[2] + "\n";
  if (saved) x += "[" + short_oid(saved->commit, 7) + "] " + saved->subject + "  (task " + task_id + ")\n";
  out(x);
  return r->rollout.ok ? 0 : 1;
}

}  // namespace

void setup_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  auto* cmd = add_command(app, "run", "Use the library on an instruction: generate task code with the skills, roll it out", o, run_run);
  cmd->add_option("INSTRUCTION", o->instruction, "What to do, in words")->required()->check(utf8_text());
  cmd->add_option("--scene", o->scene, "A scene file, a saved scene's name, a spec such as \"3 red blocks\", or words for the task-setup prompt")->required()->type_name("SCENE");
  cmd->add_option("--hint", o->hint, "Skills or tasks to use (\"use place_next_to\")")->type_name("TEXT")->check(utf8_text());
  cmd->add_option("--seed", o->seed, "Seed of the rollout and of a spec scene's layout (default: 0)")->type_name("N");
  cmd->add_flag("--save", o->save, "Record a good result as an accepted task of the first skill the code calls");
  cmd->add_flag("--json", o->json, "Print the code, the rollout and what was saved as JSON");
  cmd->footer("No skill changes; nothing is committed without --save.\nExample:\n  skl run \"line up the blocks\" --scene \"3 red blocks\" --save");
}

}  // namespace skl::cli
