// The workbench's teaching actions (docs/WORKBENCH.md "Teaching from the page"): each POST checks
// its input against the repository at once (a bad request is a 4xx and changes nothing), then
// runs the same engine call the command runs (engine::start_session, correct, hint, retry, back,
// pick, edit_turn, rerun, accept) as a job whose progress, turn and earlier-task results stream to
// the page (GET /api/jobs/events) and which the page can cancel (POST /api/jobs/cancel). Nothing
// the page sends runs outside the sandbox: code goes to the runtime as every rollout's does.
#include <httplib.h>

#include <optional>

#include "engine/files.h"
#include "engine/skills.h"
#include "engine/teach.h"
#include "runtime/runtime.h"
#include "web/body.h"
#include "web/jobs.h"
#include "web/routes.h"

namespace skl::web {

namespace {

using format::Json;

// What a teaching call needs, made in the job: the LLM client (when the call asks the LLM), the
// runtime, and the hooks that turn the engine's reports into the job's events.
struct Teacher {
  std::optional<engine::LlmClient> llm;
  std::optional<runtime::Runtime> rt;
  engine::TeachContext ctx;
};

Result<std::unique_ptr<Teacher>> make_teacher(const ServeOptions& o, engine::Repo& repo, Job& job, bool need_llm, int candidates) {
  auto t = std::make_unique<Teacher>();
  if (need_llm) {
    if (!o.llm_config) return Error::environment("this workbench has no LLM settings", "start it with 'skl serve'");
    SKL_TRY(engine::LlmConfig config, o.llm_config());
    SKL_TRY(engine::LlmClient client, engine::LlmClient::create(config));
    t->llm.emplace(std::move(client));
    t->ctx.llm = &*t->llm;
  }
  job.emit("progress", {{"line", "starting the sandboxed runtime…"}});
  SKL_TRY(runtime::Runtime rt, runtime::Runtime::start());
  t->rt.emplace(std::move(rt));
  t->ctx.runtime = &*t->rt;
  t->ctx.candidates = candidates;
  t->ctx.bug_fix_attempts = 1;
  engine::ensure_skl_dir(repo.workdir());
  t->ctx.pictures_dir = repo.workdir() + engine::k_session_pictures;
  t->ctx.cancel = &job.cancel_flag();
  t->ctx.progress = [&job](const std::string& line) { job.emit("progress", {{"line", line}}); };
  std::string workdir = repo.workdir();
  t->ctx.on_rollouts = [&job, workdir](const engine::Session& s, const engine::Turn& turn) {
    engine::Session preview = s;
    preview.turns.push_back(turn);
    job.emit("turn", {{"session", s.id}, {"turn", turn_json(workdir, preview, preview.turns.back())}});
  };
  t->ctx.on_prior = [&job](const engine::PriorResult& p) { job.emit("prior", prior_json(p)); };
  return t;
}

// The session the page acts on becomes the current one (as 'skl session switch' makes it), so the
// engine's turn calls, accept and abandon act on it; refused when it is closed or on another branch.
Status make_current(engine::Repo& repo, const std::string& id) {
  SKL_TRY(auto list, engine::list_sessions(repo));
  for (const auto& x : list)
    if (x.id == id && x.current) return ok();
  if (auto s = engine::switch_session(repo, id); !s) return s.error();
  return ok();
}

// The session named by the request, checked now as make_current will check it: it exists, is
// open, and was started on the branch checked out.
Result<engine::Session> open_session_of(engine::Repo& repo, const Body& b) {
  SKL_TRY(std::string id, b.text("session", true, 64));
  if (!id_ok(id)) return Error::invalid("no session '" + id + "'");
  SKL_TRY(engine::Session s, engine::load_session(repo, id));
  if (s.status != "open") return Error::invalid("session " + id + " is " + s.status, "start a new session");
  auto branch = repo.current_branch();
  if (!branch || *branch != s.branch)
    return Error::invalid("session " + id + " was started on branch '" + s.branch + "', and " +
                              (branch ? "'" + *branch + "' is checked out" : std::string("HEAD is detached")),
                          "switch to '" + s.branch + "' first (History)");
  if (s.turns.empty()) return Error::invalid("session " + id + " has no turn yet");
  return s;
}

Json failing_json(const std::vector<engine::PriorResult>& failing) {
  Json f = Json::array();
  for (const auto& p : failing) f.push_back(prior_json(p));
  return f;
}

}  // namespace

void install_teach_routes(httplib::Server& server, const ServeOptions& options, Jobs& jobs) {
  auto post = [&server, options](const char* path, PostHandler h) { post_json(server, options, path, std::move(h)); };
  // A job with a repository and a teacher of its own, on the job's thread.
  using TeachWork = std::function<Result<Json>(engine::Repo&, Teacher&, Job&)>;
  auto teach_job = [&jobs, options](const std::string& kind, const std::string& what, bool need_llm, int candidates,
                                    TeachWork work) -> Result<Json> {
    SKL_TRY(std::string id, jobs.start(kind, what, [options, need_llm, candidates, work](Job& job) -> Result<Json> {
      SKL_TRY(engine::Repo repo, engine::Repo::open(options.repo_dir, options.op));
      SKL_TRY(std::unique_ptr<Teacher> t, make_teacher(options, repo, job, need_llm, candidates));
      return work(repo, *t, job);
    }));
    return job_reply(id);
  };

  // A new skill from a header written in the page: {"name", "header", "message"}.
  post("/api/propose", [&jobs](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY_STATUS(jobs.idle());
    SKL_TRY(std::string name, b.text("name", true, 100));
    SKL_TRY_STATUS(format::check_skill_name(name));
    SKL_TRY(std::string header, b.text("header", true, k_max_code));
    SKL_TRY(std::string message, b.text("message", false));
    SKL_TRY(engine::CommitResult c, engine::propose_skill(repo, name, header, message.empty() ? "propose " + name : message));
    return Json{{"commit", c.commit}, {"subject", c.subject}};
  });

  // A new session: {"skill", "task", "scene" (a spec, a saved scene's name, or words), "seed", "candidates"}.
  post("/api/teach/start", [teach_job](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY(std::string skill, b.text("skill", true, 100));
    SKL_TRY(std::string task, b.text("task", true));
    SKL_TRY(std::string scene_text, b.text("scene", true));
    SKL_TRY(std::int64_t seed, b.integer("seed", 0, INT64_MAX, 0));
    SKL_TRY(std::int64_t candidates, b.integer("candidates", 1, 8, 1));
    SKL_TRY(engine::SkillVersion v, engine::resolve_skill(repo, {skill, ""}));
    SKL_TRY(engine::SceneChoice scene, engine::scene_or_words(&repo, scene_text, static_cast<std::uint64_t>(seed)));
    return teach_job("teach", "teaching " + v.name + ": " + task, true, static_cast<int>(candidates),
                     [=](engine::Repo& r, Teacher& t, Job& job) -> Result<Json> {
                       std::optional<engine::SceneSetup> setup;
                       format::Scene sc = scene.scene;
                       if (scene.words) {
                         job.emit("progress", {{"line", "setting the scene up from your words…"}});
                         SKL_TRY(engine::SceneSetup su, engine::setup_scene(t.ctx, scene_text, task, static_cast<std::uint64_t>(seed)));
                         sc = su.scene;
                         setup = std::move(su);
                       }
                       SKL_TRY(engine::Session s, engine::start_session(r, t.ctx, v.name, task, sc, static_cast<std::uint64_t>(seed),
                                                                        setup ? &*setup : nullptr));
                       return Json{{"session", session_json(r.workdir(), s)}};
                     });
  });

  // The next turn of a session: {"session", "action": correct|hint|retry|rerun|back|pick|edit, …}.
  post("/api/teach/turn", [teach_job](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY(engine::Session session, open_session_of(repo, b));
    const std::string id = session.id;
    SKL_TRY(std::string action, b.text("action", true, 16));
    SKL_TRY(std::int64_t candidates, b.integer("candidates", 1, 8, 1));
    std::string text, source, task_code;
    int n = 0;
    bool need_llm = action == "correct" || action == "hint" || action == "retry";
    if (action == "correct" || action == "hint") {
      SKL_TRY(text, b.text("text", true));
    } else if (action == "back" || action == "pick") {
      // back: an earlier turn of the session; pick: a candidate of its current turn.
      bool back = action == "back";
      std::int64_t most = back ? static_cast<std::int64_t>(session.turns.size()) : static_cast<std::int64_t>(session.turns.back().candidates.size());
      SKL_TRY(std::int64_t k, b.integer(back ? "turn" : "candidate", 0, 100000, 0));
      if (k == 0) return Error::invalid(std::string("the request needs \"") + (back ? "turn" : "candidate") + "\"");
      if (k > most)
        return Error::invalid("session " + id + (back ? " has " + std::to_string(most) + " turns; there is no turn "
                                                      : "'s current turn has " + std::to_string(most) + " candidate(s); there is no candidate ") +
                              std::to_string(k));
      n = static_cast<int>(k);
    } else if (action == "edit") {
      SKL_TRY(source, b.text("skill_source", true, k_max_code));
      SKL_TRY(task_code, b.text("task_code", true, k_max_code));
      SKL_TRY(text, b.text("text", false));
    } else if (action != "retry" && action != "rerun") {
      return Error::invalid("no action '" + action + "'", "one of correct, hint, retry, rerun, back, pick, edit");
    }
    return teach_job("turn", action + " on session " + id, need_llm, static_cast<int>(candidates),
                     [=](engine::Repo& r, Teacher& t, Job&) -> Result<Json> {
                       SKL_TRY_STATUS(make_current(r, id));
                       Result<engine::Session> s = Error::invalid("no action");
                       if (action == "correct") s = engine::correct(r, t.ctx, text);
                       else if (action == "hint") s = engine::hint(r, t.ctx, text);
                       else if (action == "retry") s = engine::retry(r, t.ctx);
                       else if (action == "rerun") s = engine::rerun(r, t.ctx);
                       else if (action == "back") s = engine::back(r, t.ctx, n);
                       else if (action == "pick") s = engine::pick(r, t.ctx, n);
                       else s = engine::edit_turn(r, t.ctx, source, task_code, text);
                       if (!s) return s.error();
                       return Json{{"session", session_json(r.workdir(), *s)}};
                     });
  });

  // Accept: {"session", "force"}; the gate's results stream as "prior" events; a refused accept
  // is a result with "accepted": false and the failing tasks.
  post("/api/teach/accept", [teach_job](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY(engine::Session session, open_session_of(repo, b));
    const std::string id = session.id;
    SKL_TRY(bool force, b.flag("force"));
    return teach_job("accept", "accepting session " + id, false, 1, [=](engine::Repo& r, Teacher& t, Job&) -> Result<Json> {
      SKL_TRY_STATUS(make_current(r, id));
      SKL_TRY(engine::AcceptResult a, engine::accept(r, t.ctx, force));
      bool accepted = a.failing.empty() || a.forced;
      return Json{{"accepted", accepted}, {"commit", accepted ? a.commit.commit : ""}, {"subject", accepted ? a.commit.subject : ""},
                  {"task", accepted ? a.task_id : ""}, {"forced", a.forced}, {"merged", a.merged}, {"failing", failing_json(a.failing)},
                  {"skill", a.skill}, {"session", id}};
    });
  });

  // Abandon: {"session", "text"}; quick, answered at once.
  post("/api/teach/abandon", [&jobs](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY_STATUS(jobs.idle());
    SKL_TRY(engine::Session session, open_session_of(repo, b));
    const std::string id = session.id;
    SKL_TRY(std::string why, b.text("text", false));
    SKL_TRY_STATUS(make_current(repo, id));
    SKL_TRY(engine::CommitResult c, engine::abandon(repo, why));
    return Json{{"commit", c.commit}, {"subject", c.subject}, {"session", id}};
  });

  post("/api/jobs/cancel", [&jobs](engine::Repo&, const Body& b) -> Result<Json> {
    SKL_TRY(std::string id, b.text("job", true, 32));
    SKL_TRY_STATUS(jobs.cancel(id));
    return Json{{"job", id}, {"cancelling", true}};
  });

  server.Get("/api/jobs", [&jobs](const httplib::Request&, httplib::Response& res) { send_json(res, jobs.status()); });

  // A job's events so far, at once: ?job=ID[&after=N] (what the stream sends, for scripts).
  server.Get("/api/job", [&jobs](const httplib::Request& req, httplib::Response& res) {
    std::string id = req.get_param_value("job");
    auto s = jobs.events(id, 0, std::chrono::milliseconds(0));
    if (!s.known) return send_error(res, 404, "no job '" + id + "'", "");
    Json ev = Json::array();
    for (const auto& e : s.events) ev.push_back({{"seq", e.seq}, {"type", e.type}, {"data", e.data}});
    send_json(res, {{"job", id}, {"ended", s.ended}, {"events", ev}});
  });

  // The stream: server-sent events "id: N / event: TYPE / data: JSON", from after the
  // Last-Event-ID the browser sends when it reconnects (or ?after=N); it ends after the job's
  // last event ("result" or "failure").
  server.Get("/api/jobs/events", [&jobs](const httplib::Request& req, httplib::Response& res) {
    std::string id = req.get_param_value("job");
    if (!jobs.known(id)) return send_error(res, 404, "no job '" + id + "'", "");
    std::string from = req.get_header_value("Last-Event-ID");
    if (from.empty()) from = req.get_param_value("after");
    auto after = std::make_shared<std::uint64_t>(0);
    if (!from.empty() && from.size() < 10 && from.find_first_not_of("0123456789") == std::string::npos) *after = std::stoull(from);
    res.set_chunked_content_provider("text/event-stream", [&jobs, id, after](size_t, httplib::DataSink& sink) {
      auto s = jobs.events(id, *after, std::chrono::seconds(10));
      std::string out;
      for (const auto& e : s.events) {
        out += "id: " + std::to_string(e.seq) + "\nevent: " + e.type + "\ndata: " + e.data.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n\n";
        *after = e.seq;
      }
      if (out.empty()) out = ": still running\n\n";  // a comment: shows a closed page's connection up
      if (!sink.write(out.data(), out.size())) return false;
      if (!s.known || s.ended || jobs.stopping()) sink.done();
      return true;
    });
  });
}

}  // namespace skl::web
