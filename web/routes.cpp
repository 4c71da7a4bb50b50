// The workbench's JSON routes: each opens the repository afresh (so the page sees what the CLI
// did meanwhile), calls the engine as the commands do, and turns the result into JSON. Files of
// a turn (pictures, playback) are found from the session id and turn number the route checked,
// never from a path a record names.
#include "web/routes.h"

#include "web/jobs.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>

#include "engine/files.h"
#include "engine/graph.h"
#include "engine/history.h"
#include "engine/oplog.h"
#include "engine/retrieval.h"
#include "engine/skills.h"
#include "engine/status.h"
#include "engine/tasks.h"
#include "engine/teach.h"
#include "engine/testing.h"
#include "repo_format/sha256.h"
#include "sim/arm.h"
#include "sim/pictures.h"
#include "sim/render.h"

namespace skl::web {

namespace {

using format::Json;
namespace fs = std::filesystem;


// A route's body: gets the repository, answers from it; an Error becomes its 4xx or 5xx.
using Handler = std::function<Result<Json>(engine::Repo&, const httplib::Request&)>;

std::string param(const httplib::Request& req, const char* name) { return req.has_param(name) ? req.get_param_value(name) : ""; }

Result<int> int_param(const httplib::Request& req, const char* name, int lo, int hi, int fallback) {
  std::string v = param(req, name);
  if (v.empty()) return fallback;
  if (v.size() > 9 || !std::all_of(v.begin(), v.end(), [](unsigned char c) { return std::isdigit(c); }))
    return Error::invalid(std::string(name) + " must be a whole number, got '" + v + "'");
  int n = std::stoi(v);
  if (n < lo || n > hi) return Error::invalid(std::string(name) + " must be from " + std::to_string(lo) + " to " + std::to_string(hi));
  return n;
}

Json summary_json(const engine::SkillSummary& s) {
  return {{"id", s.id}, {"name", s.name}, {"status", s.status}, {"description", s.description}, {"versions", s.versions}, {"calls", s.calls}};
}

Json row_json(const engine::LogRow& r) {
  return {{"commit", r.oid}, {"parents", r.parents}, {"author", r.author}, {"email", r.email}, {"time", r.time},
          {"subject", r.subject}, {"body", r.body}, {"trailers", r.trailers}, {"event", r.event}, {"skills", r.skills}};
}

// The last recorded test results at `commit` (its test note), if any.
Result<std::optional<Json>> results_at(engine::Repo& repo, const std::string& commit) {
  if (commit.empty()) return std::optional<Json>{};
  return engine::recorded_results(repo, commit);
}

// A skill's tasks, each with its last recorded result (`last`) when the note has one.
Json tasks_json(const std::vector<engine::TaskEntry>& tasks, const std::string& skill_id, const std::optional<Json>& note) {
  Json out = Json::array();
  for (const auto& t : tasks) {
    if (t.task.skill_id != skill_id) continue;
    Json tj = {{"id", t.task.id}, {"instruction", t.task.instruction}, {"checks", t.task.checks}, {"known_bad", t.task.known_bad}};
    if (note && note->contains("tasks") && (*note)["tasks"].contains(t.task.id)) tj["last"] = (*note)["tasks"][t.task.id];
    out.push_back(tj);
  }
  return out;
}

Json rollout_json(const engine::TurnRollout& t) {
  return {{"ok", t.ok}, {"error", t.error}, {"account", t.account}, {"messages", t.messages}, {"warnings", t.warnings}};
}

// A repository's state as the page polls it every two seconds: the branch and its tip, the
// sessions and the last operation, digested (no working-tree scan: skl status does that).
Result<Json> state(engine::Repo& repo, const httplib::Request&) {
  engine::LogRequest lq;
  lq.limit = 1;
  lq.with_body = false;
  SKL_TRY(engine::LogResult log, engine::log(repo, lq));
  std::string branch = log.branch_ref.rfind("refs/heads/", 0) == 0 ? log.branch_ref.substr(11) : "";
  SKL_TRY(auto sessions, engine::list_sessions(repo));
  std::string current, all = branch + " " + log.head + "\n";
  for (const auto& s : sessions) {
    all += s.id + " " + s.head + " " + s.status + "\n";
    if (s.current) current = s.id;
  }
  SKL_TRY(auto ops, engine::op_log(repo, 1));
  if (!ops.empty()) all += "op " + ops.front().id + "\n";
  return Json{{"state", format::sha256_hex(all)}, {"branch", branch}, {"head", log.head},
              {"head_subject", log.rows.empty() ? "" : log.rows.front().subject}, {"session", current}, {"workdir", repo.workdir()}};
}

Result<Json> library(engine::Repo& repo, const httplib::Request&) {
  SKL_TRY(engine::StatusReport st, engine::status(repo));
  SKL_TRY(auto tasks, engine::list_tasks(repo, ""));
  SKL_TRY(std::optional<Json> note, results_at(repo, st.head));
  std::map<std::string, std::vector<std::string>> callers;
  for (const auto& s : st.skills)
    for (const auto& c : s.calls) callers[c].push_back(s.name);
  Json skills = Json::array();
  for (const auto& s : st.skills) {
    Json j = summary_json(s);
    j["callers"] = callers[s.name];
    j["tasks"] = tasks_json(tasks, s.id, note);
    skills.push_back(j);
  }
  return Json{{"branch", st.branch}, {"head", st.head}, {"head_subject", st.head_subject}, {"skills", skills},
              {"tested", note ? Json((*note).value("summary", Json::object())) : Json(nullptr)}, {"problems", st.problems}};
}

Result<Json> search(engine::Repo& repo, const httplib::Request& req) {
  engine::RetrievalQuery q;
  q.text = param(req, "q");
  SKL_TRY(int k, int_param(req, "k", 1, 50, 10));
  q.k = static_cast<size_t>(k);
  SKL_TRY(engine::RetrievalResult r, engine::search(repo, q));
  auto hits = [](const std::vector<engine::RetrievalHit>& v) {
    Json a = Json::array();
    for (const auto& h : v)
      a.push_back({{"id", h.id}, {"text", h.text}, {"detail", h.detail}, {"score", h.score}, {"reason", h.reason}, {"forced", h.forced}});
    return a;
  };
  return Json{{"backend", r.backend}, {"tasks", hits(r.tasks)}, {"skills", hits(r.skills)}, {"notes", r.notes}};
}

Result<Json> skill(engine::Repo& repo, const httplib::Request& req) {
  std::string name = param(req, "name");
  if (name.empty()) return Error::invalid("which skill? (?name=NAME)");
  std::string version = param(req, "version");
  SKL_TRY(engine::SkillRef ref, engine::parse_skill_ref(version.empty() ? name : name + "@" + version));
  SKL_TRY(engine::SkillVersion v, engine::resolve_skill(repo, ref));
  engine::LogRequest lq;
  lq.skill = name;
  SKL_TRY(engine::LogResult log, engine::log(repo, lq));
  Json versions = Json::array();
  for (const auto& r : log.rows) versions.push_back(row_json(r));
  SKL_TRY(auto tasks, engine::list_tasks(repo, ""));
  SKL_TRY(std::optional<Json> note, results_at(repo, log.head));
  Json ts = tasks_json(tasks, v.id, note);
  return Json{{"id", v.id}, {"name", v.name}, {"status", v.status}, {"description", v.description}, {"source", v.source},
              {"commit", v.commit}, {"version", v.version}, {"version_count", v.version_count}, {"version_commit", v.version_commit},
              {"event", v.event}, {"calls", v.calls}, {"callers", v.callers}, {"log", versions}, {"tasks", ts}};
}

Result<Json> diff(engine::Repo& repo, const httplib::Request& req) {
  std::string name = param(req, "name");
  if (name.empty()) return Error::invalid("which skill? (?name=NAME&from=REV&to=REV)");
  std::string from = param(req, "from"), to = param(req, "to");
  SKL_TRY(engine::SkillRef a, engine::parse_skill_ref(from.empty() ? name : name + "@" + from));
  SKL_TRY(engine::SkillRef b, engine::parse_skill_ref(to.empty() ? name : name + "@" + to));
  SKL_TRY(engine::SkillDiff d, engine::diff_skill(repo, a, b, from.empty()));
  Json hunks = Json::array();
  for (const auto& h : d.hunks) {
    Json lines = Json::array();
    for (const auto& l : h.lines) lines.push_back({std::string(1, l.origin), l.content});
    hunks.push_back({{"header", h.header}, {"lines", lines}});
  }
  return Json{{"from", {{"version", d.from.version}, {"commit", d.from.commit}, {"source", d.from.source}}},
              {"to", {{"version", d.to.version}, {"commit", d.to.commit}, {"source", d.to.source}}},
              {"patch", d.patch}, {"hunks", hunks}, {"added", d.added}, {"removed", d.removed}};
}

Result<Json> history(engine::Repo& repo, const httplib::Request& req) {
  SKL_TRY(int limit, int_param(req, "limit", 1, 10000, 200));
  engine::LogRequest lq;
  lq.limit = static_cast<size_t>(limit);
  SKL_TRY(engine::LogResult log, engine::log(repo, lq));
  // The commit graph in lanes, as skl log --graph draws it: each row's prefix, and the lines that
  // join lanes before it and open lanes after it.
  Json rows = Json::array();
  engine::GraphDrawer graph;
  std::vector<std::string> before, after;
  for (const auto& r : log.rows) {
    Json j = row_json(r);
    j["graph"] = graph.next({r.oid, r.parents}, before, after);
    j["graph_before"] = before;
    j["graph_after"] = after;
    rows.push_back(j);
  }
  SKL_TRY(auto ops, engine::op_log(repo, 30));
  Json oj = Json::array();
  for (const auto& o : ops) oj.push_back({{"id", o.id}, {"kind", o.kind}, {"description", o.description}, {"command", o.command},
                                          {"user", o.user}, {"time", o.time}, {"target", o.target}});
  SKL_TRY(std::optional<engine::OpRecord> next, engine::undo_target(repo));
  Json undo = next ? Json{{"id", next->id}, {"kind", next->kind}, {"description", next->description}} : Json(nullptr);
  std::string branch = log.branch_ref.rfind("refs/heads/", 0) == 0 ? log.branch_ref.substr(11) : "";
  return Json{{"branch", branch}, {"head", log.head}, {"commits", rows}, {"ops", oj}, {"undo", undo}};
}

Result<Json> sessions(engine::Repo& repo, const httplib::Request&) {
  SKL_TRY(auto list, engine::list_sessions(repo));
  Json a = Json::array();
  for (auto it = list.rbegin(); it != list.rend(); ++it)
    a.push_back({{"id", it->id}, {"skill", it->skill}, {"instruction", it->instruction}, {"branch", it->branch},
                 {"status", it->status}, {"turns", it->turns}, {"current", it->current}, {"started_ms", it->started_ms}});
  return Json{{"sessions", a}};
}

Result<Json> session(engine::Repo& repo, const httplib::Request& req) {
  std::string id = param(req, "id");
  if (!id.empty() && !id_ok(id)) return Error::invalid("no session '" + id + "'");
  SKL_TRY(engine::Session s, engine::load_session(repo, id));
  return session_json(repo.workdir(), s);
}

Result<Json> undo_op(engine::Repo& repo, const Body& body) {
  // The operation the page showed as the one undo reverses: the engine refuses, under the writer
  // lock, when another has become it meanwhile (the CLI changed something).
  SKL_TRY(std::string op, body.text("op", false, 64));
  if (op.empty()) return Error::invalid("the request names the operation to undo, as {\"op\": \"<its id>\"}");
  SKL_TRY(engine::UndoResult u, engine::undo_reopening(repo, op));
  return Json{{"undone", {{"id", u.undone.id}, {"kind", u.undone.kind}, {"description", u.undone.description}}},
              {"session_reopened", u.session_reopened}};
}

}  // namespace

int status_of(ErrorKind k) {
  switch (k) {
    case ErrorKind::invalid: return 400;
    case ErrorKind::not_found: return 404;
    case ErrorKind::conflict: return 409;
    case ErrorKind::failed: return 422;
    case ErrorKind::environment: return 503;
  }
  return 500;
}

void send_failure(httplib::Response& res, const Error& e) { send_error(res, status_of(e.kind), e.message, e.hint); }

bool id_ok(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](unsigned char c) { return std::isalnum(c) || c == '-' || c == '_'; });
}

std::string turn_dir(const std::string& workdir, const std::string& id, int turn, size_t candidates, size_t candidate) {
  return engine::turn_pictures_dir(workdir + engine::k_session_pictures, id, turn, candidates, candidate);
}

Json turn_json(const std::string& workdir, const engine::Session& s, const engine::Turn& t) {
  Json cands = Json::array();
  for (size_t c = 0; c < t.candidates.size(); ++c) {
    const auto& cand = t.candidates[c];
    std::string dir = turn_dir(workdir, s.id, t.number, t.candidates.size(), c);
    std::error_code ec;
    cands.push_back({{"skill_source", cand.skill_source}, {"task_code", cand.task_code}, {"rollout", rollout_json(cand.rollout)},
                     {"bug_fix", cand.bug_fix}, {"playback", fs::is_regular_file(dir + "/playback.json", ec)},
                     {"pictures", fs::is_regular_file(dir + "/end.png", ec)}});
  }
  // The code diff against the turn this one continued from (its chosen attempt).
  std::string before;
  for (const auto& p : s.turns)
    if (p.number == t.continues) before = p.current().skill_source;
  Json prior = Json::array();
  for (const auto& p : t.prior) prior.push_back(prior_json(p));
  return {{"number", t.number}, {"continues", t.continues}, {"event", t.event}, {"text", t.text}, {"chosen", t.chosen},
          {"commit", t.commit}, {"candidates", cands}, {"prior", prior},
          {"diff", t.continues > 0 ? engine::text_diff(before, t.current().skill_source, format::skill_source_path(s.skill)) : ""}};
}

Json prior_json(const engine::PriorResult& p) {
  return {{"task", p.task}, {"instruction", p.instruction}, {"skill", p.skill}, {"result", p.result}, {"reason", p.reason}};
}

Json session_json(const std::string& workdir, const engine::Session& s) {
  Json turns = Json::array();
  for (const auto& t : s.turns) turns.push_back(turn_json(workdir, s, t));
  return {{"id", s.id}, {"skill", s.skill}, {"instruction", s.instruction}, {"branch", s.branch}, {"status", s.status},
          {"seed", s.seed}, {"scene", format::to_json(s.scene)}, {"turns", turns}};
}

void post_json(httplib::Server& server, const ServeOptions& options, const char* path, PostHandler h) {
  server.Post(path, [options, h](const httplib::Request& req, httplib::Response& res) {
    auto body = Body::parse(req.body);
    if (!body) return send_failure(res, body.error());
    auto repo = engine::Repo::open(options.repo_dir, options.op);
    if (!repo) return send_failure(res, repo.error());
    auto out = h(*repo, *body);
    if (!out) return send_failure(res, out.error());
    send_json(res, *out);
  });
}

void install_routes(httplib::Server& server, const ServeOptions& options, Jobs& jobs) {
  auto wrap = [options](Handler h) {
    return [options, h](const httplib::Request& req, httplib::Response& res) {
      auto repo = engine::Repo::open(options.repo_dir, options.op);
      if (!repo) return send_failure(res, repo.error());
      Result<Json> out = h(*repo, req);
      if (!out) return send_failure(res, out.error());
      send_json(res, *out);
    };
  };
  server.Get("/api/state", wrap(state));
  server.Get("/api/library", wrap(library));
  server.Get("/api/search", wrap(search));
  server.Get("/api/skill", wrap(skill));
  server.Get("/api/diff", wrap(diff));
  server.Get("/api/history", wrap(history));
  server.Get("/api/sessions", wrap(sessions));
  server.Get("/api/session", wrap(session));
  post_json(server, options, "/api/undo", [&jobs](engine::Repo& repo, const Body& b) -> Result<Json> {
    SKL_TRY_STATUS(jobs.idle());
    return undo_op(repo, b);
  });
  install_teach_routes(server, options, jobs);
  install_test_routes(server, options, jobs);

  // A turn's files: ?id=SESSION&turn=N[&candidate=C]&file=playback.json|start.png|end.png|rollout.gif
  server.Get("/api/turn-file", [options](const httplib::Request& req, httplib::Response& res) {
    auto repo = engine::Repo::open(options.repo_dir, options.op);
    if (!repo) return send_failure(res, repo.error());
    std::string id = param(req, "id"), file = param(req, "file");
    static const std::vector<std::string> files = {"playback.json", "start.png", "end.png", "rollout.gif"};
    if (!id_ok(id)) return send_error(res, 400, "no session '" + id + "'", "");
    if (std::find(files.begin(), files.end(), file) == files.end())
      return send_error(res, 400, "file is one of playback.json, start.png, end.png, rollout.gif", "");
    auto turn = int_param(req, "turn", 1, 100000, 0);
    auto cand = int_param(req, "candidate", 0, 64, 0);
    if (!turn) return send_failure(res, turn.error());
    if (!cand) return send_failure(res, cand.error());
    auto s = engine::load_session(*repo, id);
    if (!s) return send_failure(res, s.error());
    const engine::Turn* t = nullptr;
    for (const auto& x : s->turns)
      if (x.number == *turn) t = &x;
    // The turn after the last may be running (its rollouts done, its earlier tasks not yet): its
    // files are there before its record, and `of` says how many candidates it has.
    auto of = int_param(req, "of", 1, 8, 1);
    if (!of) return send_failure(res, of.error());
    size_t count = t ? t->candidates.size() : static_cast<size_t>(*of);
    bool running = !t && *turn == static_cast<int>(s->turns.size()) + 1;
    if ((!t && !running) || static_cast<size_t>(*cand) >= count)
      return send_error(res, 404, "session " + id + " has no turn " + std::to_string(*turn) + " candidate " + std::to_string(*cand), "");
    std::string path = turn_dir(repo->workdir(), id, *turn, count, static_cast<size_t>(*cand)) + "/" + file;
    // No directory on the way may be a link either (read_untrusted_file refuses only a linked file).
    std::error_code ec;
    for (fs::path p = fs::path(path).parent_path(); p.string().size() > repo->workdir().size(); p = p.parent_path())
      if (fs::is_symlink(fs::symlink_status(p, ec)))
        return send_error(res, 403, p.string() + " is a symbolic link; the workbench does not follow it", "");
    auto bytes = engine::read_untrusted_file(path, 64u << 20, "64 MB");
    if (!bytes) return send_error(res, 404, "no " + file + " for this turn (it was rolled out without pictures)", "");
    res.set_content(*bytes, file == "playback.json" ? "application/json" : file == "rollout.gif" ? "image/gif" : "image/png");
  });

  // A task's initial scene, drawn: ?id=TASK
  server.Get("/api/task-picture", [options](const httplib::Request& req, httplib::Response& res) {
    auto repo = engine::Repo::open(options.repo_dir, options.op);
    if (!repo) return send_failure(res, repo.error());
    auto t = engine::find_task(*repo, param(req, "id"));
    if (!t) return send_failure(res, t.error());
    auto png = sim::encode_png(sim::render(sim::frame_with_arm(t->task.scene, sim::home_joints()), sim::View::perspective, 320, 240));
    if (!png) return send_failure(res, png.error());
    res.set_content(std::string(png->begin(), png->end()), "image/png");
  });
}

}  // namespace skl::web
