// skl task add | list | show | rm: tasks written by hand (an engineer's tests for a skill, no LLM).
#include <algorithm>
#include <filesystem>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/rollout.h"
#include "engine/oracle.h"
#include "engine/skills.h"
#include "engine/tasks.h"
#include "repo_format/json_io.h"
#include "runtime/runtime.h"
#include "sim/account.h"

namespace skl::cli {
namespace {

namespace fs = std::filesystem;

struct TaskOptions {
  std::string skill, instruction, scene, code, message, id;
  std::vector<std::string> checks;
  std::uint64_t seed = 0;
  double time_limit = 120;
  bool json = false;
};

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

int run_task_add(const TaskOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto skill = engine::resolve_skill(*repo, {o.skill, ""});
  if (!skill) return report(skill.error());
  auto scene = load_scene(o.scene, &*repo, o.seed);
  if (!scene) return report(scene.error());
  auto code = read_input_file(o.code);
  if (!code) return report(code.error());
  if (code->find_first_not_of(" \t\r\n") == std::string::npos)
    return report(Error::invalid("the task code in '" + o.code + "' is empty"));
  for (const auto& c : o.checks)
    if (auto st = engine::validate_check(c, *scene); !st) return report(st.error());
  auto tip = engine::resolve_commit(*repo, "");
  if (!tip) return report(tip.error());
  auto sources = engine::skill_sources(*repo, *tip);
  if (!sources) return report(sources.error());

  runtime::RolloutRequest rq;
  rq.scene = *scene;
  rq.task = {"", o.code == "-" ? "<stdin>" : fs::path(o.code).filename().string(), *code};
  for (const auto& s : *sources) rq.skills.push_back({s.name, format::skill_source_path(s.name), s.source});
  rq.limits.wall_sec = o.time_limit;
  rq.seed = o.seed;
  if (!o.json) note("rolling the task out…");
  auto rt = runtime::Runtime::start();
  if (!rt) return report(rt.error());
  auto r = rt->run(rq);
  if (!r) return report(r.error());
  if (r->error)
    return report(Error::failed("the task was not added: " + error_text(*r->error),
                                "a task records behaviour that works; fix the code or the skill first"));
  std::vector<std::string> failing;
  for (const auto& c : o.checks) {
    auto res = engine::evaluate_check(c, r->final_scene);
    if (!res.ok) failing.push_back(res.text.empty() ? c : res.text);
  }
  if (!failing.empty()) {
    std::string list;
    for (const auto& f : failing) list += "\n  " + f;
    return report(Error::failed("the task was not added: its checks fail on its own rollout:" + list,
                                "a check must hold on the final scene the code produces"));
  }

  engine::NewTask nt;
  nt.skill = skill->name;
  nt.task.instruction = o.instruction;
  nt.task.scene = r->initial_scene;
  nt.task.code = *code;
  nt.task.final_scene = r->final_scene;
  nt.task.checks = o.checks;
  nt.task.seeds["rollout"] = static_cast<long long>(o.seed);
  nt.task.provenance = {{"source", "hand"}, {"command", "skl task add"}, {"skill_commit", *tip}};
  nt.message = o.message;
  nt.expected_tip = *tip;
  std::string id;
  auto c = engine::add_task(*repo, nt, &id);
  if (!c) return report(c.error());
  print_warnings(*repo);
  sim::Account acc = sim::account_of(r->initial_scene, r->final_scene);
  if (o.json) {
    out_json(format::Json{{"task", id}, {"skill", skill->name}, {"commit", c->commit}, {"subject", c->subject},
                          {"moved", acc.moved.size()}, {"checks", o.checks.size()}} );
    return 0;
  }
  out("[" + short_oid(c->commit, 7) + "] " + c->subject + "\n");
  out("task " + id + ": " + std::to_string(acc.moved.size()) + " object" + (acc.moved.size() == 1 ? "" : "s") + " moved, " +
      std::to_string(o.checks.size()) + " check" + (o.checks.size() == 1 ? "" : "s") + "; final scene recorded\n");
  return 0;
}

format::Json task_json(const engine::TaskEntry& t, bool full) {
  format::Json j = format::to_json(t.task);
  j["skill"] = t.skill_name;
  if (!full) {
    j.erase("scene");
    j.erase("final_scene");
    j.erase("code");
  }
  return j;
}

int run_task_list(const TaskOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  std::vector<std::string> problems;
  auto tasks = engine::list_tasks(*repo, "", &problems);
  if (!tasks) return report(tasks.error());
  if (!o.skill.empty()) {
    auto sk = engine::resolve_skill(*repo, {o.skill, ""});
    if (!sk) return report(sk.error());
    tasks->erase(std::remove_if(tasks->begin(), tasks->end(), [&](const auto& t) { return t.task.skill_id != sk->id; }),
                 tasks->end());
  }
  for (const auto& p : problems) warn("skipped " + p);
  if (o.json) {
    format::Json a = format::Json::array();
    for (const auto& t : *tasks) a.push_back(task_json(t, false));
    out_json(a);
    return 0;
  }
  std::string text;
  for (const auto& t : *tasks)
    text += t.task.id + "  " + (t.skill_name.empty() ? "(no skill)" : t.skill_name) + "  " + first_line(t.task.instruction) +
            (t.task.checks.empty() ? "" : "  [" + std::to_string(t.task.checks.size()) + (t.task.checks.size() == 1 ? " check]" : " checks]")) + "\n";
  if (tasks->empty()) note(o.skill.empty() ? "no tasks yet; add one with 'skl task add'" : "no tasks for " + o.skill);
  out(text);
  return 0;
}

int run_task_show(const TaskOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto t = engine::find_task(*repo, o.id);
  if (!t) return report(t.error());
  if (o.json) {
    out_json(task_json(*t, true));
    return 0;
  }
  std::string text = "task " + t->task.id + " of " + (t->skill_name.empty() ? "(no skill)" : t->skill_name) + "\n";
  text += "instruction: " + t->task.instruction + "\n";
  text += "created: " + t->task.created + "\n";
  text += "scene: " + std::to_string(t->task.scene.objects.size()) + " objects\n";
  if (t->task.final_scene) {
    auto lines = sim::account_lines(sim::account_of(t->task.scene, *t->task.final_scene), t->task.scene, *t->task.final_scene);
    text += "recorded outcome:\n";
    if (lines.empty()) text += "  nothing moved\n";
    for (const auto& l : lines) text += "  " + l + "\n";
  }
  if (!t->task.checks.empty()) {
    text += "checks:\n";
    for (const auto& c : t->task.checks) text += "  " + c + "\n";
  }
  text += "code:\n";
  for (size_t start = 0; start < t->task.code.size();) {
    size_t nl = t->task.code.find('\n', start);
    text += "  " + t->task.code.substr(start, nl == std::string::npos ? std::string::npos : nl - start) + "\n";
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  out(text);
  return 0;
}

int run_task_rm(const TaskOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto c = engine::remove_task(*repo, o.id, o.message);
  if (!c) return report(c.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"commit", c->commit}, {"subject", c->subject}});
  else out("[" + short_oid(c->commit, 7) + "] " + c->subject + "\n");
  return 0;
}

}  // namespace

void setup_task(CLI::App& app) {
  auto* task = app.add_subcommand("task", "Add, list, show and remove a skill's tasks (its regression tests)");
  task->require_subcommand(1);
  task->footer(
      "A task is an instruction, a scene, flat task code and the final scene its rollout produced\n"
      "(optionally checks over that scene). 'skl test' re-runs the tasks; 'skl teach' adds them on accept.\n"
      "Examples:\n"
      "  skl task add stack --instruction \"stack red on blue\" --scene \"1 red block, 1 blue block\" \\\n"
      "      --code stack_red.py --check \"on('red block', 'blue block')\"\n"
      "  skl task list stack\n"
      "  skl task show tk-3f2a\n"
      "  skl task rm tk-3f2a -m \"duplicate of tk-9c01\"");

  auto ao = std::make_shared<TaskOptions>();
  auto* add = add_command(*task, "add", "Roll task code out, record its final scene and commit it as an accepted task", ao,
                          run_task_add);
  add->add_option("SKILL", ao->skill, "The skill the task tests")->required();
  add->add_option("--instruction", ao->instruction, "What the task asks, in words")->required()->type_name("TEXT")->check(utf8_text());
  add->add_option("--scene", ao->scene, "A scene file, a saved scene's name or a spec such as \"3 red blocks\"")
      ->required()
      ->type_name("SCENE");
  add->add_option("--code", ao->code, "The flat task code ('-' = stdin)")->required()->type_name("FILE");
  add->add_option("--check", ao->checks,
                  "A predicate that must hold on the final scene, e.g. \"on('red block', 'blue block')\" (repeatable)")
      ->type_name("EXPR");
  add->add_option("--seed", ao->seed, "Seed of the rollout and of a spec scene's layout (default: 0)")->type_name("N");
  add->add_option("--time-limit", ao->time_limit, "Wall-clock limit of the rollout in seconds (default: 120)")
      ->type_name("SEC")
      ->check(CLI::PositiveNumber);
  add->add_option("-m,--message", ao->message, "Why: the commit body")->type_name("TEXT")->check(utf8_text());
  add->add_flag("--json", ao->json, "Print the task id and the commit as JSON");

  auto lo = std::make_shared<TaskOptions>();
  auto* list = add_command(*task, "list", "List the tasks (of one skill)", lo, run_task_list);
  list->add_option("SKILL", lo->skill, "Only this skill's tasks");
  list->add_flag("--json", lo->json, "Print the tasks (without scenes and code) as a JSON array");

  auto so = std::make_shared<TaskOptions>();
  auto* show = add_command(*task, "show", "Show a task: instruction, recorded outcome, checks and code", so, run_task_show);
  show->add_option("ID", so->id, "Task id or a unique prefix (tk-3f2a or 3f2a)")->required();
  show->add_flag("--json", so->json, "Print the whole task record as JSON");

  auto ro = std::make_shared<TaskOptions>();
  auto* rm = add_command(*task, "rm", "Remove a task (one commit; 'skl undo' brings it back)", ro, run_task_rm);
  rm->add_option("ID", ro->id, "Task id or a unique prefix")->required();
  rm->add_option("-m,--message", ro->message, "Why: the commit body")->type_name("TEXT")->check(utf8_text());
  rm->add_flag("--json", ro->json, "Print the commit as JSON");
}

}  // namespace skl::cli
