// skl exec --scene SCENE --code FILE: run code on a scene in the sandboxed runtime, with the
// repository's skills, and say what happened (objects moved, relations made and broken,
// messages, errors with their skill or task line).
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/rollout.h"
#include "engine/skills.h"
#include "repo_format/json_io.h"
#include "runtime/runtime.h"
#include "sim/account.h"
#include "sim/pictures.h"
#include "sim/scene_spec.h"

namespace skl::cli {
namespace {

namespace fs = std::filesystem;

struct ExecOptions {
  std::string scene, code, render;
  std::vector<std::string> skills;
  double time_limit = 120;
  std::uint64_t memory_limit = 2048;
  std::uint64_t seed = 0;
  bool json = false;
};

// A scene file, a scene saved in the repository (scenes/NAME.json), or a compact spec.
format::Json yaw_scene_json(const format::Scene& s) {
  format::Json objects = format::Json::array();
  for (const auto& o : s.objects) {
    sim::Quat q = sim::quat_from_yaw(sim::yaw_of(sim::Quat(o.quaternion)));
    objects.push_back({{"id", o.id},
                       {"type", o.type},
                       {"color", o.color.empty() ? format::Json(nullptr) : format::Json(o.color)},
                       {"size", o.size},
                       {"position", o.position},
                       {"quaternion", q.array()}});
  }
  return objects;
}

format::Json error_json(const runtime::CodeError& e) {
  format::Json frames = format::Json::array();
  for (const auto& f : e.frames) frames.push_back({{"file", f.file}, {"line", f.line}, {"function", f.function}, {"text", f.text}});
  return {{"kind", e.kind}, {"type", e.type}, {"message", e.message}, {"file", e.file},
          {"line", e.line}, {"column", e.column}, {"frames", frames}};
}

int run_exec(const ExecOptions& o) {
  auto t0 = std::chrono::steady_clock::now();
  std::optional<engine::Repo> repo;
  // Outside a skl repository the code runs with the primitives only.
  if (auto r = open_repo()) repo.emplace(std::move(*r));
  else if (r.error().kind != ErrorKind::invalid) return report(r.error());
  else if (r.error().message.rfind("not a skl repository (or any parent", 0) != 0)
    note("no skills: " + r.error().message);

  auto scene = load_scene(o.scene, repo ? &*repo : nullptr, o.seed);
  if (!scene) return report(scene.error());
  auto code = read_input_file(o.code);
  if (!code) return report(code.error());

  runtime::RolloutRequest rq;
  rq.scene = *scene;
  rq.task = {"", o.code == "-" ? "<stdin>" : fs::path(o.code).filename().string(), *code};
  rq.limits.wall_sec = o.time_limit;
  rq.limits.memory_mb = o.memory_limit;
  rq.seed = o.seed;
  rq.trajectory = !o.render.empty();
  if (repo) {
    auto sources = engine::skill_sources(*repo);
    if (!sources) return report(sources.error());
    for (const auto& s : *sources) rq.skills.push_back({s.name, "skills/" + s.name + ".py", s.source});
  }
  for (const auto& name : o.skills) {
    if (!repo) return report(Error::invalid("--skill needs a skl repository", "run it inside one, or use -C DIR"));
    auto ref = engine::parse_skill_ref(name);
    if (!ref) return report(ref.error());
    auto v = engine::resolve_skill(*repo, *ref);
    if (!v) return report(v.error());
    auto it = std::find_if(rq.skills.begin(), rq.skills.end(), [&](const auto& s) { return s.name == v->name; });
    runtime::Source src{v->name, "skills/" + v->name + ".py", v->source};
    if (it != rq.skills.end()) *it = src;
    else rq.skills.push_back(src);
    rq.include.push_back(v->name);
  }
  if (repo) print_warnings(*repo);

  if (!o.json) note("starting the Python runtime…");
  auto rt = runtime::Runtime::start();
  if (!rt) return report(rt.error());
  auto r = rt->run(rq);
  if (!r) return report(r.error());
  double total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  sim::Account acc = sim::account_of(r->initial_scene, r->final_scene, &r->grasped);
  std::vector<std::string> rendered;
  if (!o.render.empty()) {
    std::error_code ec;
    fs::create_directories(o.render, ec);
    if (ec) return report(Error::environment("cannot create '" + o.render + "': " + ec.message()));
    const sim::Joints start_q = r->trajectory && !r->trajectory->frames.empty() ? r->trajectory->frames.front().joints : sim::home_joints();
    const sim::Joints end_q = r->trajectory && !r->trajectory->frames.empty() ? r->trajectory->frames.back().joints : sim::home_joints();
    std::string start = o.render + "/start.png", end = o.render + "/end.png", anim = o.render + "/rollout.gif";
    if (auto st = sim::write_picture(r->initial_scene, start_q, sim::View::perspective, start); !st) return report(st.error());
    if (auto st = sim::write_picture(r->final_scene, end_q, sim::View::perspective, end); !st) return report(st.error());
    rendered = {start, end};
    if (r->trajectory && !r->trajectory->frames.empty()) {
      if (auto st = sim::write_animation(r->initial_scene, *r->trajectory, anim); !st) return report(st.error());
      rendered.push_back(anim);
    }
  }

  if (o.json) {
    auto rel = [&](const std::vector<sim::Relation>& v, const format::Scene& s) {
      format::Json a = format::Json::array();
      for (const auto& x : v) a.push_back({{"kind", x.kind}, {"a", x.a}, {"b", x.b}, {"distance", x.distance}, {"text", sim::describe(x, s)}});
      return a;
    };
    format::Json moved = format::Json::array();
    for (const auto& m : acc.moved)
      moved.push_back({{"id", m.id},
                       {"from", m.from},
                       {"to", m.to},
                       {"distance", m.distance},
                       {"yaw_change_deg", m.yaw_change_deg},
                       {"tilt_deg", m.tilt_deg},
                       {"collateral", m.collateral}});
    format::Json j = {{"scene", o.scene},
                      {"final_scene", {{"objects", yaw_scene_json(r->final_scene)}}},
                      {"moved", moved},
                      {"made", rel(acc.made, r->final_scene)},
                      {"broken", rel(acc.broken, r->initial_scene)},
                      {"messages", r->messages},
                      {"output", r->output},
                      {"output_chars", r->output_chars},
                      {"warnings", r->warnings},
                      {"skills", r->skills},
                      {"error", r->error ? error_json(*r->error) : format::Json(nullptr)},
                      {"pictures", rendered},
                      {"timings", {{"wall_ms", r->wall_ms}, {"cpu_ms", r->cpu_ms}, {"sim_s", r->sim_time}, {"total_ms", total_ms}}}};
    out_json(j);
    return r->error ? 1 : 0;
  }

  char buf[200];
  std::snprintf(buf, sizeof buf, "%zu objects; %.1f s simulated, %.0f ms", r->initial_scene.objects.size(), r->sim_time, r->wall_ms);
  std::string text = "rollout of " + rq.task.file + " on " + (scene->name.empty() ? "'" + o.scene + "'" : "scene '" + scene->name + "'") +
                     " (" + buf + ")\n";
  if (!r->skills.empty()) {
    text += "skills:";
    for (const auto& s : r->skills) text += " " + s;
    text += "\n";
  }
  auto lines = sim::account_lines(acc, r->initial_scene, r->final_scene);
  if (lines.empty()) text += "nothing moved\n";
  for (const auto& l : lines) text += "  " + l + "\n";
  for (const auto& m : r->messages) text += "robot says: " + m + "\n";
  // The output without the say() lines, which are listed above.
  std::string printed;
  for (size_t start = 0; start < r->output.size();) {
    size_t nl = r->output.find('\n', start);
    std::string line = r->output.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    if (line.rfind("robot says: ", 0) != 0) printed += "  | " + line + "\n";
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  if (!printed.empty() || r->output_chars > r->output.size()) {
    text += "output:\n" + printed;
    if (r->output_chars > r->output.size())
      text += "  (" + std::to_string(r->output_chars - r->output.size()) + " more characters not kept)\n";
  }
  for (const auto& p : rendered) text += "wrote " + p + "\n";
  out(text);
  for (const auto& w : r->warnings) warn(w);
  if (r->error) return report(Error{ErrorKind::failed, error_text(*r->error), r->error->kind == "limit" ? "raise --time-limit or --memory-limit if the code needs more" : ""});
  return 0;
}

}  // namespace

void setup_exec(CLI::App& app) {
  auto o = std::make_shared<ExecOptions>();
  auto* cmd = add_command(app, "exec", "Run code on a scene in the sandboxed simulator, with the repository's skills", o, run_exec);
  cmd->add_option("--scene", o->scene, "A scene file, a saved scene's name, or a spec such as \"2 red blocks, 1 zone\"")->required();
  cmd->add_option("--code", o->code, "The task code to run (a Python file; - for stdin)")->required();
  cmd->add_option("--skill", o->skills, "Load this skill (NAME or NAME@REV) even if the code does not call it by name; "
                                        "NAME@REV runs that version")->take_all();
  cmd->add_flag("--json", o->json, "Print the final scene, messages, error and timings as JSON");
  cmd->add_option("--render", o->render, "Write start.png, end.png and rollout.gif into this directory");
  cmd->add_option("--time-limit", o->time_limit, "Wall-clock seconds the rollout may take (default 120)")->check(CLI::Range(0.01, 86400.0));
  cmd->add_option("--memory-limit", o->memory_limit, "Megabytes the code may allocate (default 2048)")->check(CLI::Range(16, 1 << 20));
  cmd->add_option("--seed", o->seed, "Seeds Python's random, numpy, and a scene spec's placement (default 0)");
  cmd->footer(
      "\nThe code runs in its own process: no network, no new processes, no writes outside a scratch\n"
      "directory, and the limits above. Exit status: 0 the code ran to its end, 1 it raised, crashed\n"
      "or hit a limit, 2 bad usage, 3 the runtime cannot start.\n\n"
      "Examples:\n"
      "  skl exec --scene two_blocks --code stack.py\n"
      "  skl exec --scene \"3 red blocks, 1 zone\" --code task.py --json\n"
      "  skl exec --scene table.json --code task.py --skill move_block@2 --render out/\n");
}

}  // namespace skl::cli
