// skl test: re-run the tasks a change puts at risk and say what broke (SPEC §9).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/rollout.h"
#include "engine/files.h"
#include "engine/testing.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

namespace fs = std::filesystem;

struct TestCliOptions {
  std::vector<std::string> skills;
  std::string changed, task, junit, shard, jitter, physics = "recorded";
  int trials = 1, jobs = 0;
  double time_limit = 120;
  bool no_cache = false, json = false, tap = false, record = false;
};

std::string xml_escape(const std::string& s) {
  std::string o;
  for (unsigned char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default:
        if (c < 0x20 && c != '\n' && c != '\t') o += ' ';  // not allowed in XML 1.0
        else o += static_cast<char>(c);
    }
  }
  return o;
}

std::string secs(double ms) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", ms / 1000.0);
  return b;
}

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

// Everything a person needs to see about a task that did not pass: per-object errors, failing
// checks, collateral, pictures.
std::string g_workdir;  // pictures are shown relative to the working tree

std::string shown_path(const std::string& p) { return !g_workdir.empty() && p.starts_with(g_workdir) ? p.substr(g_workdir.size()) : p; }

std::vector<std::string> details(const engine::TaskResult& r) {
  std::vector<std::string> d;
  for (const auto& t : r.trial_results) {
    if (t.outcome == engine::Outcome::pass) continue;
    if (r.trials > 1) d.push_back("trial seed " + std::to_string(t.seed) + ": " + std::string(engine::to_string(t.outcome)));
    if (t.outcome == engine::Outcome::error || t.outcome == engine::Outcome::skip) d.push_back(t.reason);
    for (const auto& c : t.verdict.checks)
      if (!c.ok) d.push_back("check failed: " + (c.text.empty() ? c.expr : c.text));
    for (const auto& o : t.verdict.objects)
      if (!o.ok) d.push_back(o.text);
    for (const auto& c : t.verdict.collateral) d.push_back("collateral: " + c);
    for (const auto& w : t.verdict.simulator) d.push_back("simulator: " + w);
    if (r.trials > 1) continue;
    break;
  }
  if (!r.pictures.empty()) d.push_back("pictures: " + shown_path(r.pictures[0]) + " (expected), " + shown_path(r.pictures[1]) + " (actual)");
  return d;
}

std::string summary_line(const engine::TestRun& run) {
  std::string s = std::to_string(run.passed()) + " passed, " + std::to_string(run.failed()) + " failed";
  if (run.flaky()) s += ", " + std::to_string(run.flaky()) + " flaky";
  if (run.skipped()) s += ", " + std::to_string(run.skipped()) + " skipped";
  if (run.known_bad()) s += ", " + std::to_string(run.known_bad()) + " known-bad (not counted)";
  return s;
}

std::string junit_xml(const engine::TestRun& run) {
  std::map<std::string, std::vector<const engine::TaskResult*>> suites;
  for (const auto& r : run.results) suites[r.skill.empty() ? "(no skill)" : r.skill].push_back(&r);
  auto counts = [](const std::vector<const engine::TaskResult*>& v, int& fail, int& err, int& skip, double& ms) {
    fail = err = skip = 0;
    ms = 0;
    for (const auto* r : v) {
      const bool known_bad = !r->known_bad.empty();  // reported as skipped: the data is wrong
      fail += !known_bad && (r->outcome == engine::Outcome::fail || r->outcome == engine::Outcome::flaky);
      err += !known_bad && r->outcome == engine::Outcome::error;
      skip += known_bad || r->outcome == engine::Outcome::skip;
      ms += r->rollout_ms;
    }
  };
  std::vector<const engine::TaskResult*> all;
  for (const auto& r : run.results) all.push_back(&r);
  int f, e, s;
  double ms;
  counts(all, f, e, s, ms);
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += "<testsuites name=\"skl test\" tests=\"" + std::to_string(all.size()) + "\" failures=\"" + std::to_string(f) +
       "\" errors=\"" + std::to_string(e) + "\" skipped=\"" + std::to_string(s) + "\" time=\"" + secs(run.wall_ms) + "\">\n";
  int id = 0;
  for (const auto& [skill, v] : suites) {
    counts(v, f, e, s, ms);
    x += "  <testsuite name=\"" + xml_escape(skill) + "\" id=\"" + std::to_string(id++) + "\" tests=\"" + std::to_string(v.size()) +
         "\" failures=\"" + std::to_string(f) + "\" errors=\"" + std::to_string(e) + "\" skipped=\"" + std::to_string(s) +
         "\" time=\"" + secs(ms) + "\">\n";
    for (const auto* r : v) {
      x += "    <testcase classname=\"skl." + xml_escape(skill) + "\" name=\"" + xml_escape(r->task_id + ": " + first_line(r->instruction)) +
           "\" time=\"" + secs(r->rollout_ms) + "\"";
      std::string body;
      for (const auto& d : details(*r)) body += d + "\n";
      if (!r->known_bad.empty()) {
        x += ">\n      <skipped message=\"" + xml_escape("KNOWN-BAD: " + r->known_bad + " (" +
                                                       std::string(engine::to_string(r->outcome)) + ")") + "\"/>\n";
        x += "    </testcase>\n";
        continue;
      }
      switch (r->outcome) {
        case engine::Outcome::pass: x += "/>\n"; continue;
        case engine::Outcome::skip: x += ">\n      <skipped message=\"" + xml_escape(r->reason) + "\"/>\n"; break;
        case engine::Outcome::error:
          x += ">\n      <error message=\"" + xml_escape(r->reason) + "\" type=\"ERROR\">" + xml_escape(body) + "</error>\n";
          break;
        default:
          x += ">\n      <failure message=\"" + xml_escape(r->reason) + "\" type=\"" + std::string(engine::to_string(r->outcome)) +
               "\">" + xml_escape(body) + "</failure>\n";
      }
      x += "    </testcase>\n";
    }
    x += "  </testsuite>\n";
  }
  x += "</testsuites>\n";
  return x;
}

std::string yaml_quote(const std::string& s) { return format::Json(s).dump(); }  // a JSON string is valid YAML

std::string tap(const engine::TestRun& run) {
  std::string t = "TAP version 13\n1.." + std::to_string(run.results.size()) + "\n";
  int n = 0;
  for (const auto& r : run.results) {
    ++n;
    bool ok = r.outcome == engine::Outcome::pass || r.outcome == engine::Outcome::skip || !r.known_bad.empty();
    std::string desc = r.skill + " " + r.task_id + ": " + first_line(r.instruction);
    for (char& c : desc)
      if (c == '#') c = ' ';  // '#' starts a TAP directive
    t += std::string(ok ? "ok " : "not ok ") + std::to_string(n) + " - " + desc;
    if (!r.known_bad.empty()) t += " # SKIP KNOWN-BAD: " + r.known_bad + " (" + std::string(engine::to_string(r.outcome)) + ")";
    else if (r.outcome == engine::Outcome::skip) t += " # SKIP " + first_line(r.reason);
    t += "\n";
    if (!ok) {
      // The YAML block right after the test line (TAP 13), the diagnostics as comment lines.
      t += "  ---\n  result: " + std::string(engine::to_string(r.outcome)) + "\n  reason: " + yaml_quote(r.reason) + "\n  ...\n";
      for (const auto& line : details(r)) t += "# " + line + "\n";
    }
  }
  return t;
}

Result<std::pair<int, int>> parse_shard(const std::string& s) {
  auto slash = s.find('/');
  auto bad = Error::invalid("--shard takes I/N such as 1/2, got '" + s + "'");
  if (slash == std::string::npos) return bad;
  try {
    size_t a = 0, b = 0;
    int i = std::stoi(s.substr(0, slash), &a), n = std::stoi(s.substr(slash + 1), &b);
    if (a != slash || b != s.size() - slash - 1 || n < 1 || i < 1 || i > n) return bad;
    return std::pair<int, int>{i, n};
  } catch (...) {
    return bad;
  }
}

Result<std::pair<double, double>> parse_jitter(const std::string& s) {
  auto bad = Error::invalid("--jitter takes MM,DEG such as 5,10, got '" + s + "'");
  auto comma = s.find(',');
  try {
    size_t a = 0, b = 0;
    double mm = std::stod(s.substr(0, comma), &a);
    double deg = comma == std::string::npos ? 0 : std::stod(s.substr(comma + 1), &b);
    if (a != (comma == std::string::npos ? s.size() : comma) || (comma != std::string::npos && b != s.size() - comma - 1) ||
        !std::isfinite(mm) || !std::isfinite(deg) || mm < 0 || deg < 0 || mm > 100 || deg > 180)
      return bad;
    return std::pair<double, double>{mm, deg};
  } catch (...) {
    return bad;
  }
}

int run_test(const TestCliOptions& c) {
  engine::TestOptions o;
  o.skills = c.skills;
  o.changed_since = c.changed;
  o.task = c.task;
  o.trials = c.trials;
  o.jobs = c.jobs;
  o.use_cache = !c.no_cache;
  o.time_limit_sec = c.time_limit;
  o.physical = c.physics == "physical";
  if (o.physical && c.record)
    return report(Error::invalid("--record keeps the results of the scenes as recorded, not of --physics physical",
                                 "drop --record, or --physics physical"));
  if (!c.shard.empty()) {
    auto s = parse_shard(c.shard);
    if (!s) return report(s.error());
    o.shard_index = s->first, o.shard_count = s->second;
  }
  if (!c.jitter.empty()) {
    auto j = parse_jitter(c.jitter);
    if (!j) return report(j.error());
    o.jitter_mm = j->first, o.jitter_deg = j->second;
  }
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  o.artifacts_dir = repo->workdir() + ".skl/artifacts";
  g_workdir = repo->workdir();
  engine::ensure_skl_dir(repo->workdir());
  const bool tty = ::isatty(2) == 1;
  if (tty && !c.json)
    o.progress = [](int done, int total, int cached, const std::string&) {
      std::fprintf(stderr, "\rtesting: %d/%d done (%d cached)\033[K", done, total, cached);
      std::fflush(stderr);
    };
  auto run = engine::run_tests(*repo, o);
  if (tty && !c.json) std::fprintf(stderr, "\r\033[K");
  if (!run) return report(run.error());
  print_warnings(*repo);
  if (o.physical && !c.json) note("physics: physical (each object's recorded inertia left out: a uniform solid's)");
  if (c.record) {
    if (auto st = engine::record_results(*repo, *run); !st) return report(st.error());
    note("recorded the results as a note on " + short_oid(run->commit) + " (refs/notes/skl-tests)");
  }
  if (!c.junit.empty()) {
    std::string tmp = c.junit + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f << junit_xml(*run);
      if (!f.flush()) return report(Error::environment("cannot write '" + c.junit + "'"));
    }
    std::error_code ec;
    fs::rename(tmp, c.junit, ec);
    if (ec) return report(Error::environment("cannot write '" + c.junit + "': " + ec.message()));
  }
  const int rc = run->failed() + run->flaky() > 0 ? 1 : 0;
  if (c.json) {
    out_json(engine::to_json(*run));
    return rc;
  }
  if (c.tap) {
    out(tap(*run));
    return rc;
  }
  std::string text;
  for (const auto& r : run->results) {
    std::string res = std::string(engine::to_string(r.outcome));
    if (r.outcome == engine::Outcome::flaky) res += " " + std::to_string(r.passed) + "/" + std::to_string(r.trials);
    if (!r.known_bad.empty()) res = "KNOWN-BAD " + res;
    text += res + std::string(res.size() < 6 ? 6 - res.size() : 1, ' ') + " " + (r.skill.empty() ? "(no skill)" : r.skill) + "  " +
            r.task_id + "  " + first_line(r.instruction) + (r.cached ? "  (cached)" : "") + "\n";
    if (!r.known_bad.empty()) text += "        KNOWN-BAD: " + r.known_bad + " (not counted)\n";
    if (r.outcome != engine::Outcome::pass)
      for (const auto& d : details(r)) text += "        " + d + "\n";
  }
  if (run->results.empty()) note("no tasks in scope");
  char buf[160];
  std::snprintf(buf, sizeof buf, "%zu task%s, %d rollout%s on %d job%s, %d cached, %.1f s", run->results.size(),
                run->results.size() == 1 ? "" : "s", run->rollouts, run->rollouts == 1 ? "" : "s", run->jobs,
                run->jobs == 1 ? "" : "s", run->cached, run->wall_ms / 1000);
  note(buf);
  text += summary_line(*run) + "\n";
  out(text);
  return rc;
}

}  // namespace

void setup_test(CLI::App& app) {
  auto o = std::make_shared<TestCliOptions>();
  auto* cmd = add_command(app, "test", "Re-run the tasks of skills (and of every skill calling them) in the simulator", o, run_test);
  cmd->add_option("SKILL", o->skills, "Test these skills' tasks and their callers' (default: every task)");
  cmd->add_option("--changed", o->changed, "Test what changed since REV: its skills, their callers, changed tasks")->type_name("REV");
  cmd->add_option("--task", o->task, "Test one task (id or unique prefix)")->type_name("ID");
  cmd->add_option("--trials", o->trials, "Run each task N times on seeded perturbations (with --jitter)")
      ->type_name("N")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--jitter", o->jitter, "Perturb each trial's scene: x-y up to MM millimetres, yaw up to DEG degrees")
      ->type_name("MM,DEG");
  cmd->add_option("-j,--jobs", o->jobs, "Rollouts at once (default: the number of cores)")->type_name("N")->check(CLI::Range(1, 256));
  cmd->add_flag("--no-cache", o->no_cache, "Run every rollout even when a result for the same inputs is cached");
  cmd->add_option("--shard", o->shard, "Run only shard I of N (tasks split round-robin by id)")->type_name("I/N");
  cmd->add_option("--time-limit", o->time_limit, "Wall-clock limit of each rollout in seconds (default: 120)")
      ->type_name("SEC")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--physics", o->physics,
                  "recorded: objects' mass, friction and inertia as the scenes store them (default); physical: "
                  "recorded inertias left out, each object a uniform solid (imported scenes: docs/IMPORT.md)")
      ->type_name("recorded|physical")
      ->check(CLI::IsMember({"recorded", "physical"}));
  auto* json = cmd->add_flag("--json", o->json, "Print every result with diagnostics, final poses and timings as JSON");
  auto* tap = cmd->add_flag("--tap", o->tap, "Print the results as TAP version 13");
  json->excludes(tap);
  cmd->add_option("--junit", o->junit, "Also write JUnit XML to FILE (one testsuite per skill)")->type_name("FILE");
  cmd->add_flag("--record", o->record, "Store the results as a git note on the commit (refs/notes/skl-tests)");
  cmd->footer(
      "A task passes when its checks hold on the final scene, or, without checks, when every object\n"
      "ends within the tolerances of skl.json (1 cm x-y, 5 mm z, 5 degrees yaw) of where it ended\n"
      "when the task was accepted. Results are cached by a hash of everything that can change them.\n"
      "Exit status: 0 all passed, 1 some failed, 2 bad usage, 3 environment (no runtime).\n"
      "Examples:\n"
      "  skl test\n"
      "  skl test move_block --trials 5 --jitter 5,10\n"
      "  skl test --changed main~3 --junit results.xml");
}

}  // namespace skl::cli
