// skl eval SUITE: a model and a library measured on a benchmark suite (engine/eval/, docs/EVAL.md).
// skl eval --compare A.json B.json [C.json…]: which cases changed between two results, or each
// case under each of several.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/eval_report.h"
#include "cli/settings.h"
#include "engine/eval/eval.h"
#include "engine/files.h"
#include "engine/llm.h"
#include "runtime/runtime.h"

#ifndef SKL_VERSION
#define SKL_VERSION "0.0.0"
#endif

namespace skl::cli {
namespace fs = std::filesystem;
namespace {

struct EvalCliOptions {
  std::string suite, model, library, record, replay, html, solutions;
  std::vector<std::string> compare, cases;
  bool no_library = false, json = false, list = false;
  int seeds = 0, jobs = 0;
  double time_limit = 120;
};

// The first Ctrl-C stops starting attempts and lets those in flight finish; a second one quits at
// once (the rollouts in flight die with skl-runtime's connection, nothing is printed).
void on_sigint(int) {
  if (engine::llm_interrupt_flag().exchange(true)) {
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
  }
}

std::string pct(double r) {
  char b[16];
  std::snprintf(b, sizeof b, "%.0f%%", r * 100);
  return b;
}

std::string pad(std::string s, size_t n) {
  if (s.size() < n) s += std::string(n - s.size(), ' ');
  return s;
}

std::string outcomes_text(const std::map<std::string, int>& m) {
  std::string t;
  for (const auto& [k, v] : m)
    if (k != "pass") t += (t.empty() ? "" : ", ") + k + " " + std::to_string(v);
  return t.empty() ? "none" : t;
}

std::string describe(const engine::EvalRun& r) {
  std::string who = r.mode == "solutions" ? "hand-written solutions" : "model " + (r.model.empty() ? std::string("(none)") : r.model) + " (" + r.provider + ")";
  std::string lib = r.library ? "library " + r.library_rev + "@" + r.library_commit.substr(0, 10) : "primitives only (no library)";
  return "suite " + r.suite + " (" + std::to_string(r.cases.size()) + " cases, sha256 " + r.suite_hash.substr(0, 12) + "), " + who + ", " + lib;
}

std::string table(const engine::EvalRun& r) {
  size_t wi = 6, wk = 6;
  for (const auto& c : r.cases) wi = std::max(wi, c.id.size() + 2), wk = std::max(wk, c.kind.size() + 2);
  std::string t = describe(r) + "\n" + pad("case", wi) + pad("kind", wk) + pad("passed", 9) + pad("rate", 7) +
                  pad("95% interval", 15) + "failures\n";
  auto line = [&](const std::string& id, const std::string& kind, const engine::EvalCaseSummary& s, bool failures) {
    std::string f = failures ? outcomes_text(s.outcomes) : "none", interval = pct(s.lo) + " - " + pct(s.hi);
    return pad(id, wi) + pad(kind, wk) + pad(std::to_string(s.passed) + "/" + std::to_string(s.attempts), 9) + pad(pct(s.rate), 7) +
           (f == "none" ? interval : pad(interval, 15) + f) + "\n";
  };
  for (const auto& c : r.cases) t += line(c.id, c.kind, c, true);
  t += line("total", "", r.total, false);
  t += "failures by kind: " + outcomes_text(r.total.outcomes) + "\n";
  if (r.mode == "llm") {
    std::int64_t in = 0, out_t = 0;
    int calls = 0;
    for (const auto& a : r.attempts) in += a.prompt_tokens, out_t += a.completion_tokens, calls += a.llm_calls;
    char b[256];
    std::snprintf(b, sizeof b, "LLM: %d calls, %lld prompt and %lld completion tokens, %.1f s", calls, static_cast<long long>(in),
                  static_cast<long long>(out_t), r.llm_ms / 1000);
    t += b;
    if (r.cost() >= 0) {
      std::snprintf(b, sizeof b, ", cost $%.4f", r.cost());
      t += b;
    }
    t += "\n";
  }
  char b[128];
  std::snprintf(b, sizeof b, "skl's own time %.1f s (wall %.1f s)\n", r.skl_ms / 1000, r.wall_ms / 1000);
  t += b;
  return t;
}

Result<engine::EvalRun> read_result(const std::string& path) {
  SKL_TRY(std::string text, engine::read_untrusted_file(path, 256u << 20, "256 MB"));
  SKL_TRY(format::Json j, format::parse_json(text, path));
  return engine::eval_from_json(j, path);
}

Status write_html(const std::string& path, const std::vector<const engine::EvalRun*>& runs) {
  std::string html = eval_html(runs);
  std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << html;
    if (!f.flush()) return Error::invalid("cannot write " + path);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Error::invalid("cannot write " + path + ": " + ec.message());
  return ok();
}

// Three or more results: each case's passes under each, side by side (and the page).
int run_matrix(const EvalCliOptions& o) {
  std::vector<engine::EvalRun> runs;
  for (const auto& path : o.compare) {
    auto r = read_result(path);
    if (!r) return report(r.error());
    runs.push_back(std::move(*r));
  }
  std::vector<const engine::EvalRun*> ptrs;
  for (const auto& r : runs) ptrs.push_back(&r);
  if (!o.html.empty())
    if (Status st = write_html(o.html, ptrs); !st) return report(st.error());
  std::string t;
  for (size_t k = 0; k < runs.size(); ++k) t += std::string(1, static_cast<char>('A' + k % 26)) + ": " + describe(runs[k]) + "\n";
  std::vector<std::string> ids;
  for (const auto& r : runs)
    for (const auto& c : r.cases)
      if (std::find(ids.begin(), ids.end(), c.id) == ids.end()) ids.push_back(c.id);
  size_t wi = 7;
  for (const auto& id : ids) wi = std::max(wi, id.size() + 2);
  t += pad("case", wi);
  for (size_t k = 0; k < runs.size(); ++k) t += pad(std::string(1, static_cast<char>('A' + k % 26)), 8);
  t += "\n";
  format::Json rows = format::Json::array();
  for (const auto& id : ids) {
    t += pad(id, wi);
    format::Json row = {{"case", id}, {"rates", format::Json::array()}};
    for (const auto& r : runs) {
      auto it = std::find_if(r.cases.begin(), r.cases.end(), [&](const auto& c) { return c.id == id; });
      t += pad(it == r.cases.end() ? "-" : std::to_string(it->passed) + "/" + std::to_string(it->attempts), 8);
      row["rates"].push_back(it == r.cases.end() ? format::Json(nullptr) : format::Json(it->rate));
    }
    rows.push_back(row);
    t += "\n";
  }
  t += pad("total", wi);
  format::Json totals = format::Json::array();
  for (const auto& r : runs) t += pad(pct(r.total.rate), 8), totals.push_back(r.total.rate);
  t += "\n";
  if (o.json) {
    out_json({{"results", o.compare}, {"totals", totals}, {"cases", rows}});
    return 0;
  }
  out(t);
  return 0;
}

int run_compare(const EvalCliOptions& o) {
  if (o.compare.size() < 2) return report(Error::invalid("--compare takes two results or more (skl eval --json files)"));
  if (o.compare.size() > 2) return run_matrix(o);
  auto a = read_result(o.compare[0]);
  if (!a) return report(a.error());
  auto b = read_result(o.compare[1]);
  if (!b) return report(b.error());
  if (!o.html.empty())
    if (Status st = write_html(o.html, {&*a, &*b}); !st) return report(st.error());
  std::map<std::string, const engine::EvalCaseSummary*> before;
  for (const auto& c : a->cases) before[c.id] = &c;
  format::Json changed = format::Json::array();
  std::string t = "A: " + describe(*a) + "\nB: " + describe(*b) + "\n";
  if (a->suite_hash != b->suite_hash) t += "warning: the suites differ (sha256 " + a->suite_hash.substr(0, 12) + " and " + b->suite_hash.substr(0, 12) + ")\n";
  int better = 0, worse = 0;
  for (const auto& c : b->cases) {
    auto it = before.find(c.id);
    if (it == before.end()) {
      t += "  " + pad(c.id, 28) + "only in B: " + std::to_string(c.passed) + "/" + std::to_string(c.attempts) + "\n";
      changed.push_back({{"case", c.id}, {"a", nullptr}, {"b", c.rate}});
      continue;
    }
    const auto& p = *it->second;
    if (p.attempts == 0 || c.attempts == 0) {  // an interrupted run did not get to it
      if (p.attempts != c.attempts) {
        t += "  " + pad(c.id, 28) + "not run in " + (p.attempts == 0 ? "A" : "B") + "\n";
        changed.push_back({{"case", c.id}, {"a", p.attempts ? format::Json(p.rate) : format::Json(nullptr)},
                           {"b", c.attempts ? format::Json(c.rate) : format::Json(nullptr)}});
      }
      continue;
    }
    if (p.passed == c.passed && p.attempts == c.attempts) {
      // The same count can hide seeds that swapped: passing on one, failing on another.
      auto passes = [](const engine::EvalRun& r, const std::string& id) {
        std::map<std::uint64_t, bool> m;
        for (const auto& x : r.attempts)
          if (x.case_id == id) m[x.seed] = x.outcome == "pass";
        return m;
      };
      if (passes(*a, c.id) != passes(*b, c.id)) {
        t += "  " + pad(c.id, 28) + std::to_string(p.passed) + "/" + std::to_string(p.attempts) + " on other seeds\n";
        changed.push_back({{"case", c.id}, {"a", p.rate}, {"b", c.rate}, {"seeds_differ", true}});
      }
      continue;
    }
    better += c.rate > p.rate, worse += c.rate < p.rate;
    char d[32];
    std::snprintf(d, sizeof d, "%+.0f points", (c.rate - p.rate) * 100);
    t += "  " + pad(c.id, 28) + std::to_string(p.passed) + "/" + std::to_string(p.attempts) + " -> " + std::to_string(c.passed) + "/" +
         std::to_string(c.attempts) + "  " + d + "\n";
    changed.push_back({{"case", c.id}, {"a", p.rate}, {"b", c.rate}});
  }
  for (const auto& [id, p] : before)
    if (std::none_of(b->cases.begin(), b->cases.end(), [&](const auto& c) { return c.id == id; })) {
      t += "  " + pad(id, 28) + "only in A\n";
      changed.push_back({{"case", id}, {"a", p->rate}, {"b", nullptr}});
    }
  char tot[160];
  std::snprintf(tot, sizeof tot, "total: %s -> %s (%+.0f points); %d cases better, %d worse\n", pct(a->total.rate).c_str(),
                pct(b->total.rate).c_str(), (b->total.rate - a->total.rate) * 100, better, worse);
  t += tot;
  if (o.json) {
    out_json({{"a", o.compare[0]}, {"b", o.compare[1]}, {"rate_a", a->total.rate}, {"rate_b", b->total.rate},
              {"same_suite", a->suite_hash == b->suite_hash}, {"changed", changed}});
    return 0;
  }
  out(t);
  return 0;
}

// The model a cassette was recorded with: the first chat request's.
std::string cassette_model(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    auto j = format::Json::parse(line, nullptr, false);
    if (j.is_object() && j.value("endpoint", std::string()) == "chat/completions" && j.contains("request") &&
        j["request"].is_object() && j["request"].contains("model") && j["request"]["model"].is_string())
      return j["request"]["model"].get<std::string>();
  }
  return "";
}

int run_eval_cmd(const EvalCliOptions& o) {
  if (!o.compare.empty()) return run_compare(o);
  if (o.suite.empty()) return report(Error::invalid("a suite is needed", "skl eval tabletop-1, or a folder of case files"));
  auto suite = engine::load_suite(o.suite);
  if (!suite) return report(suite.error());
  if (o.list) {
    std::string t;
    size_t wi = 0, wk = 0;
    for (const auto& c : suite->cases) wi = std::max(wi, c.id.size() + 2), wk = std::max(wk, c.kind.size() + 2);
    for (const auto& c : suite->cases)
      t += pad(c.id, wi) + pad(c.kind, wk) + std::to_string(c.seeds.size()) + (c.seeds.size() == 1 ? " seed   " : " seeds  ") +
           (c.primitives ? std::to_string(c.primitives) + (c.primitives == 1 ? " step   " : " steps  ") : "") + c.instruction + "\n";
    out(t);
    return 0;
  }
  if (!o.record.empty() && !o.replay.empty()) return report(Error::invalid("--record and --replay exclude each other"));
  engine::EvalOptions eo;
  eo.seeds = o.seeds;
  eo.cases = o.cases;
  eo.jobs = o.jobs;
  eo.solutions_dir = o.solutions;
  eo.time_limit_sec = o.time_limit;
  eo.skl_version = SKL_VERSION;
  std::optional<engine::Repo> repo;
  if (!o.no_library) {
    auto r = open_repo();
    if (!r) {
      if (!o.library.empty()) return report(r.error());
      if (!o.json) note("not in a skl repository: primitives only (as --no-library)");
    } else {
      repo.emplace(std::move(*r));
      eo.library = &*repo;
      eo.rev = o.library;
    }
  }
  std::optional<engine::LlmClient> llm;
  engine::TeachContext ctx;
  if (o.solutions.empty()) {
    auto config = llm_config();
    if (!config) return report(config.error());
    if (!o.record.empty()) config->provider = "record", config->cassette = o.record;
    if (!o.replay.empty()) {
      config->provider = "replay", config->cassette = o.replay;
      // The model the cassette was recorded with, whatever llm.model says: a replay asks what
      // the recording asked.
      if (o.model.empty()) config->model = cassette_model(o.replay);
    }
    if (!o.model.empty()) config->model = o.model;
    eo.price_input = config->price_input, eo.price_output = config->price_output;
    auto client = engine::LlmClient::create(*config);
    if (!client) return report(client.error());
    llm.emplace(std::move(*client));
    ctx.llm = &*llm;
  }
  auto parse_rt = runtime::Runtime::start();
  if (!parse_rt) return report(parse_rt.error());
  auto roll_rt = runtime::Runtime::start();
  if (!roll_rt) return report(roll_rt.error());
  ctx.runtime = &*parse_rt;
  const bool tty = ::isatty(2) == 1;
  int passed = 0;
  eo.on_attempt = [&](const engine::EvalAttempt& a, int done, int total) {
    passed += a.outcome == "pass";
    if (o.json) return;
    if (tty) {
      std::fprintf(stderr, "\reval: %d/%d done, %d passed  (%s seed %llu: %s)\033[K", done, total, passed, a.case_id.c_str(),
                   static_cast<unsigned long long>(a.seed), a.outcome.c_str());
      std::fflush(stderr);
    } else if (done == total || done % 10 == 0) {
      note("eval: " + std::to_string(done) + "/" + std::to_string(total) + " done, " + std::to_string(passed) + " passed");
    }
  };
  std::signal(SIGINT, on_sigint);
  auto run = engine::run_eval(*suite, eo, ctx, *roll_rt);
  std::signal(SIGINT, SIG_DFL);
  if (tty && !o.json) std::fprintf(stderr, "\r\033[K");
  if (!run) return report(run.error());
  int rc = 0;
  if (!o.html.empty()) {
    if (Status st = write_html(o.html, {&*run}); !st) rc = report(st.error());
    else if (!o.json) note("wrote " + o.html);
  }
  if (o.json) out_json(engine::to_json(*run));
  else out(table(*run));
  if (run->interrupted) {
    note("interrupted: the results above are of the attempts that finished");
    return 130;
  }
  if (!run->stopped.empty()) return report(Error::environment("the LLM failed, so the evaluation stopped: " + run->stopped,
                                                              "the results above are of the attempts that finished"));
  return rc;
}

}  // namespace

void setup_eval(CLI::App& app) {
  auto o = std::make_shared<EvalCliOptions>();
  auto* cmd = add_command(app, "eval", "Measure a model and a library on a benchmark suite: success rate per case, reproducible", o,
                          run_eval_cmd);
  cmd->add_option("SUITE", o->suite, "A folder of case files, or a suite shipped with skl (tabletop-1)");
  cmd->add_option("--model", o->model, "The chat model (default: llm.model; with --replay, the cassette's)")->type_name("M");
  auto* lib = cmd->add_option("--library", o->library, "Retrieve skills and examples at this revision: a branch, tag or commit (default: the current branch)")
                  ->type_name("REV");
  cmd->add_flag("--no-library", o->no_library, "Primitives only: no skills, no examples (the ablation)")->excludes(lib);
  cmd->add_option("--seeds", o->seeds, "Only the first K seeds of each case (default: all)")->type_name("K")->check(CLI::Range(1, 100));
  cmd->add_option("--case", o->cases, "Only this case (repeatable)")->type_name("ID");
  cmd->add_option("-j,--jobs", o->jobs, "Rollouts at once (default: the number of cores)")->type_name("N")->check(CLI::Range(1, 256));
  auto* rec = cmd->add_option("--record", o->record, "Keep every LLM answer in CASSETTE (JSON Lines)")->type_name("CASSETTE");
  cmd->add_option("--replay", o->replay, "Answer every LLM request from CASSETTE: offline, the same numbers")->type_name("CASSETTE")->excludes(rec);
  cmd->add_option("--solutions", o->solutions, "Roll out DIR/<case>.py instead of asking the LLM (to check a suite's cases)")
      ->type_name("DIR");
  cmd->add_option("--time-limit", o->time_limit, "Wall-clock limit of each rollout in seconds (default: 120)")
      ->type_name("SEC")
      ->check(CLI::Range(0.01, 86400.0));
  cmd->add_flag("--json", o->json, "Print the whole result as JSON (keep it for --compare)");
  cmd->add_option("--html", o->html, "Also write a self-contained report page to FILE")->type_name("FILE");
  cmd->add_option("--compare", o->compare,
                  "Instead: which cases changed between two --json results (with more, each case under each)")
      ->type_name("A.json B.json...")
      ->expected(2, 26);
  cmd->add_flag("--list", o->list, "List the suite's cases");
  cmd->footer(
      "Each case is rolled out once per seed and judged by its checks; success rates carry a 95% Wilson\n"
      "interval. Exit status: 0 the evaluation ran (whatever the rates), 2 bad usage or a bad suite,\n"
      "3 the LLM or the runtime failed (the finished attempts are printed), 130 interrupted (likewise).\n"
      "Examples:\n"
      "  skl eval tabletop-1 --seeds 1 --json >with-library.json\n"
      "  skl eval tabletop-1 --seeds 1 --no-library --json >primitives.json\n"
      "  skl eval --compare primitives.json with-library.json --html report.html\n"
      "  skl eval tabletop-1 --record run.jsonl, then skl eval tabletop-1 --replay run.jsonl");
}

}  // namespace skl::cli
