#include "engine/eval/eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <thread>

#include "engine/files.h"
#include "engine/llm.h"
#include "engine/repo_impl.h"
#include "engine/tasks.h"
#include "prompts/prompts.h"
#include "runtime/runtime.h"

namespace skl::engine {
namespace fs = std::filesystem;
using format::Json;

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// What the LLM calls of one actor answer cost, from its transcript's call records.
void add_calls(EvalAttempt& a, const Json& transcript) {
  if (!transcript.is_object() || !transcript.contains("calls")) return;
  for (const auto& c : transcript.at("calls")) {
    ++a.llm_calls;
    a.prompt_tokens += c.value("prompt_tokens", 0LL);
    a.completion_tokens += c.value("completion_tokens", 0LL);
    a.llm_ms += c.value("latency_ms", 0.0);
  }
}

// Each case's counts, rate and interval, and the total's, from run.attempts (run.cases name the
// cases, in order).
void summarise(EvalRun& run) {
  run.total = {};
  for (auto& s : run.cases) {
    s.attempts = s.passed = 0;
    s.outcomes.clear();
    for (const auto& a : run.attempts)
      if (a.case_id == s.id) {
        ++s.attempts, ++run.total.attempts;
        s.passed += a.outcome == "pass", run.total.passed += a.outcome == "pass";
        ++s.outcomes[a.outcome], ++run.total.outcomes[a.outcome];
      }
  }
  auto rate = [](EvalCaseSummary& s) {
    s.rate = s.attempts ? static_cast<double>(s.passed) / s.attempts : 0;
    std::tie(s.lo, s.hi) = wilson_interval(s.passed, s.attempts);
  };
  rate(run.total);
  for (auto& s : run.cases) rate(s);
}

// The rollout's verdict on an attempt.
void judge_attempt(EvalAttempt& a, const EvalCase& c, const format::Scene& initial, const Result<runtime::RolloutResult>& res) {
  if (!res) {
    a.outcome = "setup";
    a.reason = first_line(res.error().message, 200);
    return;
  }
  a.rollout_ms = res->wall_ms;
  a.final_scene = res->final_scene;
  if (res->error) {
    a.outcome = res->error->kind == "limit" ? "limit" : "exception";
    a.error = code_error_text(*res->error);
    a.reason = first_line(a.error, 200);
    return;
  }
  Verdict v = judge(c.checks, nullptr, initial, res->final_scene, res->grasped, c.tol);
  a.checks = v.checks;
  a.outcome = v.pass ? "pass" : "check-failed";
  if (!v.pass) a.reason = v.reason;
}

Json summary_json(const EvalCaseSummary& s) {
  return {{"attempts", s.attempts}, {"passed", s.passed}, {"rate", s.rate}, {"ci95", {s.lo, s.hi}}, {"outcomes", s.outcomes}};
}

}  // namespace

std::pair<double, double> wilson_interval(int k, int n) {
  if (n <= 0) return {0, 1};
  const double z = 1.959963984540054, p = static_cast<double>(k) / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n)) / (1 + z2 / n);
  // Exactly 0 and 1 at the ends (rounding leaves 5e-17 otherwise).
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

double EvalRun::cost() const {
  if (price_input < 0 || price_output < 0) return -1;
  std::int64_t in = 0, out = 0;
  for (const auto& a : attempts) in += a.prompt_tokens, out += a.completion_tokens;
  return (static_cast<double>(in) * price_input + static_cast<double>(out) * price_output) / 1e6;
}

Result<EvalRun> run_eval(const Suite& suite, const EvalOptions& o, TeachContext& ctx, runtime::Runtime& rollouts) {
  const auto t0 = std::chrono::steady_clock::now();
  EvalRun run;
  run.suite = suite.name, run.suite_origin = suite.origin, run.suite_hash = suite.hash;
  run.mode = o.solutions_dir.empty() ? "llm" : "solutions";
  run.skl_version = o.skl_version;
  run.started = now_rfc3339();
  run.seeds = o.seeds;
  run.price_input = o.price_input, run.price_output = o.price_output;
  if (o.seeds < 0 || o.seeds > 100) return Error::invalid("--seeds takes 1 to 100");
  std::vector<const EvalCase*> scope;
  for (const auto& id : o.cases)
    if (std::none_of(suite.cases.begin(), suite.cases.end(), [&](const EvalCase& c) { return c.id == id; }))
      return Error::not_found("suite " + suite.name + " has no case '" + id + "'", "list its cases with 'skl eval " + suite.name + " --list'");
  for (const auto& c : suite.cases)
    if (o.cases.empty() || std::find(o.cases.begin(), o.cases.end(), c.id) != o.cases.end()) scope.push_back(&c);
  if (run.mode == "solutions") {
    std::error_code ec;
    if (!fs::is_directory(o.solutions_dir, ec)) return Error::invalid("the solutions folder " + o.solutions_dir + " does not exist");
  } else {
    if (!ctx.llm) return Error::environment("no LLM configured", "set one with 'skl config llm.model NAME' (docs/LLM.md)");
    run.model = ctx.llm->config().model;
    run.provider = ctx.llm->config().provider;
  }
  // The library: its commit and every skill (the rollout may call any of them), read once.
  std::vector<SkillSource> library_skills;
  if (o.library) {
    run.library = true;
    run.library_rev = o.rev;
    if (o.rev.empty()) {
      SKL_TRY(std::string b, o.library->impl().head_branch_ref());
      run.library_rev = b.substr(std::string("refs/heads/").size());
    }
    // Resolved once: every attempt retrieves from this commit, even if the branch moves meanwhile.
    auto commit = resolve_commit(*o.library, run.library_rev);
    if (!commit && commit.error().kind == ErrorKind::not_found)
      return Error::not_found("no branch or commit '" + run.library_rev + "' in the library",
                              "run 'skl branch' to list the branches, 'skl log' for commits");
    if (!commit) return commit.error();
    run.library_commit = *commit;
    SKL_TRY(library_skills, skill_sources(*o.library, run.library_commit));
  }
  if (auto fam = prompts::render("actor", {{"skills", ""}, {"examples", ""}, {"scene", ""}, {"hint", ""}, {"instruction", "x"}}))
    run.actor_family_sha = fam->family_sha256;

  struct Work {
    const EvalCase* c;
    std::uint64_t seed;
  };
  std::vector<Work> work;
  for (const EvalCase* c : scope)
    for (size_t i = 0; i < c->seeds.size() && (o.seeds == 0 || static_cast<int>(i) < o.seeds); ++i) work.push_back({c, c->seeds[i]});
  const int jobs = std::max(1, o.jobs > 0 ? o.jobs : static_cast<int>(std::thread::hardware_concurrency()));
  const int total = static_cast<int>(work.size());

  // One attempt at a time is prepared (its scene, its code: the LLM's or the solution's) while up
  // to `jobs` rollouts run; finished attempts are stored in work order.
  struct Flight {
    EvalAttempt attempt;
    format::Scene scene;
    const EvalCase* c;
    size_t index;
  };
  std::map<std::uint64_t, Flight> flying;
  std::vector<std::optional<EvalAttempt>> done(work.size());
  int finished = 0;
  auto record = [&](EvalAttempt a, size_t index) {
    ++finished;
    if (o.on_attempt) o.on_attempt(a, finished, total);
    done[index] = std::move(a);
  };
  size_t next = 0;
  auto stop = [&](const std::string& why) {
    if (run.stopped.empty()) run.stopped = why;
  };
  while (next < work.size() || !flying.empty()) {
    if (llm_interrupt_flag().load()) run.interrupted = true;
    if (next < work.size() && !run.interrupted && run.stopped.empty() && static_cast<int>(flying.size()) < jobs) {
      const Work& w = work[next];
      EvalAttempt a;
      a.case_id = w.c->id;
      a.seed = w.seed;
      auto scene = case_scene(*w.c, w.seed);
      if (!scene) {
        a.outcome = "setup", a.reason = scene.error().message;
        record(std::move(a), next++);
        continue;
      }
      if (run.mode == "solutions") {
        auto code = read_untrusted_file(o.solutions_dir + "/" + w.c->id + ".py", 1u << 20, "1 MB");
        if (!code) {
          a.outcome = "no-code", a.reason = code.error().message;
          record(std::move(a), next++);
          continue;
        }
        a.code = *code;
      } else {
        auto answer = actor_code(o.library, run.library_commit, ctx, w.c->instruction, *scene);
        if (!answer) {
          const Error& e = answer.error();
          if (e.kind == ErrorKind::failed && e.message == "interrupted") {
            run.interrupted = true;
          } else if (e.kind == ErrorKind::environment) {
            stop(e.message);
          } else {  // what the answer held cannot be used (too large, not text): the model's result
            a.outcome = "no-code", a.reason = first_line(e.message, 200), a.llm_calls = 1;
            record(std::move(a), next++);
          }
          continue;
        }
        a.prompt_sha = answer->prompt_sha;
        add_calls(a, answer->transcript);
        if (!answer->problem.empty()) {
          a.outcome = "no-code", a.reason = first_line(answer->problem, 200);
          record(std::move(a), next++);
          continue;
        }
        a.code = answer->code;
      }
      if (format::invalid_utf8_at(a.code) != std::string::npos) {
        a.outcome = "no-code", a.reason = "the code is not UTF-8 text";
        record(std::move(a), next++);
        continue;
      }
      runtime::RolloutRequest rq;
      rq.scene = *scene;
      rq.task = {"", "task.py", a.code};
      for (const auto& s : library_skills) rq.skills.push_back({s.name, format::skill_source_path(s.name), s.source});
      rq.seed = w.seed;
      rq.limits.wall_sec = o.time_limit_sec;
      auto ticket = rollouts.submit(rq);
      if (!ticket) {
        stop("the runtime refused a rollout: " + ticket.error().message);
        continue;
      }
      flying.emplace(*ticket, Flight{std::move(a), *scene, w.c, next++});
      continue;
    }
    if (flying.empty()) break;  // interrupted or stopped, and nothing left in flight
    auto got = rollouts.wait_each();
    if (!got) {  // the runtime itself failed: what is still in flight is lost
      stop("the runtime failed: " + got.error().message);
      break;
    }
    auto it = flying.find(got->first);
    if (it == flying.end()) {
      stop("the runtime answered a rollout it was not given");
      break;
    }
    Flight f = std::move(it->second);
    flying.erase(it);
    judge_attempt(f.attempt, *f.c, f.scene, got->second);
    record(std::move(f.attempt), f.index);
  }
  for (auto& d : done)
    if (d) run.attempts.push_back(std::move(*d));
  for (const EvalCase* c : scope) {
    EvalCaseSummary cs;
    cs.id = c->id, cs.kind = c->kind, cs.instruction = c->instruction;
    run.cases.push_back(std::move(cs));
  }
  summarise(run);
  run.wall_ms = ms_since(t0);
  for (const auto& a : run.attempts) run.llm_ms += a.llm_ms;
  run.skl_ms = std::max(0.0, run.wall_ms - run.llm_ms);
  return run;
}

// ---- JSON ----------------------------------------------------------------------------------

Json to_json(const EvalRun& r) {
  Json cases = Json::array();
  for (const auto& s : r.cases) {
    Json results = Json::array();
    std::int64_t case_in = 0, case_out = 0;
    int case_calls = 0;
    double case_llm_ms = 0;
    for (const auto& a : r.attempts) {
      if (a.case_id != s.id) continue;
      case_in += a.prompt_tokens, case_out += a.completion_tokens, case_calls += a.llm_calls, case_llm_ms += a.llm_ms;
      Json checks = Json::array();
      for (const auto& c : a.checks) checks.push_back({{"expr", c.expr}, {"ok", c.ok}, {"text", c.text}});
      results.push_back({{"seed", a.seed}, {"outcome", a.outcome}, {"reason", a.reason}, {"error", a.error}, {"code", a.code},
                         {"checks", checks}, {"llm_calls", a.llm_calls}, {"prompt_tokens", a.prompt_tokens},
                         {"completion_tokens", a.completion_tokens}, {"llm_ms", a.llm_ms}, {"rollout_ms", a.rollout_ms},
                         {"prompt_sha256", a.prompt_sha},
                         {"final_scene", a.final_scene.objects.empty() ? Json(nullptr) : format::to_json(a.final_scene)}});
    }
    Json c = summary_json(s);
    c["id"] = s.id, c["kind"] = s.kind, c["instruction"] = s.instruction, c["results"] = results;
    c["llm_calls"] = case_calls, c["prompt_tokens"] = case_in, c["completion_tokens"] = case_out, c["llm_ms"] = case_llm_ms;
    cases.push_back(c);
  }
  std::int64_t in = 0, out = 0;
  int calls = 0;
  for (const auto& a : r.attempts) in += a.prompt_tokens, out += a.completion_tokens, calls += a.llm_calls;
  Json summary = summary_json(r.total);
  summary["llm_calls"] = calls, summary["prompt_tokens"] = in, summary["completion_tokens"] = out;
  summary["llm_ms"] = r.llm_ms, summary["skl_ms"] = r.skl_ms, summary["wall_ms"] = r.wall_ms;
  summary["cost_usd"] = r.cost() < 0 ? Json(nullptr) : Json(r.cost());
  return {{"format_version", 1},
          {"kind", "skl-eval"},
          {"suite", {{"name", r.suite}, {"origin", r.suite_origin}, {"sha256", r.suite_hash}}},
          {"mode", r.mode},
          {"model", r.model},
          {"provider", r.provider},
          {"library", r.library ? Json{{"rev", r.library_rev}, {"commit", r.library_commit}} : Json(nullptr)},
          {"actor_prompt_sha256", r.actor_family_sha},
          {"skl_version", r.skl_version},
          {"started", r.started},
          {"seeds", r.seeds},
          {"interrupted", r.interrupted},
          {"stopped", r.stopped},
          {"prices_usd_per_mtok", r.price_input < 0 ? Json(nullptr) : Json{{"input", r.price_input}, {"output", r.price_output}}},
          {"summary", summary},
          {"cases", cases}};
}

Result<EvalRun> eval_from_json(const Json& j, const std::string& source) {
  EvalRun r;
  try {
    if (!j.is_object() || j.value("kind", std::string()) != "skl-eval")
      return Error::invalid(source + " is not a result of skl eval --json");
    if (j.at("format_version").get<int>() > 1) return Error::invalid(source + ": written by a newer skl", "upgrade skl");
    r.suite = j.at("suite").at("name").get<std::string>();
    r.suite_origin = j.at("suite").value("origin", std::string());
    r.suite_hash = j.at("suite").at("sha256").get<std::string>();
    r.mode = j.at("mode").get<std::string>();
    r.model = j.at("model").get<std::string>();
    r.provider = j.value("provider", std::string());
    if (j.at("library").is_object()) {
      r.library = true;
      const Json& lib = j.at("library");  // "branch": results of skl before --library took any revision
      r.library_rev = lib.contains("rev") ? lib.at("rev").get<std::string>() : lib.at("branch").get<std::string>();
      r.library_commit = j.at("library").at("commit").get<std::string>();
    }
    r.skl_version = j.value("skl_version", std::string());
    r.started = j.value("started", std::string());
    r.interrupted = j.value("interrupted", false);
    r.stopped = j.value("stopped", std::string());
    r.seeds = j.value("seeds", 0);
    r.actor_family_sha = j.value("actor_prompt_sha256", std::string());
    if (j.contains("prices_usd_per_mtok") && j.at("prices_usd_per_mtok").is_object())
      r.price_input = j.at("prices_usd_per_mtok").at("input").get<double>(),
      r.price_output = j.at("prices_usd_per_mtok").at("output").get<double>();
    for (const auto& c : j.at("cases")) {
      EvalCaseSummary s;
      s.id = c.at("id").get<std::string>();
      s.kind = c.at("kind").get<std::string>();
      s.instruction = c.value("instruction", std::string());
      for (const auto& x : c.at("results")) {
        EvalAttempt a;
        a.case_id = s.id;
        a.seed = x.at("seed").get<std::uint64_t>();
        a.outcome = x.at("outcome").get<std::string>();
        a.reason = x.value("reason", std::string());
        a.error = x.value("error", std::string());
        a.code = x.value("code", std::string());
        a.llm_calls = x.value("llm_calls", 0);
        a.prompt_tokens = x.value("prompt_tokens", 0LL);
        a.completion_tokens = x.value("completion_tokens", 0LL);
        a.llm_ms = x.value("llm_ms", 0.0);
        a.rollout_ms = x.value("rollout_ms", 0.0);
        a.prompt_sha = x.value("prompt_sha256", std::string());
        if (x.contains("final_scene") && !x.at("final_scene").is_null()) {
          // A shared result is untrusted: its scene is read as strictly as a repository's.
          auto scene = format::scene_from_json(x.at("final_scene"), source);
          if (!scene) return scene.error();
          a.final_scene = std::move(*scene);
        }
        if (x.contains("checks"))
          for (const auto& k : x.at("checks"))
            a.checks.push_back({k.at("expr").get<std::string>(), k.at("ok").get<bool>(), k.value("text", std::string())});
        r.attempts.push_back(std::move(a));
      }
      r.cases.push_back(std::move(s));
    }
    summarise(r);
    const Json& sum = j.at("summary");
    r.wall_ms = sum.value("wall_ms", 0.0), r.llm_ms = sum.value("llm_ms", 0.0), r.skl_ms = sum.value("skl_ms", 0.0);
  } catch (const Json::exception& e) {
    return Error::invalid(source + ": not a result of skl eval --json (" + std::string(e.what()) + ")");
  }
  return r;
}

}  // namespace skl::engine
