// skl demo [DIR]: a fresh repository in which a bundled, scripted teaching session is replayed
// offline: one skill taught over three tasks with corrections, a hint, a step back and an accept
// refused until a regression is fixed (the README's first command).
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/demo_files.h"
#include "cli/rollout.h"
#include "cli/settings.h"
#include "engine/files.h"
#include "engine/teach.h"
#include "engine/tasks.h"
#include "runtime/runtime.h"
#include "sim/scene_spec.h"

namespace skl::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* k_model = "scripted-demo";
constexpr const char* k_skill = "place_next_to";
constexpr const char* k_header =
    "def place_next_to(obj, ref, gap=0.01):\n"
    "    \"\"\"Put obj on the right of ref (larger y), leaving `gap` metres between them.\"\"\"\n";

struct DemoOptions {
  std::string dir, record;
  bool serve = false, no_open = false;
  int port = 0;
};

void say(const std::string& s) { out(s + "\n"); }
void step(const std::string& cmd) { out("\n" + colored("$ skl " + cmd, "\033[1m", globals().color_out) + "\n"); }

void summarize(const engine::Session& s) {
  const engine::Turn& t = s.turns.back();
  const engine::Candidate& c = t.current();
  say("  turn " + std::to_string(t.number) + " (" + t.event + ")" + (c.bug_fix.empty() ? "" : ", after an automatic bug fix"));
  for (const auto& a : c.rollout.account) say("    " + a);
  if (!c.rollout.ok) say("    error: " + c.rollout.error.substr(0, c.rollout.error.find('\n')));
  int pass = 0;
  for (const auto& p : t.prior) pass += p.result == "PASS";
  if (!t.prior.empty()) say("    earlier tasks: " + std::to_string(pass) + " of " + std::to_string(t.prior.size()) + " pass");
  for (const auto& p : t.prior)
    if (p.result != "PASS") say("      " + p.result + " " + p.task + ": " + p.reason);
}

int run_demo(const DemoOptions& o) {
  std::string dir = o.dir;
  std::error_code ec;
  if (dir.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "skl-demo.XXXXXX").string();
    if (!mkdtemp(tmpl.data())) return report(Error::environment("cannot create a temporary directory"));
    dir = tmpl;
  } else if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    return report(Error::invalid("'" + dir + "' is not empty", "give a new or empty directory, or none (a temporary one)"));
  }
  dir = fs::absolute(dir).lexically_normal().string();
  engine::OpContext ctx = op_context();
  ctx.identity = engine::Identity{"skl demo", "demo@skl.invalid"};
  auto repo = engine::Repo::init(dir, ctx);
  if (!repo) return report(repo.error());

  engine::LlmConfig config;
  if (!o.record.empty()) {
    auto c = llm_config();  // the scripted server of scripts/record-demo.sh
    if (!c) return report(c.error());
    config = *c;
    config.provider = "record";
    config.cassette = fs::absolute(o.record).string();
  } else {
    config.provider = "replay";
    config.cassette = repo->git_dir() + "skl/demo-cassette.jsonl";
    std::ofstream f(config.cassette, std::ios::trunc);
    for (const auto& file : demo_files())
      if (file.name == "cassette.jsonl") f << file.text;
    if (!f.flush()) return report(Error::environment("cannot write " + config.cassette));
  }
  config.model = k_model;
  auto llm = engine::LlmClient::create(config);
  if (!llm) return report(llm.error());
  auto rt = runtime::Runtime::start();
  if (!rt) return report(rt.error());
  engine::TeachContext tc;
  tc.llm = &*llm;
  tc.runtime = &*rt;
  engine::ensure_skl_dir(repo->workdir());
  tc.pictures_dir = dir + "/" + engine::k_session_pictures;

  say("skl demo: a fresh skill library in " + dir);
  say("The LLM's answers are replayed from a cassette of scripted answers written by the skl developers");
  say("(scripts/demo/), not a model's: everything else — prompts, retrieval, the simulator, the sandbox,");
  say("the regression gate and the history — is the real thing.");

  auto fail = [](const Error& e) { return report(e); };
  step("propose place_next_to --header header.py");
  if (auto c = engine::propose_skill(*repo, k_skill, k_header, "a skill for arranging blocks side by side"); !c) return fail(c.error());

  struct TaskSpec {
    const char* instruction;
    const char* scene;
    std::uint64_t seed;
  };
  const TaskSpec tasks[] = {{"put the red block right of the blue block", "1 red block, 1 blue block", 1},
                            {"put the green block right of the red block", "1 red block, 1 blue block, 1 green block", 2},
                            {"put the blue block right of the green block", "1 red block, 1 blue block, 1 green block", 3}};
  auto teach = [&](const TaskSpec& t) -> Result<engine::Session> {
    step(std::string("teach place_next_to --task \"") + t.instruction + "\" --scene \"" + t.scene + "\" --seed " + std::to_string(t.seed));
    SKL_TRY(format::Scene scene, sim::scene_from_spec(t.scene, t.seed));
    SKL_TRY(engine::Session s, engine::start_session(*repo, tc, k_skill, t.instruction, scene, t.seed));
    summarize(s);
    return s;
  };
  auto turn = [&](const std::string& cmd, const std::function<Result<engine::Session>()>& f) -> Status {
    step(cmd);
    SKL_TRY(engine::Session s, f());
    summarize(s);
    return ok();
  };
  auto accept = [&](bool expect_refusal) -> Status {
    step("accept");
    SKL_TRY(engine::AcceptResult a, engine::accept(*repo, tc, false));
    if (!a.failing.empty()) {
      say("  accept refused: " + std::to_string(a.failing.size()) + " earlier task" + (a.failing.size() == 1 ? " fails" : "s fail") + " with this version:");
      for (const auto& f : a.failing) say("    " + f.task + " \"" + f.instruction + "\": " + f.reason);
      if (!expect_refusal) return Error::failed("the demo's accept was refused unexpectedly");
      return ok();
    }
    if (expect_refusal) return Error::failed("the demo expected this accept to be refused");
    say("  [" + short_oid(a.commit.commit, 7) + "] " + a.commit.subject + "  (task " + a.task_id + ")");
    return ok();
  };

  // Task 1: a first attempt leaves too wide a gap; one correction.
  if (auto s = teach(tasks[0]); !s) return fail(s.error());
  if (auto st = turn("correct \"leave only a 1 cm gap\"", [&] { return engine::correct(*repo, tc, "leave only a 1 cm gap"); }); !st) return fail(st.error());
  if (auto st = accept(false); !st) return fail(st.error());
  // Task 2: the first attempt ignores the widths; a hint.
  if (auto s = teach(tasks[1]); !s) return fail(s.error());
  if (auto st = turn("hint \"use get_object_size for both widths\"", [&] { return engine::hint(*repo, tc, "use get_object_size for both widths"); }); !st)
    return fail(st.error());
  if (auto st = accept(false); !st) return fail(st.error());
  // Task 3: a worse second attempt, a step back, a regression refused, the fix.
  if (auto s = teach(tasks[2]); !s) return fail(s.error());
  if (auto st = turn("correct \"make the gap 3 cm\"", [&] { return engine::correct(*repo, tc, "make the gap 3 cm"); }); !st) return fail(st.error());
  if (auto st = turn("back 1", [&] { return engine::back(*repo, tc, 1); }); !st) return fail(st.error());
  if (auto st = turn("correct \"measure from the centres\"", [&] { return engine::correct(*repo, tc, "measure from the centres"); }); !st)
    return fail(st.error());
  if (auto st = accept(true); !st) return fail(st.error());
  if (auto st = turn("correct \"keep the half widths, the earlier tasks need them\"",
                     [&] { return engine::correct(*repo, tc, "keep the half widths, the earlier tasks need them"); });
      !st)
    return fail(st.error());
  if (auto st = accept(false); !st) return fail(st.error());

  step("log --oneline");
  std::fflush(stdout);
  std::string self = fs::read_symlink("/proc/self/exe", ec).string();
  std::string cmd = "'" + self + "' -C '" + dir + "' log --oneline";
  if (std::system(cmd.c_str()) != 0) return fail(Error::failed("skl log failed"));
  step("show place_next_to");
  std::fflush(stdout);
  if (std::system(("'" + self + "' -C '" + dir + "' show " + k_skill).c_str()) != 0) return fail(Error::failed("skl show failed"));
  say("\npictures of every turn (start, end, animation) are under " + dir + "/.skl/sessions/, e.g.");
  for (const auto& e : fs::recursive_directory_iterator(dir + "/.skl/sessions", ec))
    if (e.path().filename() == "rollout.gif") {
      say("  " + e.path().string());
      break;
    }
  say("\nexplore it: cd " + dir + " && skl log && git log --graph --oneline --all");
  if (!o.serve) return 0;
  // The workbench on the demo's repository: its turns replay in 3D, and a new task can be taught
  // from the page against the LLM the settings name (skl config; the demo's cassette is its own).
  say("\nthe workbench for it (Ctrl-C stops it):");
  std::fflush(stdout);
  return serve_workbench(dir, o.port, !o.no_open);
}

}  // namespace

void setup_demo(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  auto* cmd = add_command(app, "demo", "Replay a scripted teaching session in a fresh repository, offline", o, run_demo);
  cmd->add_option("DIR", o->dir, "Where the repository goes (new or empty; default: a temporary directory)");
  cmd->add_option("--record", o->record,
                  "Record the cassette instead, against the configured LLM (scripts/record-demo.sh)")
      ->type_name("CASSETTE");
  cmd->add_flag("--serve", o->serve, "Then open the demo's repository in the web workbench (skl serve) until Ctrl-C");
  cmd->add_option("--port", o->port, "With --serve: the workbench's port (default: any free one)")->type_name("N")->check(CLI::Range(0, 65535));
  cmd->add_flag("--no-open", o->no_open, "With --serve: print the workbench's URL only");
  cmd->footer("The answers are scripted (scripts/demo/), replayed by the replay provider; nothing goes to the network.");
}

}  // namespace skl::cli
