// skl import cap-options MEMORY_DIR [DIR]: a cap_options memory as a new skill repository
// (engine/import/cap_options.h, docs/IMPORT.md).
#include <filesystem>
#include <map>
#include <optional>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/import/cap_options.h"
#include "engine/testing.h"
#include "runtime/runtime.h"

namespace skl::cli {
namespace {

struct ImportOptions {
  std::string memory, dir, branch;
  bool json = false, test = false, repair_stale = false;
};

// --test: every imported task run with the skill versions it was recorded with (at the commit
// that added it: does it reproduce its recorded scene?) and with the library's current versions
// (does it still pass?), each classified by cause; and with its recorded versions under
// physical inertia, to list the examples whose outcome depends on the physics they recorded.
struct TaskVerdict {
  const engine::CapImportReport::Task* task;
  std::string recorded, current;  // PASS, FAIL, ERROR, SKIP, FLAKY
  std::string cause, detail;
  double worst_mm = 0;
  // The recorded versions again with --physics physical (each object a uniform solid instead of
  // cap_options' 1 kg m^2): whether the outcome depends on the recorded inertia.
  std::string physical;
  double physical_worst_mm = 0;
};

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string error_where(const engine::TaskResult& r) {
  for (const auto& t : r.trial_results)
    if (t.error && t.error->is_object()) {
      std::string file = t.error->value("file", std::string()), type = t.error->value("type", std::string());
      int line = t.error->value("line", 0);
      return type + (file.empty() ? "" : " in " + file + (line > 0 ? " line " + std::to_string(line) : ""));
    }
  return "";
}

Result<std::vector<TaskVerdict>> test_import(const engine::CapImportReport& rep) {
  SKL_TRY(engine::Repo repo, engine::Repo::open(rep.repo_dir, op_context()));
  auto progress = [](int done, int total, int cached, const std::string&) {
    (void)cached;
    if (done == total || done % 10 == 0) note("  " + std::to_string(done) + "/" + std::to_string(total));
  };
  note("running every task with the library's current skills…");
  engine::TestOptions now;
  now.rev = "refs/heads/" + rep.branch;  // the import's branch (main of a new repository)
  now.progress = progress;
  SKL_TRY(engine::TestRun current, engine::run_tests(repo, now));
  std::map<std::string, const engine::TaskResult*> by_id;
  for (const auto& r : current.results) by_id[r.task_id] = &r;
  note("running every task with the skill versions it was recorded with, with the recorded and with physical inertia…");
  std::vector<TaskVerdict> out;
  int n = 0;
  for (const auto& t : rep.task_list) {
    if (++n % 10 == 0 || n == static_cast<int>(rep.task_list.size()))
      note("  " + std::to_string(n) + "/" + std::to_string(rep.task_list.size()));
    engine::TestOptions o;
    o.rev = t.commit;
    o.task = t.id;
    SKL_TRY(engine::TestRun then, engine::run_tests(repo, o));
    o.physical = true;
    SKL_TRY(engine::TestRun physical, engine::run_tests(repo, o));
    TaskVerdict v{&t, "", "", "", "", 0, "SKIP", 0};
    if (!physical.results.empty()) {
      v.physical = engine::to_string(physical.results[0].outcome);
      v.physical_worst_mm = engine::worst_error_mm(physical.results[0]);
    }
    const engine::TaskResult* rec = then.results.empty() ? nullptr : &then.results[0];
    const engine::TaskResult* cur = by_id.count(t.id) ? by_id[t.id] : nullptr;
    v.recorded = rec ? std::string(engine::to_string(rec->outcome)) : "SKIP";
    v.current = cur ? std::string(engine::to_string(cur->outcome)) : "SKIP";
    if (!t.known_bad.empty()) {
      v.cause = "known-bad data";
      v.detail = t.known_bad;
    } else if (rec && rec->outcome == engine::Outcome::pass && cur && cur->outcome == engine::Outcome::pass) {
      v.cause = "reproduces";
    } else if (rec && rec->outcome == engine::Outcome::pass) {
      v.cause = cur && cur->outcome == engine::Outcome::error ? "code drift since it was recorded"
                : cur && cur->outcome == engine::Outcome::flaky ? "flaky since it was recorded"
                                                                 : "changed since it was recorded";
      v.detail = cur ? first_line(cur->reason) : "";
      if (cur) v.worst_mm = engine::worst_error_mm(*cur);
    } else if (rec && rec->outcome == engine::Outcome::error) {
      v.cause = "exception in the code it was recorded with";
      v.detail = error_where(*rec) + ": " + first_line(rec->reason);
    } else if (rec && (rec->outcome == engine::Outcome::skip || rec->outcome == engine::Outcome::flaky)) {
      v.cause = rec->outcome == engine::Outcome::skip ? "could not be set up" : "flaky when recorded";
      v.detail = first_line(rec->reason);
    } else {
      v.cause = "physics or placement";
      if (rec) v.worst_mm = engine::worst_error_mm(*rec), v.detail = first_line(rec->reason);
    }
    out.push_back(std::move(v));
  }
  return out;
}

int run_import_cap(const ImportOptions& o) {
  namespace fs = std::filesystem;
  auto at_dir = [](std::string p) {
    if (globals().dir != "." && !p.empty() && p[0] != '/') p = globals().dir + "/" + p;
    return p;
  };
  engine::CapImportOptions io;
  io.memory_dir = at_dir(o.memory);
  std::string dir = o.dir;
  if (!o.branch.empty()) {
    // Into the repository we are in, on a new branch.
    if (!dir.empty())
      return report(Error::invalid("--branch imports into the current repository: give no DIR",
                                   "run it inside the repository, or drop --branch to create DIR"));
    auto here = open_repo();
    if (!here) return report(here.error());
    io.branch = o.branch;
    dir = here->workdir();
  } else if (dir.empty()) {
    // Default: <memory folder's name>-skl beside the current directory's files, as git clone does.
    std::error_code ec;
    std::string base = fs::weakly_canonical(fs::absolute(io.memory_dir, ec), ec).filename().string();
    dir = (base.empty() ? std::string("memory") : base) + "-skl";
  }
  io.repo_dir = at_dir(dir);
  io.repair_stale = o.repair_stale;
  io.progress = [&](const std::string& m) {
    if (!o.json) note(m);
  };
  if (!o.json) note("starting the Python runtime (pickles are read only in its sandbox)…");
  auto rt = runtime::Runtime::start();
  if (!rt) return report(rt.error());
  auto rep = engine::import_cap_options(io, *rt, op_context());
  if (!rep) return report(rep.error());
  std::vector<TaskVerdict> verdicts;
  int not_reproduced = 0;
  std::optional<Error> test_error;  // the import stands; the report is printed, then the error
  if (o.test) {
    auto v = test_import(*rep);
    if (!v) test_error = v.error();
    else verdicts = std::move(*v);
    for (const auto& x : verdicts) not_reproduced += x.cause != "reproduces" && x.cause != "known-bad data";
  }
  if (o.json) {
    format::Json j = engine::to_json(*rep);
    if (o.test) {
      format::Json tests = format::Json::array();
      for (const auto& v : verdicts)
        tests.push_back({{"task", v.task->id}, {"example", v.task->example}, {"skill", v.task->skill},
                         {"commit", v.task->commit}, {"recorded", v.recorded}, {"current", v.current},
                         {"cause", v.cause}, {"detail", v.detail}, {"largest_error_mm", v.worst_mm},
                         {"physical", v.physical}, {"physical_largest_error_mm", v.physical_worst_mm}});
      j["test"] = tests;
    }
    out_json(j);
    if (test_error) return report(*test_error);
    return not_reproduced > 0 ? 1 : 0;
  }
  std::string t = "Imported " + std::to_string(rep->skills.size()) + " skills and " + std::to_string(rep->tasks) +
                  " tasks (" + std::to_string(rep->examples) + " examples) into " + rep->repo_dir +
                  (o.branch.empty() ? "" : " on branch " + o.branch) + " in " + std::to_string(rep->commits) + " commits\n";
  for (const auto& s : rep->skills) {
    t += "  " + s.name + ": " + std::to_string(s.versions) + (s.versions == 1 ? " version, " : " versions, ") +
         std::to_string(s.tasks) + (s.tasks == 1 ? " task" : " tasks") + "\n";
    for (const auto& c : s.conversions) t += "      converted: " + c + "\n";
  }
  if (!rep->primitives.empty()) {
    t += "core primitives (mapped to skl's):";
    for (const auto& p : rep->primitives) t += " " + p;
    t += "\n";
  }
  if (!rep->recovered.empty()) {
    t += "recovered from the memory folder's git history (deleted from the memory, deleted again last):\n";
    for (const auto& r : rep->recovered) t += "  " + r + "\n";
  }
  if (!rep->defects.empty()) {
    std::map<std::string, std::vector<const engine::CapDefect*>> by_kind;
    for (const auto& d : rep->defects) by_kind[d.kind].push_back(&d);
    t += "data defects (reported" + std::string(o.repair_stale ? "; stale initial scenes repaired" : ", not repaired") + "; " +
         std::to_string(rep->known_bad) + " tasks are marked KNOWN-BAD, which the accept gate does not count):\n";
    for (const auto& [kind, list] : by_kind) {
      t += "  " + kind + " (" + std::to_string(list.size()) + "):\n";
      for (const auto* d : list) t += "    " + d->where + ": " + d->detail + "\n";
    }
  }
  if (!rep->repaired.empty()) {
    t += "repaired (--repair-stale; the task's provenance says so):\n";
    for (const auto& r : rep->repaired) t += "  " + r + "\n";
  }
  if (o.test) {
    std::map<std::string, std::vector<const TaskVerdict*>> by_cause;
    for (const auto& v : verdicts) by_cause[v.cause].push_back(&v);
    t += "test: each task with the skills it was recorded with / with the current ones:\n";
    for (const auto& [cause, list] : by_cause) {
      t += "  " + cause + " (" + std::to_string(list.size()) + "):\n";
      for (const auto* v : list) {
        char err[48] = "";
        if (v->worst_mm > 0) std::snprintf(err, sizeof err, ", largest object error %.1f mm", v->worst_mm);
        t += "    " + v->recorded + "/" + v->current + "  " + v->task->skill + "  " + v->task->id + "  example " +
             v->task->example.substr(0, 8) + err + (v->detail.empty() ? "" : "\n        " + v->detail) + "\n";
      }
    }
    std::vector<const TaskVerdict*> differ;
    for (const auto& v : verdicts)
      if (v.physical != v.recorded) differ.push_back(&v);
    t += "physics: " + std::to_string(differ.size()) + " of " + std::to_string(verdicts.size()) +
         " tasks end otherwise with physical inertia than with the recorded 1 kg m^2 (skills as recorded)" +
         (differ.empty() ? "\n" : ":\n");
    for (const auto* v : differ) {
      char err[48] = "";
      if (v->physical_worst_mm > 0) std::snprintf(err, sizeof err, ", largest object error %.1f mm", v->physical_worst_mm);
      t += "    " + v->recorded + " -> " + v->physical + "  " + v->task->skill + "  " + v->task->id + "  example " +
           v->task->example.substr(0, 8) + err + "\n";
    }
    if (!differ.empty()) t += "  (replay them so: skl test --physics physical --task ID)\n";
  }
  t += rep->branch == "main" || o.branch.empty() ? "next: cd " + rep->repo_dir + " && skl log && skl test\n"
                                                 : "next: skl switch " + rep->branch + " && skl log && skl test, or skl merge " +
                                                       rep->branch + "\n";
  out(t);
  if (test_error) return report(*test_error);
  return not_reproduced > 0 ? 1 : 0;
}

}  // namespace

void setup_import(CLI::App& app) {
  auto* cmd = app.add_subcommand("import", "Bring a library of another system into skl");
  cmd->require_subcommand(1);
  auto o = std::make_shared<ImportOptions>();
  auto* cap = add_command(*cmd, "cap-options", "Import a cap_options memory folder as a new repository", o,
                          run_import_cap);
  cap->add_option("MEMORY_DIR", o->memory, "The memory folder (holding skill_library/ and example_library/)")->required();
  cap->add_option("DIR", o->dir, "The repository to create (default: <memory folder's name>-skl)");
  cap->add_option("--branch", o->branch,
                  "Import into the current repository instead, on this new branch (HEAD stays where it is)")
      ->type_name("NAME");
  cap->add_flag("--repair-stale", o->repair_stale,
                "Repair stale initial scenes: objects the example's code does not touch start where its recording ends "
                "(one rollout each; marked in the task's provenance)");
  cap->add_flag("--json", o->json, "Print the import report as JSON");
  cap->add_flag("--test", o->test,
                "Then run every task with the skill versions it was recorded with and with the current ones, "
                "classify each by cause, and list those whose outcome differs under --physics physical");
}

}  // namespace skl::cli
