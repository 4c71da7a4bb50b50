// The workbench's Tests page and the skill page's behavioural diff: `skl test` and `skl diff
// --behaviour` as jobs (engine::run_tests, engine::behaviour_diff) whose progress and per-task
// results stream to the page, with the failing tasks' pictures; and the branches History lists.
#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "engine/files.h"
#include "engine/history.h"
#include "engine/merge.h"
#include "engine/testing.h"
#include "web/body.h"
#include "web/jobs.h"
#include "web/routes.h"

namespace skl::web {

namespace {

using format::Json;
namespace fs = std::filesystem;

// A task's result as the page shows it: its outcome, reason, trials and per-trial diagnostics
// (what the oracle checked and found, the code's error), without the scenes.
Json result_json(const engine::TaskResult& r) {
  Json j = engine::to_json(r);
  for (auto& t : j["trial_results"]) {
    t.erase("initial_scene");
    t.erase("final_scene");
  }
  j.erase("cache_key");
  j["pictures"] = !r.pictures.empty();
  return j;
}

}  // namespace

void install_test_routes(httplib::Server& server, const ServeOptions& options, Jobs& jobs) {
  auto post = [&server, options](const char* path, PostHandler h) { post_json(server, options, path, std::move(h)); };

  // skl test: {"skill" (empty: every task), "trials", "jitter_mm", "jitter_deg", "no_cache", "record"}.
  post("/api/test", [&jobs, options](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY(std::string skill, b.text("skill", false, 100));
    SKL_TRY(std::int64_t trials, b.integer("trials", 1, 100, 1));
    SKL_TRY(double jmm, b.real("jitter_mm", 0, 100, 0));
    SKL_TRY(double jdeg, b.real("jitter_deg", 0, 180, 0));
    SKL_TRY(bool no_cache, b.flag("no_cache"));
    SKL_TRY(bool record, b.flag("record"));
    if (!skill.empty()) {
      auto v = engine::resolve_skill(repo, {skill, ""});
      if (!v) return v.error();
    }
    engine::TestOptions o;
    if (!skill.empty()) o.skills = {skill};
    o.trials = static_cast<int>(trials);
    o.jitter_mm = jmm;
    o.jitter_deg = jdeg;
    o.use_cache = !no_cache;
    std::string what = "testing " + (skill.empty() ? std::string("every task") : skill + "'s tasks and its callers'");
    SKL_TRY(std::string id, jobs.start("test", what, [options, o, record](Job& job) mutable -> Result<Json> {
      SKL_TRY(engine::Repo r, engine::Repo::open(options.repo_dir, options.op));
      engine::ensure_skl_dir(r.workdir());
      o.artifacts_dir = r.workdir() + ".skl/artifacts";
      o.cancel = &job.cancel_flag();
      o.progress = [&job](int done, int total, int cached, const std::string& last) {
        job.emit("progress", {{"line", std::to_string(done) + "/" + std::to_string(total) + " done (" + std::to_string(cached) + " cached), last " + last},
                              {"done", done}, {"total", total}, {"cached", cached}});
      };
      o.on_result = [&job](const engine::TaskResult& t) { job.emit("task", result_json(t)); };
      SKL_TRY(engine::TestRun run, engine::run_tests(r, o));
      // The failing tasks' pictures are drawn after the rollouts: their results as they end up.
      Json results = Json::array();
      for (const auto& t : run.results) results.push_back(result_json(t));
      if (record) SKL_TRY_STATUS(engine::record_results(r, run));
      return Json{{"commit", run.commit}, {"results", results}, {"recorded", record},
                  {"summary", {{"passed", run.passed()}, {"failed", run.failed()}, {"flaky", run.flaky()}, {"errors", run.errors()},
                               {"skipped", run.skipped()}, {"known_bad", run.known_bad()}, {"cached", run.cached},
                               {"rollouts", run.rollouts}, {"wall_ms", run.wall_ms}}}};
    }));
    return job_reply(id);
  });

  // skl diff --behaviour NAME@FROM NAME@TO: {"name", "from", "to"} (empty: as the diff route).
  post("/api/behaviour", [&jobs, options](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY(std::string name, b.text("name", true, 100));
    SKL_TRY(std::string from, b.text("from", false, 200));
    SKL_TRY(std::string to, b.text("to", false, 200));
    SKL_TRY(engine::SkillRef ra, engine::parse_skill_ref(from.empty() ? name : name + "@" + from));
    SKL_TRY(engine::SkillRef rb, engine::parse_skill_ref(to.empty() ? name : name + "@" + to));
    SKL_TRY(engine::SkillDiff d, engine::diff_skill(repo, ra, rb, from.empty()));
    std::string what = "comparing the behaviour of " + d.from.name + " v" + std::to_string(d.from.version) + " and v" + std::to_string(d.to.version);
    SKL_TRY(std::string id, jobs.start("behaviour", what, [options, d](Job& job) -> Result<Json> {
      SKL_TRY(engine::Repo r, engine::Repo::open(options.repo_dir, options.op));
      engine::TestOptions o;
      o.cancel = &job.cancel_flag();
      o.progress = [&job](int done, int total, int cached, const std::string&) {
        job.emit("progress", {{"line", std::to_string(done) + "/" + std::to_string(total) + " done (" + std::to_string(cached) + " cached)"}});
      };
      SKL_TRY(auto rows, engine::behaviour_diff(r, d.to.name, d.from.source, d.to.source, o));
      Json out = Json::array();
      for (const auto& x : rows)
        out.push_back({{"task", x.task}, {"skill", x.skill}, {"instruction", x.instruction}, {"changed", x.changed},
                       {"a", {{"result", std::string(engine::to_string(x.a))}, {"reason", x.reason_a}, {"max_error_mm", x.error_a_mm}}},
                       {"b", {{"result", std::string(engine::to_string(x.b))}, {"reason", x.reason_b}, {"max_error_mm", x.error_b_mm}}}});
      return Json{{"from", {{"version", d.from.version}, {"commit", d.from.commit}}},
                  {"to", {{"version", d.to.version}, {"commit", d.to.commit}}}, {"tasks", out}};
    }));
    return job_reply(id);
  });

  // A failing task's pictures from the last run: ?task=ID&file=expected.png|actual.png
  server.Get("/api/test-picture", [options](const httplib::Request& req, httplib::Response& res) {
    auto repo = engine::Repo::open(options.repo_dir, options.op);
    if (!repo) return send_failure(res, repo.error());
    std::string task = req.get_param_value("task"), file = req.get_param_value("file");
    if (!id_ok(task)) return send_error(res, 400, "no task '" + task + "'", "");
    if (file != "expected.png" && file != "actual.png") return send_error(res, 400, "file is expected.png or actual.png", "");
    std::string dir = repo->workdir() + ".skl/artifacts";
    std::error_code ec;
    for (const std::string& p : {repo->workdir() + ".skl", dir, dir + "/" + task})
      if (fs::is_symlink(fs::symlink_status(p, ec))) return send_error(res, 403, p + " is a symbolic link; the workbench does not follow it", "");
    auto bytes = engine::read_untrusted_file(dir + "/" + task + "/" + file, 64u << 20, "64 MB");
    if (!bytes) return send_error(res, 404, "no " + file + " for task " + task + " (it did not fail in the last run)", "");
    res.set_content(*bytes, "image/png");
  });

  server.Get("/api/branches", [options](const httplib::Request&, httplib::Response& res) {
    auto repo = engine::Repo::open(options.repo_dir, options.op);
    if (!repo) return send_failure(res, repo.error());
    auto list = engine::list_branches(*repo);
    if (!list) return send_failure(res, list.error());
    Json a = Json::array();
    for (const auto& x : *list) a.push_back({{"name", x.name}, {"commit", x.commit}, {"subject", x.subject}, {"current", x.current}});
    send_json(res, {{"branches", a}});
  });

  // skl switch BRANCH: {"branch"}.
  post("/api/switch", [&jobs](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY_STATUS(jobs.idle());
    SKL_TRY(std::string name, b.text("branch", true, 255));
    SKL_TRY_STATUS(engine::check_branch_name(name));
    SKL_TRY(engine::BranchInfo info, engine::switch_branch(repo, name, false));
    return Json{{"branch", info.name}, {"commit", info.commit}};
  });
}

}  // namespace skl::web
