#include "engine/testing.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "engine/index.h"
#include "engine/repo_impl.h"
#include "engine/tasks.h"
#include "repo_format/sha256.h"
#include "repo_format/message.h"
#include "runtime/identity.h"
#include "runtime/runtime.h"
#include "sim/pictures.h"
#include "sim/world.h"

namespace skl::engine {
namespace {

namespace fs = std::filesystem;
using format::Json;

constexpr const char* k_notes_ref = "refs/notes/skl-tests";

std::uint64_t mix(std::uint64_t x) {  // splitmix64's finaliser: trial seeds from a task's seed
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

Outcome outcome_from(std::string_view s) {
  for (Outcome o : {Outcome::pass, Outcome::fail, Outcome::flaky, Outcome::error, Outcome::skip})
    if (to_string(o) == s) return o;
  throw format::PathError{"$.result", "unknown result '" + std::string(s) + "'"};
}

Json verdict_json(const Verdict& v) {
  Json objects = Json::array();
  for (const auto& o : v.objects)
    objects.push_back({{"id", o.id}, {"matched", o.matched}, {"xy_error_mm", o.xy_error_mm}, {"z_error_mm", o.z_error_mm},
                       {"yaw_error_deg", o.yaw_error_deg}, {"ok", o.ok}, {"text", o.text}});
  Json checks = Json::array();
  for (const auto& c : v.checks) checks.push_back({{"expr", c.expr}, {"ok", c.ok}, {"text", c.text}});
  return {{"pass", v.pass},     {"reason", v.reason},         {"objects", objects},
          {"checks", checks},   {"collateral", v.collateral}, {"simulator", v.simulator}};
}

Verdict verdict_from(const Json& j) {
  Verdict v;
  v.pass = j.at("pass").get<bool>();
  v.reason = j.at("reason").get<std::string>();
  for (const auto& o : j.at("objects")) {
    ObjectDiagnostic d;
    d.id = o.at("id").get<std::string>();
    d.matched = o.at("matched").get<std::string>();
    d.xy_error_mm = o.at("xy_error_mm").get<double>();
    d.z_error_mm = o.at("z_error_mm").get<double>();
    d.yaw_error_deg = o.at("yaw_error_deg").get<double>();
    d.ok = o.at("ok").get<bool>();
    d.text = o.at("text").get<std::string>();
    v.objects.push_back(std::move(d));
  }
  for (const auto& c : j.at("checks"))
    v.checks.push_back({c.at("expr").get<std::string>(), c.at("ok").get<bool>(), c.at("text").get<std::string>()});
  v.collateral = j.at("collateral").get<std::vector<std::string>>();
  if (j.contains("simulator")) v.simulator = j.at("simulator").get<std::vector<std::string>>();
  return v;
}

// Written atomically: a killed run leaves the old entry or none, never half of one.
void write_file_atomic(const std::string& path, const std::string& text) {
  std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << text;
    if (!f.flush()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      return;  // a cache that cannot be written only costs time next run
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fs::remove(tmp, ec);
}

std::string one_line(std::string s) {
  if (auto nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
  return s;
}

std::string error_reason(const runtime::CodeError& e) {
  std::string what = e.kind == "syntax"  ? "the code does not compile"
                     : e.kind == "limit" ? "the rollout was stopped"
                     : e.kind == "exit"  ? "the code ended the rollout"
                     : e.kind == "crash" ? "the code crashed"
                                         : e.type;
  std::string s = what + ": " + one_line(e.message);
  if (!e.file.empty()) s += " (" + e.file + " line " + std::to_string(e.line) + ")";
  return s;
}

Json code_error_json(const runtime::CodeError& e) {
  return {{"kind", e.kind}, {"type", e.type}, {"message", e.message}, {"file", e.file}, {"line", e.line}};
}

// Everything a trial's outcome depends on, hashed: the task record, the sources of every skill
// the code can reach, the simulator's and the oracle's versions, what the runtime runs on (its
// build, Python, numpy and scipy) and the run's settings.
// The skills a task's code can reach: its own skill, the names the code uses, and what they call.
std::set<std::string> reachable(const format::Task& task, const std::map<std::string, std::string>& sources,
                                const std::map<std::string, std::vector<std::string>>& calls, const std::string& skill_name) {
  std::set<std::string> reach;
  std::vector<std::string> todo = referenced_names(task.code);
  todo.push_back(skill_name);
  while (!todo.empty()) {
    std::string n = todo.back();
    todo.pop_back();
    if (!sources.count(n) || !reach.insert(n).second) continue;
    if (auto it = calls.find(n); it != calls.end()) todo.insert(todo.end(), it->second.begin(), it->second.end());
  }
  return reach;
}

std::string cache_key(const format::Task& task, const std::map<std::string, std::string>& sources,
                      const std::map<std::string, std::vector<std::string>>& calls, const std::string& skill_name,
                      const TestOptions& o, const Tolerances& tol) {
  // Each source by the hash of its bytes: exact, and a source that is not UTF-8 (which JSON
  // cannot carry) is refused by run_tests with its file named, not by an exception here.
  Json skills = Json::object();
  for (const auto& n : reachable(task, sources, calls, skill_name)) skills[n] = format::sha256_hex(sources.at(n));
  static const std::string runtime = runtime::runtime_identity();
  Json key = {{"oracle", k_oracle_version},
              {"simulator", sim::k_simulator_version},
              {"runtime", runtime},
              {"task", format::to_json(task)},
              {"skills", skills},
              {"trials", o.trials},
              {"jitter", {o.jitter_mm, o.jitter_deg}},
              {"tolerances", {tol.xy_mm, tol.z_mm, tol.yaw_deg, tol.collateral_mm}},
              {"time_limit", o.time_limit_sec}};
  return format::sha256_hex(format::canonical(key));
}

Outcome combine(const std::vector<TrialResult>& trials, int& passed) {
  passed = 0;
  int skipped = 0, errors = 0;
  for (const auto& t : trials) {
    passed += t.outcome == Outcome::pass;
    skipped += t.outcome == Outcome::skip;
    errors += t.outcome == Outcome::error;
  }
  const int n = static_cast<int>(trials.size());
  if (passed == n) return Outcome::pass;
  if (skipped == n) return Outcome::skip;
  if (passed > 0) return Outcome::flaky;
  if (errors == n - skipped) return Outcome::error;
  return Outcome::fail;
}

Tolerances tolerances_of(RepoImpl& r, const git_tree* tree) {
  Tolerances tol;
  if (auto text = git::read_blob_at(r.raw(), tree, format::k_config_path)) {
    if (auto j = format::parse_json(*text, format::k_config_path)) {
      if (auto c = format::config_from_json(*j, format::k_config_path)) {
        tol.xy_mm = c->tolerance_xy_mm;
        tol.z_mm = c->tolerance_z_mm;
        tol.yaw_deg = c->tolerance_yaw_deg;
      }
    }
  }
  return tol;
}

}  // namespace

std::string_view to_string(Outcome o) {
  switch (o) {
    case Outcome::pass: return "PASS";
    case Outcome::fail: return "FAIL";
    case Outcome::flaky: return "FLAKY";
    case Outcome::error: return "ERROR";
    case Outcome::skip: return "SKIP";
  }
  return "?";
}

namespace {
int count_of(const std::vector<TaskResult>& v, std::initializer_list<Outcome> outcomes) {
  return static_cast<int>(std::count_if(v.begin(), v.end(), [&](const TaskResult& r) {
    return r.known_bad.empty() && std::find(outcomes.begin(), outcomes.end(), r.outcome) != outcomes.end();
  }));
}
}  // namespace

int TestRun::passed() const { return count_of(results, {Outcome::pass}); }
int TestRun::failed() const { return count_of(results, {Outcome::fail, Outcome::error}); }
int TestRun::flaky() const { return count_of(results, {Outcome::flaky}); }
int TestRun::skipped() const { return count_of(results, {Outcome::skip}); }
int TestRun::errors() const { return count_of(results, {Outcome::error}); }
int TestRun::known_bad() const {
  return static_cast<int>(std::count_if(results.begin(), results.end(), [](auto& r) { return !r.known_bad.empty(); }));
}

std::vector<std::string> with_callers(const std::map<std::string, std::vector<std::string>>& calls,
                                      const std::vector<std::string>& names) {
  std::set<std::string> out(names.begin(), names.end());
  for (bool grew = true; grew;) {
    grew = false;
    for (const auto& [caller, callees] : calls)
      if (!out.count(caller) && std::any_of(callees.begin(), callees.end(), [&](const std::string& c) { return out.count(c) > 0; }))
        grew = out.insert(caller).second || grew;
  }
  return {out.begin(), out.end()};
}

Json to_json(const TaskResult& r) {
  Json trials = Json::array();
  for (const auto& t : r.trial_results)
    trials.push_back({{"result", to_string(t.outcome)},
                      {"seed", t.seed},
                      {"reason", t.reason},
                      {"oracle", verdict_json(t.verdict)},
                      {"error", t.error ? *t.error : Json(nullptr)},
                      {"initial_scene", format::to_json(t.initial_scene)},
                      {"final_scene", format::to_json(t.final_scene)},
                      {"wall_ms", t.wall_ms}});
  return {{"task", r.task_id},   {"skill", r.skill},         {"skill_id", r.skill_id}, {"instruction", r.instruction},
          {"result", to_string(r.outcome)}, {"passed", r.passed}, {"trials", r.trials}, {"reason", r.reason},
          {"trial_results", trials}, {"cached", r.cached}, {"cache_key", r.cache_key}, {"rollout_ms", r.rollout_ms},
          {"pictures", r.pictures}, {"known_bad", r.known_bad.empty() ? Json(nullptr) : Json(r.known_bad)}};
}

Result<TaskResult> task_result_from_json(const Json& j) {
  try {
    TaskResult r;
    r.task_id = j.at("task").get<std::string>();
    r.skill = j.at("skill").get<std::string>();
    r.skill_id = j.at("skill_id").get<std::string>();
    r.instruction = j.at("instruction").get<std::string>();
    r.outcome = outcome_from(j.at("result").get<std::string>());
    r.passed = j.at("passed").get<int>();
    r.trials = j.at("trials").get<int>();
    r.reason = j.at("reason").get<std::string>();
    r.cached = j.at("cached").get<bool>();
    r.cache_key = j.at("cache_key").get<std::string>();
    r.rollout_ms = j.at("rollout_ms").get<double>();
    r.pictures = j.at("pictures").get<std::vector<std::string>>();
    for (const auto& t : j.at("trial_results")) {
      TrialResult tr;
      tr.outcome = outcome_from(t.at("result").get<std::string>());
      tr.seed = t.at("seed").get<std::uint64_t>();
      tr.reason = t.at("reason").get<std::string>();
      tr.verdict = verdict_from(t.at("oracle"));
      if (!t.at("error").is_null()) tr.error = t.at("error");
      tr.initial_scene = format::scene_from_json_at(t.at("initial_scene"), "$.initial_scene");
      tr.final_scene = format::scene_from_json_at(t.at("final_scene"), "$.final_scene");
      tr.wall_ms = t.at("wall_ms").get<double>();
      r.trial_results.push_back(std::move(tr));
    }
    return r;
  } catch (const format::PathError& e) {
    return Error::invalid("a cached test result does not read: " + e.path + ": " + e.message);
  } catch (const std::exception& e) {
    return Error::invalid(std::string("a cached test result does not read: ") + e.what());
  }
}

Json to_json(const TestRun& run) {
  Json tasks = Json::array();
  for (const auto& r : run.results) tasks.push_back(to_json(r));
  return {{"commit", run.commit},
          {"tasks", tasks},
          {"summary",
           {{"passed", run.passed()}, {"failed", run.failed()}, {"flaky", run.flaky()}, {"skipped", run.skipped()},
            {"errors", run.errors()}, {"known_bad", run.known_bad()}, {"total", run.results.size()}}},
          {"rollouts", run.rollouts},
          {"cached", run.cached},
          {"jobs", run.jobs},
          {"wall_ms", run.wall_ms},
          {"runtime_start_ms", run.runtime_start_ms},
          {"scope_skills", run.scope_skills},
          {"physics", run.physical ? "physical" : "recorded"}};
}

Result<TestRun> run_tests(Repo& repo, const TestOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.trials < 1 || o.trials > 1000) return Error::invalid("--trials must be between 1 and 1000");
  if (o.jitter_mm < 0 || o.jitter_deg < 0) return Error::invalid("--jitter takes non-negative millimetres and degrees");
  if (o.shard_count < 1 || o.shard_index < 1 || o.shard_index > o.shard_count)
    return Error::invalid("--shard I/N needs 1 <= I <= N");
  RepoImpl& r = repo.impl();
  TestRun run;
  SKL_TRY(run.commit, resolve_commit(repo, o.rev));
  git::Commit commit = git::lookup_commit(r.raw(), *git::parse_oid(run.commit));
  git::Tree tree = git::commit_tree(commit.get());
  const Tolerances tol = tolerances_of(r, tree.get());
  TreeSkills skills = r.read_skills(tree.get());

  std::map<std::string, std::string> sources;  // name → source, as the rollouts will see them
  for (const auto& f : skills.skills) sources[f.meta.name] = f.source;
  for (const auto& [name, src] : o.skill_sources) sources[name] = src;
  std::map<std::string, std::vector<std::string>> calls;
  for (const auto& [name, src] : sources)
    for (const auto& c : referenced_names(src))  // a skill passed as a value is a dependency too
      if (c != name && sources.count(c)) calls[name].push_back(c);

  std::vector<std::string> unreadable;  // "tasks/<id>.json: …", each a task that cannot be tested
  SKL_TRY(std::vector<TaskEntry> tasks, list_tasks(repo, o.tasks_rev.empty() ? run.commit : o.tasks_rev, &unreadable));
  // The skill a task belongs to, by id at the skills' revision (a rename keeps the id).
  for (auto& t : tasks)
    if (const SkillFile* f = skills.by_id(t.task.skill_id)) t.skill_name = f->meta.name;
  // Physical physics is the task without its recorded inertias: the cache key then names the
  // rollout that runs, and a task that records none is the same task under both.
  run.physical = o.physical;
  if (o.physical)
    for (auto& t : tasks)
      for (auto& obj : t.task.scene.objects) obj.inertia.reset();

  // ---- scope ----
  std::vector<const TaskEntry*> scope;
  if (!o.task.empty()) {
    SKL_TRY(TaskEntry one, find_task(repo, o.task, o.tasks_rev.empty() ? run.commit : o.tasks_rev));
    for (const auto& t : tasks)
      if (t.task.id == one.task.id) scope.push_back(&t);
    run.scope_skills = {one.skill_name};
  } else {
    std::vector<std::string> named;
    std::set<std::string> changed_tasks;
    for (const auto& n : o.skills) {
      if (!sources.count(n)) {
        std::string hint = "run 'skl status' to list the skills";
        return Error::not_found("no skill named '" + n + "'", hint);
      }
      named.push_back(n);
    }
    if (!o.changed_since.empty()) {
      SKL_TRY(std::string base, resolve_commit(repo, o.changed_since));
      git::Commit bc = git::lookup_commit(r.raw(), *git::parse_oid(base));
      git::Tree bt = git::commit_tree(bc.get());
      TreeSkills old_skills = r.read_skills(bt.get());
      for (const auto& [name, src] : sources) {
        const SkillFile* f = old_skills.by_name(name);
        if (!f || f->source != src) named.push_back(name);
      }
      SKL_TRY(auto old_tasks, list_tasks(repo, base));
      std::map<std::string, std::string> old_blobs;
      for (const auto& t : old_tasks) old_blobs[t.task.id] = t.blob;
      for (const auto& t : tasks)
        if (old_blobs[t.task.id] != t.blob) changed_tasks.insert(t.task.id);
    }
    const bool everything = o.skills.empty() && o.changed_since.empty();
    std::vector<std::string> closure = with_callers(calls, named);
    std::set<std::string> in(closure.begin(), closure.end());
    for (const auto& t : tasks)
      if (everything || in.count(t.skill_name) || changed_tasks.count(t.task.id)) scope.push_back(&t);
    if (everything)
      for (const auto& [name, src] : sources) in.insert(name);
    run.scope_skills.assign(in.begin(), in.end());
  }
  // Shards balance the recorded durations: every task in exactly one shard, whatever N, and every
  // machine computes the same split from the same note (shard_plan).
  if (o.shard_count > 1) {
    std::vector<std::string> ids;
    for (const TaskEntry* te : scope) ids.push_back(te->task.id);
    SKL_TRY(auto durations, recorded_durations(repo, run.commit));
    std::vector<int> plan = shard_plan(ids, durations, o.shard_count);
    std::vector<const TaskEntry*> mine;
    for (size_t i = 0; i < scope.size(); ++i)
      if (plan[i] == o.shard_index - 1) mine.push_back(scope[i]);
    scope = std::move(mine);
  }

  // A skill source that is not UTF-8 cannot be run (Python refuses it) nor hashed into a record:
  // the file is named before anything runs.
  for (const TaskEntry* te : scope)
    for (const auto& n : reachable(te->task, sources, calls, te->skill_name))
      if (std::string p = format::utf8_problem(sources.at(n), "'" + format::skill_source_path(n) + "'"); !p.empty())
        return Error::invalid(p, "fix the file and record it with 'skl edit " + n + " --file FILE'");

  // ---- the cache ----
  const std::string cache_dir = r.skl_dir + "test-cache/";
  std::error_code ec;
  fs::create_directories(cache_dir, ec);
  run.jobs = o.jobs > 0 ? o.jobs : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  run.results.resize(scope.size());
  std::vector<size_t> todo;
  int done = 0;
  for (size_t i = 0; i < scope.size(); ++i) {
    const TaskEntry& te = *scope[i];
    TaskResult& tr = run.results[i];
    tr.task_id = te.task.id;
    tr.skill = te.skill_name;
    tr.skill_id = te.task.skill_id;
    tr.instruction = te.task.instruction;
    tr.known_bad = te.task.known_bad;
    tr.cache_key = cache_key(te.task, sources, calls, te.skill_name, o, tol);
    if (o.use_cache) {
      std::ifstream f(cache_dir + tr.cache_key + ".json", std::ios::binary);
      if (f) {
        std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
        auto j = format::parse_json(text, "test cache");
        if (j) {
          auto cached = task_result_from_json(*j);
          if (cached && cached->task_id == tr.task_id) {
            cached->cached = true;
            cached->skill = tr.skill;  // names may have changed, the behaviour has not
            cached->instruction = tr.instruction;
            cached->known_bad = tr.known_bad;
            cached->pictures.clear();
            tr = std::move(*cached);
            ++run.cached;
            ++done;
            if (o.progress) o.progress(done, static_cast<int>(scope.size()), run.cached, tr.task_id);
            if (o.on_result) o.on_result(tr);
            continue;
          }
        }
      }
    }
    tr.trials = o.trials;
    tr.trial_results.resize(static_cast<size_t>(o.trials));
    todo.push_back(i);
  }

  // ---- the rollouts ----
  if (!todo.empty()) {
    const auto rt0 = std::chrono::steady_clock::now();
    SKL_TRY(runtime::Runtime rt, runtime::Runtime::start());
    run.runtime_start_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - rt0).count();
    struct Job {
      size_t task, trial;
    };
    std::vector<Job> jobs;
    for (size_t i : todo)
      for (size_t k = 0; k < static_cast<size_t>(o.trials); ++k) jobs.push_back({i, k});
    std::map<std::uint64_t, Job> running;
    std::vector<int> remaining(scope.size(), o.trials);
    size_t next = 0;
    const bool jitter = o.jitter_mm > 0 || o.jitter_deg > 0;
    Tolerances trial_tol = tol;
    // Under jitter an object that follows a moved reference may land up to the jitter away from
    // where it landed when the task was recorded: the match allows that much more.
    trial_tol.xy_mm += o.jitter_mm;
    trial_tol.yaw_deg += o.jitter_deg;
    auto submit = [&](const Job& jb) -> Status {
      const TaskEntry& te = *scope[jb.task];
      TrialResult& trial = run.results[jb.task].trial_results[jb.trial];
      std::uint64_t base = te.task.seeds.count("rollout") ? static_cast<std::uint64_t>(te.task.seeds.at("rollout")) : 0;
      trial.seed = jitter || jb.trial > 0 ? mix(base + jb.trial + 1) : base;
      runtime::RolloutRequest rq;
      rq.scene = jitter ? sim::perturb(te.task.scene, {o.jitter_mm, o.jitter_deg, 0}, trial.seed) : te.task.scene;
      trial.initial_scene = rq.scene;
      rq.task = {"", format::task_path(te.task.id), te.task.code};
      for (const auto& [name, src] : sources) rq.skills.push_back({name, format::skill_source_path(name), src});
      rq.limits.wall_sec = o.time_limit_sec;
      rq.seed = trial.seed;
      SKL_TRY(std::uint64_t ticket, rt.submit(rq));
      running[ticket] = jb;
      ++run.rollouts;
      return ok();
    };
    while (next < jobs.size() || !running.empty()) {
      // Runtime's destructor stops the rollouts still running.
      if (o.cancel && o.cancel->load()) return Error::failed("interrupted", "the run was stopped before every task finished");
      while (next < jobs.size() && static_cast<int>(running.size()) < run.jobs) SKL_TRY_STATUS(submit(jobs[next++]));
      SKL_TRY(auto finished, rt.wait_each(o.cancel));
      Job jb = running.at(finished.first);
      running.erase(finished.first);
      const TaskEntry& te = *scope[jb.task];
      TrialResult& trial = run.results[jb.task].trial_results[jb.trial];
      if (!finished.second) {
        const Error& e = finished.second.error();
        if (e.kind == ErrorKind::environment) return e;
        trial.outcome = e.kind == ErrorKind::invalid ? Outcome::skip : Outcome::error;
        trial.reason = e.message;
        trial.final_scene = trial.initial_scene;
      } else {
        const runtime::RolloutResult& res = *finished.second;
        trial.final_scene = res.final_scene;
        trial.wall_ms = res.wall_ms;
        if (res.error) {
          trial.outcome = Outcome::error;
          trial.reason = error_reason(*res.error);
          trial.error = code_error_json(*res.error);
          trial.verdict.collateral = collateral(trial.initial_scene, res.final_scene, res.grasped, tol.collateral_mm);
          trial.verdict.simulator = res.warnings;
        } else {
          const format::Scene* expected = te.task.final_scene ? &*te.task.final_scene : nullptr;
          if (!expected && te.task.checks.empty()) {
            trial.outcome = Outcome::fail;
            trial.reason = "the task records neither a final scene nor checks";
          } else {
            trial.verdict = judge(te.task.checks, expected, trial.initial_scene, res.final_scene, res.grasped, trial_tol);
            trial.verdict.simulator = res.warnings;
            trial.outcome = trial.verdict.pass ? Outcome::pass : Outcome::fail;
            trial.reason = trial.verdict.pass ? "" : trial.verdict.reason;
          }
        }
      }
      if (--remaining[jb.task] == 0) {
        TaskResult& tr = run.results[jb.task];
        tr.outcome = combine(tr.trial_results, tr.passed);
        tr.rollout_ms = 0;
        for (const auto& t : tr.trial_results) tr.rollout_ms += t.wall_ms;
        for (const auto& t : tr.trial_results)
          if (t.outcome != Outcome::pass) {
            tr.reason = t.reason;
            break;
          }
        if (tr.outcome == Outcome::flaky)
          tr.reason = std::to_string(tr.passed) + " of " + std::to_string(tr.trials) + " trials passed; " + tr.reason;
        write_file_atomic(cache_dir + tr.cache_key + ".json", format::canonical(to_json(tr)));
        ++done;
        if (o.progress) o.progress(done, static_cast<int>(scope.size()), run.cached, tr.task_id);
        if (o.on_result) o.on_result(tr);
      }
    }
  }

  // ---- pictures of failing tasks: expected (the recorded final scene) beside actual ----
  if (!o.artifacts_dir.empty()) {
    for (size_t i = 0; i < scope.size(); ++i) {
      TaskResult& tr = run.results[i];
      if (tr.outcome != Outcome::fail && tr.outcome != Outcome::flaky && tr.outcome != Outcome::error) {
        // Passing (or skipped) now: pictures of an earlier failure would only mislead.
        fs::remove_all(o.artifacts_dir + "/" + tr.task_id, ec);
        ec.clear();
        continue;
      }
      const TrialResult* bad = nullptr;
      for (const auto& t : tr.trial_results)
        if (t.outcome != Outcome::pass) {
          bad = &t;
          break;
        }
      if (!bad) continue;
      std::string dir = o.artifacts_dir + "/" + tr.task_id + "/";
      fs::create_directories(dir, ec);
      if (ec) return Error::environment("cannot create '" + dir + "': " + ec.message());
      const format::Scene& expected = scope[i]->task.final_scene ? *scope[i]->task.final_scene : scope[i]->task.scene;
      SKL_TRY_STATUS(sim::write_picture(expected, sim::home_joints(), sim::View::perspective, dir + "expected.png"));
      SKL_TRY_STATUS(sim::write_picture(bad->final_scene, sim::home_joints(), sim::View::perspective, dir + "actual.png"));
      tr.pictures = {dir + "expected.png", dir + "actual.png"};
    }
  }
  // A task record that does not read is not a task that passes: whatever skill it tests, it is an
  // ERROR of the run (so the accept gate and CI see it), named by its file. One task asked for by
  // id was found, so the others do not matter.
  if (o.task.empty())
    for (const std::string& problem : unreadable) {
      TaskResult tr;
      size_t json = problem.find(".json");
      tr.task_id = problem.rfind("tasks/", 0) == 0 && json != std::string::npos ? problem.substr(6, json - 6) : problem;
      tr.outcome = Outcome::error;
      tr.reason = "the task record does not read: " + problem;
      tr.trials = 1;
      TrialResult trial;
      trial.outcome = Outcome::error;
      trial.reason = tr.reason;
      tr.trial_results.push_back(std::move(trial));
      run.results.push_back(std::move(tr));
    }
  std::stable_sort(run.results.begin(), run.results.end(), [](const TaskResult& a, const TaskResult& b) {
    return a.skill != b.skill ? a.skill < b.skill : a.task_id < b.task_id;
  });
  run.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

Result<BisectResult> bisect(Repo& repo, const std::string& task, const std::string& good, const std::string& bad,
                            const std::function<void(const BisectProbe&)>& on_probe) {
  RepoImpl& r = repo.impl();
  BisectResult out;
  SKL_TRY(out.bad, resolve_commit(repo, bad));
  SKL_TRY(TaskEntry te, find_task(repo, task, out.bad));
  out.task_id = te.task.id;
  out.instruction = te.task.instruction;
  const std::string path = format::task_path(te.task.id);

  // The first-parent line from bad back to good (or to the commit that added the task).
  std::vector<std::string> line;  // newest first, bad included
  std::string good_hex;
  if (!good.empty()) {
    SKL_TRY(good_hex, resolve_commit(repo, good));
  }
  git_oid at = *git::parse_oid(out.bad);
  for (;;) {
    git::Commit c = git::lookup_commit(r.raw(), at);
    std::string hex = git::hex(at);
    if (hex == good_hex) break;
    if (good_hex.empty()) {
      git::Tree t = git::commit_tree(c.get());
      if (!git::blob_id_at(t.get(), path)) break;  // before the task existed: the one after it is good
    }
    line.push_back(hex);
    if (git_commit_parentcount(c.get()) == 0) {
      if (!good_hex.empty())
        return Error::invalid("--good " + good + " is not on the first-parent line of " + (bad.empty() ? "HEAD" : bad),
                              "give a commit that 'git log --first-parent --oneline' lists, older than the bad one");
      break;
    }
    at = *git_commit_parent_id(c.get(), 0);
  }
  if (good_hex.empty()) {
    if (line.empty()) return Error::invalid("task " + te.task.id + " does not exist at " + out.bad.substr(0, 10));
    good_hex = line.back();  // the commit that added the task: it passed then, by construction
    line.pop_back();
  }
  out.good = good_hex;
  std::reverse(line.begin(), line.end());  // oldest first; line.back() is bad
  out.candidates = static_cast<int>(line.size());
  if (line.empty()) return Error::invalid("good and bad are the same commit: nothing to bisect");

  auto probe = [&](const std::string& commit) -> Result<bool> {
    TestOptions o;
    o.rev = commit;
    o.tasks_rev = out.bad;
    o.task = te.task.id;
    o.jobs = 1;
    SKL_TRY(TestRun run, run_tests(repo, o));
    if (run.results.empty()) return Error::invalid("task " + te.task.id + " is not in scope at " + commit.substr(0, 10));
    const TaskResult& tr = run.results.front();
    git::Commit c = git::lookup_commit(r.raw(), *git::parse_oid(commit));
    BisectProbe p{commit, format::parse_message(git_commit_message(c.get())).subject, tr.outcome, tr.reason, tr.cached};
    out.probes.push_back(p);
    if (on_probe) on_probe(p);
    return tr.outcome == Outcome::pass;
  };
  SKL_TRY(bool good_passes, probe(out.good));
  if (!good_passes)
    return Error::failed("task " + te.task.id + " does not pass at the good commit " + out.good.substr(0, 10) + ": " +
                             out.probes.back().reason,
                         "give an older --good REV where it passes");
  SKL_TRY(bool bad_passes, probe(out.bad));
  if (bad_passes)
    return Error::failed("task " + te.task.id + " passes at " + out.bad.substr(0, 10) + ": nothing to bisect",
                         "give a --bad REV where it fails");
  // Invariant: line[lo] passes (lo = -1: good), line[hi] fails.
  long lo = -1, hi = static_cast<long>(line.size()) - 1;
  while (hi - lo > 1) {
    long mid = lo + (hi - lo) / 2;
    SKL_TRY(bool passes, probe(line[static_cast<size_t>(mid)]));
    (passes ? lo : hi) = mid;
  }
  out.first_bad = line[static_cast<size_t>(hi)];
  git::Commit c = git::lookup_commit(r.raw(), *git::parse_oid(out.first_bad));
  format::CommitMessage m = format::parse_message(git_commit_message(c.get()));
  out.subject = m.subject;
  out.body = m.body;
  for (const auto& [k, v] : m.trailers)
    if (k == format::k_trailer_event) out.event = v;
  return out;
}

Status record_results(Repo& repo, const TestRun& run) {
  RepoImpl& r = repo.impl();
  Json tasks = Json::object();
  // "ms": the task's rollout time, what later shards balance on (shard_plan).
  for (const auto& t : run.results)
    tasks[t.task_id] = {{"skill", t.skill},   {"result", to_string(t.outcome)}, {"reason", t.reason},
                        {"passed", t.passed}, {"trials", t.trials},             {"ms", std::llround(t.rollout_ms)}};
  Json note = {{"format_version", 1},
               {"commit", run.commit},
               {"oracle", k_oracle_version},
               {"simulator", sim::k_simulator_version},
               {"tasks", tasks},
               {"summary", to_json(run).at("summary")}};
  const std::string text = format::canonical(note);
  git_oid target = *git::parse_oid(run.commit);
  return r.write_op("test-record", "test --record " + run.commit.substr(0, 10), [&](Writer& w) -> Status {
    auto parent_oid = r.ref_target(k_notes_ref);
    git::Commit parent;
    if (parent_oid) parent = git::lookup_commit(r.raw(), *parent_oid);
    git::Signature sig = r.signature();
    git_oid notes_commit, notes_blob;
    int rc = git_note_commit_create(&notes_commit, &notes_blob, r.raw(), parent.get(), sig.get(), sig.get(), &target,
                                    text.c_str(), 1);
    if (rc < 0) return git::error_from(rc, ErrorKind::failed, "cannot write the test note");
    return w.set_ref(k_notes_ref, notes_commit, parent_oid, "skl test --record");
  });
}

Result<std::optional<Json>> recorded_results(Repo& repo, const std::string& rev) {
  RepoImpl& r = repo.impl();
  SKL_TRY(std::string hex, resolve_commit(repo, rev));
  git_oid target = *git::parse_oid(hex);
  git_note* note = nullptr;
  int rc = git_note_read(&note, r.raw(), k_notes_ref, &target);
  if (rc == GIT_ENOTFOUND) return std::optional<Json>{};
  if (rc < 0) return git::error_from(rc, ErrorKind::failed, "cannot read the test note");
  std::string text = git_note_message(note);
  git_note_free(note);
  SKL_TRY(Json j, format::parse_json(text, "the test note of " + hex.substr(0, 10)));
  return std::optional<Json>{std::move(j)};
}

Result<std::map<std::string, double>> recorded_durations(Repo& repo, const std::string& commit, int depth) {
  RepoImpl& r = repo.impl();
  std::map<std::string, double> out;
  git::Commit c = git::lookup_commit(r.raw(), *git::parse_oid(commit));
  for (int i = 0; i < depth && c; ++i) {
    char hex[GIT_OID_HEXSZ + 1];
    git_oid_tostr(hex, sizeof hex, git_commit_id(c.get()));
    SKL_TRY(std::optional<Json> note, recorded_results(repo, hex));
    if (note && note->contains("tasks") && (*note)["tasks"].is_object()) {
      bool any = false;
      for (const auto& [id, t] : (*note)["tasks"].items())
        if (t.is_object() && t.contains("ms") && t["ms"].is_number() && t["ms"].get<double>() >= 0) {
          out.emplace(id, t["ms"].get<double>());
          any = true;
        }
      if (any) return out;  // the nearest note that records durations
    }
    if (git_commit_parentcount(c.get()) == 0) break;
    git_commit* parent = nullptr;
    if (git_commit_parent(&parent, c.get(), 0) != 0) break;
    c = git::Commit(parent);
  }
  return out;
}

std::vector<int> shard_plan(const std::vector<std::string>& ids, const std::map<std::string, double>& durations, int shards) {
  std::vector<int> plan(ids.size(), 0);
  if (shards <= 1) return plan;
  // A task not timed yet counts as the median of those that were (1 when none was).
  std::vector<double> known;
  for (const auto& id : ids)
    if (auto it = durations.find(id); it != durations.end()) known.push_back(it->second);
  double fallback = 1;
  if (!known.empty()) {
    std::sort(known.begin(), known.end());
    fallback = std::max(1.0, known[known.size() / 2]);
  }
  std::vector<size_t> order(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) order[i] = i;
  auto cost = [&](size_t i) {
    auto it = durations.find(ids[i]);
    return it == durations.end() ? fallback : std::max(1.0, it->second);
  };
  // Longest first, each to the shard with the least so far (the lowest index on a tie): the same
  // split on every machine, within the longest task of the best.
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    double ca = cost(a), cb = cost(b);
    return ca != cb ? ca > cb : ids[a] < ids[b];
  });
  std::vector<double> load(static_cast<size_t>(shards), 0);
  for (size_t i : order) {
    size_t best = 0;
    for (size_t k = 1; k < load.size(); ++k)
      if (load[k] < load[best]) best = k;
    plan[i] = static_cast<int>(best);
    load[best] += cost(i);
  }
  return plan;
}

double worst_error_mm(const TaskResult& r) {
  double worst = 0;
  for (const auto& t : r.trial_results)
    for (const auto& o : t.verdict.objects) worst = std::max(worst, o.xy_error_mm);
  return worst;
}

Result<std::vector<BehaviourRow>> behaviour_diff(Repo& repo, const std::string& skill, const std::string& source_a,
                                                 const std::string& source_b, TestOptions base) {
  base.skills = {skill};
  base.skill_sources = {{skill, source_a}};
  SKL_TRY(TestRun a, run_tests(repo, base));
  base.skill_sources = {{skill, source_b}};
  SKL_TRY(TestRun b, run_tests(repo, base));
  std::map<std::string, const TaskResult*> at_b;
  for (const auto& r : b.results) at_b[r.task_id] = &r;
  std::vector<BehaviourRow> rows;
  for (const auto& r : a.results) {
    auto it = at_b.find(r.task_id);
    if (it == at_b.end()) continue;
    const TaskResult& rb = *it->second;
    BehaviourRow row{r.task_id, r.skill, r.instruction, r.outcome, rb.outcome, r.reason, rb.reason, worst_error_mm(r), worst_error_mm(rb), false};
    row.changed = row.a != row.b || std::abs(row.error_a_mm - row.error_b_mm) >= 1.0;
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace skl::engine
