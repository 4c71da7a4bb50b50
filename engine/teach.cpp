#include "engine/teach.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>

#include "engine/files.h"
#include "engine/index.h"
#include "engine/oplog.h"
#include "engine/repo_impl.h"
#include "engine/retrieval.h"
#include "engine/tasks.h"
#include "engine/testing.h"
#include "engine/workdir.h"
#include "prompts/answer.h"
#include "prompts/prompts.h"
#include "repo_format/message.h"
#include "runtime/runtime.h"
#include "sim/account.h"
#include "sim/pictures.h"
#include "sim/playback.h"
#include "sim/scene_spec.h"

namespace skl::engine {
namespace {

namespace fs = std::filesystem;
using format::Json;

// A turn stopped through TeachContext::cancel, worded as an interrupted LLM call is.
Error interrupted_error() { return Error::failed("interrupted", "the turn was stopped; the session is unchanged"); }


std::string session_file(const std::string& id) { return "sessions/" + id + "/session.json"; }
std::string turn_file(const std::string& id, int n) {
  char b[32];
  std::snprintf(b, sizeof b, "turn-%03d.json", n);
  return "sessions/" + id + "/" + b;
}
std::string current_file(RepoImpl& r) { return r.skl_dir + "session"; }

// ---- records ----

Json rollout_json(const TurnRollout& t) {
  return {{"ok", t.ok},           {"error", t.error},
          {"account", t.account}, {"messages", t.messages},
          {"warnings", t.warnings}, {"initial_scene", format::to_json(t.initial_scene)},
          {"final_scene", format::to_json(t.final_scene)}, {"pictures", t.pictures}};
}
TurnRollout rollout_from(const Json& j) {
  TurnRollout t;
  t.ok = j.at("ok").get<bool>();
  t.error = j.at("error").get<std::string>();
  t.account = j.at("account").get<std::vector<std::string>>();
  t.messages = j.at("messages").get<std::vector<std::string>>();
  t.warnings = j.at("warnings").get<std::vector<std::string>>();
  t.initial_scene = format::scene_from_json_at(j.at("initial_scene"), "$.initial_scene");
  t.final_scene = format::scene_from_json_at(j.at("final_scene"), "$.final_scene");
  t.pictures = j.at("pictures").get<std::vector<std::string>>();
  return t;
}
Json turn_json(const Turn& t) {
  Json cands = Json::array();
  for (const auto& c : t.candidates)
    cands.push_back({{"skill_source", c.skill_source}, {"task_code", c.task_code}, {"rollout", rollout_json(c.rollout)},
                     {"bug_fix", c.bug_fix}});
  Json prior = Json::array();
  for (const auto& p : t.prior)
    prior.push_back({{"task", p.task}, {"instruction", p.instruction}, {"skill", p.skill}, {"result", p.result}, {"reason", p.reason}});
  return {{"format_version", 1}, {"turn", t.number}, {"continues", t.continues}, {"event", t.event}, {"text", t.text},
          {"candidates", cands}, {"chosen", t.chosen}, {"prior", prior}, {"transcript", t.transcript}};
}
Turn turn_from(const Json& j) {
  Turn t;
  t.number = j.at("turn").get<int>();
  t.continues = j.at("continues").get<int>();
  t.event = j.at("event").get<std::string>();
  t.text = j.at("text").get<std::string>();
  for (const auto& c : j.at("candidates"))
    t.candidates.push_back({c.at("skill_source").get<std::string>(), c.at("task_code").get<std::string>(),
                            rollout_from(c.at("rollout")), c.at("bug_fix").get<std::string>()});
  t.chosen = j.at("chosen").get<int>();
  // Every reader shows a turn by its chosen candidate (Turn::current()); a fetched session is a
  // stranger's bytes, so an index past the candidates is a bad record, not a broken invariant.
  if (t.chosen < 0 || static_cast<size_t>(t.chosen) >= t.candidates.size())
    format::fail_at("$.chosen", std::to_string(t.chosen) + " is not the index of one of the turn's " +
                                    std::to_string(t.candidates.size()) + " candidates");
  for (const auto& p : j.at("prior"))
    t.prior.push_back({p.at("task").get<std::string>(), p.at("instruction").get<std::string>(), p.at("skill").get<std::string>(),
                       p.at("result").get<std::string>(), p.at("reason").get<std::string>()});
  t.transcript = j.at("transcript");
  return t;
}
Json session_json(const Session& s) {
  return {{"format_version", 1}, {"id", s.id},         {"skill", s.skill},   {"skill_id", s.skill_id},
          {"instruction", s.instruction}, {"branch", s.branch}, {"base_commit", s.base_commit},
          {"scene", format::to_json(s.scene)}, {"seed", s.seed}, {"status", s.status}, {"started_ms", s.started_ms}};
}

// ---- rollouts ----

std::string scene_text(const format::Scene& s) {
  std::string out;
  char b[256];
  for (const auto& o : s.objects) {
    std::snprintf(b, sizeof b, "- %s: %s%s%s, size (%.3f, %.3f, %.3f) m, at (%.3f, %.3f, %.3f)\n", o.id.c_str(),
                  o.color.empty() ? "" : o.color.c_str(), o.color.empty() ? "" : " ", o.type.c_str(), o.size[0], o.size[1],
                  o.size[2], o.position[0], o.position[1], o.position[2]);
    out += b;
  }
  return out;
}

std::string error_paragraph(const runtime::CodeError& e) {
  std::string s = (e.kind == "exception" ? e.type : e.kind) + ": " + e.message;
  for (auto it = e.frames.rbegin(); it != e.frames.rend(); ++it) {
    s += "\n  at " + it->file + " line " + std::to_string(it->line) + (it->function == "<module>" ? "" : ", in " + it->function);
    if (!it->text.empty()) s += ": " + it->text;
  }
  if (e.frames.empty() && !e.file.empty()) s += "\n  at " + e.file + " line " + std::to_string(e.line);
  return s;
}

// What a rollout did, as a turn (or skl run) shows and records it; pictures into `pic_dir` when
// given and the trajectory was recorded.
TurnRollout turn_rollout(const runtime::RolloutResult& res, const std::string& pic_dir) {
  TurnRollout t;
  t.ok = !res.error;
  if (res.error) t.error = error_paragraph(*res.error);
  t.initial_scene = res.initial_scene;
  t.final_scene = res.final_scene;
  t.messages = res.messages;
  t.warnings = res.warnings;
  t.account = sim::account_lines(sim::account_of(res.initial_scene, res.final_scene, &res.grasped), res.initial_scene, res.final_scene);
  if (!pic_dir.empty() && res.trajectory && !res.trajectory->frames.empty()) {
    std::error_code ec;
    fs::create_directories(pic_dir, ec);
    const auto& f = res.trajectory->frames;
    std::string a = pic_dir + "/start.png", b = pic_dir + "/end.png", g = pic_dir + "/rollout.gif";
    if (!ec && sim::write_picture(res.initial_scene, f.front().joints, sim::View::perspective, a) &&
        sim::write_picture(res.final_scene, f.back().joints, sim::View::perspective, b) &&
        sim::write_animation(res.initial_scene, *res.trajectory, g))
      t.pictures = {a, b, g};
    // The browser's 3D playback (skl serve) beside the pictures; not in the record, like them a
    // view of the rollout that can be drawn again.
    if (!t.pictures.empty())
      (void)write_file_atomic(pic_dir + "/playback.json", sim::playback_json(res.initial_scene, *res.trajectory).dump());
  }
  return t;
}

Result<TurnRollout> roll_out(Repo& repo, TeachContext& ctx, const Session& s, const Candidate& c, const std::string& pic_dir) {
  SKL_TRY(auto sources, skill_sources(repo, s.base_commit));
  runtime::RolloutRequest rq;
  rq.scene = s.scene;
  rq.task = {"", "task.py", c.task_code};
  bool have = false;
  for (const auto& src : sources) {
    bool mine = src.name == s.skill;
    have = have || mine;
    rq.skills.push_back({src.name, format::skill_source_path(src.name), mine ? c.skill_source : src.source});
  }
  if (!have) rq.skills.push_back({s.skill, format::skill_source_path(s.skill), c.skill_source});
  rq.seed = s.seed;
  rq.trajectory = !pic_dir.empty();
  SKL_TRY(runtime::RolloutResult res, ctx.runtime->run(rq, ctx.cancel));
  return turn_rollout(res, pic_dir);
}

// ---- the LLM ----

struct Generated {
  std::vector<Candidate> candidates;
  Json transcript;
  std::string model, prompt_sha;
};

std::vector<ChatMessage> to_chat(const prompts::RenderedPrompt& p) {
  std::vector<ChatMessage> m;
  for (const auto& x : p.messages) m.push_back({x.role, x.content});
  return m;
}

Json call_json(const CallRecord& c) {
  return {{"provider", c.provider}, {"model", c.model}, {"latency_ms", c.latency_ms}, {"attempts", c.attempts},
          {"prompt_tokens", c.usage.prompt_tokens}, {"completion_tokens", c.usage.completion_tokens},
          {"fingerprint", c.request_fingerprint}};
}

// The one re-ask of a malformed answer (SPEC §7): the conversation goes on with the answer and
// the problem, and the call and the new answer go into `transcript`. `what` names it for the
// progress line ("the answer", "the scene").
auto reask_once(TeachContext& ctx, const prompts::RenderedPrompt& p, const std::string& answer, Json& transcript,
                const std::string& what) {
  return [&ctx, &p, answer, &transcript, what](const std::string& reask) -> Result<std::string> {
    transcript["reasks"].push_back(reask);
    ChatRequest again;
    again.messages = to_chat(p);
    again.messages.push_back({"assistant", answer});
    again.messages.push_back({"user", reask});
    if (ctx.progress) ctx.progress(what + " was malformed; asking once more…");
    SKL_TRY(ChatResponse r2, ctx.llm->chat(again));
    transcript["calls"].push_back(call_json(r2.call));
    if (r2.choices.empty()) return Error::environment("the LLM sent no answer");
    transcript["answers"].push_back(r2.choices[0]);
    return r2.choices[0];
  };
}

// Asks for `n` candidates of the skill plus task code and validates each (one re-ask each).
// `unusable`: when no answer was usable code, the transcript of the calls made (what they cost).
Result<Generated> ask_code(TeachContext& ctx, const prompts::RenderedPrompt& p, int n, double temperature,
                           const std::string& skill, Json* unusable = nullptr) {
  if (!ctx.llm) return Error::environment("no LLM configured", "set one with 'skl config llm.model NAME' (docs/LLM.md)");
  Generated g;
  g.prompt_sha = p.rendered_sha256;
  g.model = ctx.llm->config().model;
  Json msgs = Json::array();
  for (const auto& m : p.messages) msgs.push_back({{"role", m.role}, {"content", m.content}});
  g.transcript = {{"family", p.family}, {"family_sha256", p.family_sha256}, {"rendered_sha256", p.rendered_sha256},
                  {"messages", msgs}, {"answers", Json::array()}, {"reasks", Json::array()}, {"calls", Json::array()}};
  ChatRequest rq;
  rq.messages = to_chat(p);
  rq.n = n;
  rq.temperature = temperature;
  if (ctx.progress) ctx.progress("asking " + g.model + " for " + (n == 1 ? std::string("the code") : std::to_string(n) + " candidates") + "…");
  SKL_TRY(ChatResponse resp, ctx.llm->chat(rq));
  g.transcript["calls"].push_back(call_json(resp.call));
  std::vector<std::string> problems;
  for (const auto& answer : resp.choices) {
    g.transcript["answers"].push_back(answer);
    auto parsed = prompts::parse_with_one_reask(*ctx.runtime, answer, skill, reask_once(ctx, p, answer, g.transcript, "the answer"));
    if (!parsed) {
      if (parsed.error().kind == ErrorKind::failed) {
        problems.push_back(parsed.error().message);
        continue;
      }
      return parsed.error();
    }
    g.candidates.push_back({parsed->function_source, parsed->task_code, {}, ""});
  }
  if (g.candidates.empty() && unusable) *unusable = g.transcript;
  if (g.candidates.empty())
    return Error::failed("the LLM's answer" + std::string(resp.choices.size() == 1 ? " was" : "s were") + " not usable code: " +
                             (problems.empty() ? std::string("no answer") : problems.front()),
                         "nothing was recorded; run the command again ('skl retry' regenerates)");
  return g;
}

std::string other_skills(Repo& repo, const Session& s) {
  auto sources = skill_sources(repo, s.base_commit);
  std::vector<std::string> out;
  if (sources)
    for (const auto& src : *sources)
      if (src.name != s.skill) out.push_back(src.source);
  return prompts::join_sources(out);
}

std::string examples_for(Repo& repo, const Session& s, const std::string& hint) {
  RetrievalQuery q;
  q.text = s.instruction;
  q.hint = hint;
  q.k = 3;
  q.skills = false;
  auto res = search(repo, q);
  if (!res) return "";
  auto tasks = list_tasks(repo, s.base_commit);
  if (!tasks) return "";
  // Ids are random: ties in score are broken by the instruction, so the same library gives the
  // same prompt (and a recorded session replays).
  std::vector<std::pair<double, prompts::Example>> hits;
  for (const auto& h : res->tasks)
    for (const auto& t : *tasks)
      if (t.task.id == h.id) hits.push_back({h.score, {t.task.instruction, t.task.code}});
  std::stable_sort(hits.begin(), hits.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second.instruction < b.second.instruction;
  });
  std::vector<prompts::Example> ex;
  for (auto& h : hits) ex.push_back(std::move(h.second));
  return prompts::format_examples(ex);
}

std::string prior_tasks_text(Repo& repo, const Session& s) {
  auto tasks = list_tasks(repo, s.base_commit);
  std::vector<std::string> items;
  if (tasks)
    for (const auto& t : *tasks)
      if (t.task.skill_id == s.skill_id) items.push_back(t.task.instruction + "\n  ```python\n" + t.task.code + "  ```");
  std::sort(items.begin(), items.end());  // not by id: ids are random, prompts must not be
  return prompts::bullet_list(items);
}

std::string outcome_text(const Candidate& c) {
  std::string s;
  for (const auto& a : c.rollout.account) s += "- " + a + "\n";
  if (c.rollout.account.empty()) s += "- nothing moved\n";
  for (const auto& m : c.rollout.messages) s += "- the robot said: " + m + "\n";
  if (!c.rollout.ok) s += "- it raised: " + c.rollout.error + "\n";
  return s;
}

// The prior tasks of the skill (and its callers) with this version.
PriorResult prior_of(const TaskResult& r) { return {r.task_id, r.instruction, r.skill, std::string(to_string(r.outcome)), r.reason}; }

// A run stopped by ctx.cancel is that error (the turn is not recorded); any other failure of the
// run as a whole is one ERROR row, so the turn still shows.
Result<std::vector<PriorResult>> prior_results(Repo& repo, const TeachContext& ctx, const Session& s, const std::string& source) {
  if (ctx.cancelled()) return interrupted_error();
  const auto& on_prior = ctx.on_prior;
  TestOptions o;
  o.cancel = ctx.cancel;
  o.rev = s.base_commit;
  o.skills = {s.skill};
  o.skill_sources = {{s.skill, source}};
  o.jobs = 0;
  if (on_prior)
    o.on_result = [&](const TaskResult& r) { on_prior(prior_of(r)); };
  std::vector<PriorResult> out;
  auto run = run_tests(repo, o);
  if (!run && ctx.cancelled()) return interrupted_error();
  if (!run) {
    out.push_back({"", "", s.skill, "ERROR", "the earlier tasks could not be run: " + run.error().message});
    return out;
  }
  for (const auto& r : run->results) out.push_back(prior_of(r));
  return out;
}

// Rolls out every candidate (with one automatic bug-fix request after an exception), and runs the
// prior tasks with the chosen one.
Status finish_turn(Repo& repo, TeachContext& ctx, const Session& s, Turn& t) {
  for (size_t i = 0; i < t.candidates.size(); ++i) {
    Candidate& c = t.candidates[i];
    std::string dir = ctx.pictures_dir.empty() ? "" : turn_pictures_dir(ctx.pictures_dir, s.id, t.number, t.candidates.size(), i);
    if (ctx.cancelled()) return interrupted_error();
    if (ctx.progress) ctx.progress("rolling out" + (t.candidates.size() > 1 ? " candidate " + std::to_string(i + 1) : std::string()) + "…");
    SKL_TRY(c.rollout, roll_out(repo, ctx, s, c, dir));
    for (int fix = 0; fix < ctx.bug_fix_attempts && !c.rollout.ok && ctx.llm && c.rollout.error.find("limit") != 0; ++fix) {
      SKL_TRY(prompts::RenderedPrompt p,
              prompts::render("bug_fix", {{"skills", other_skills(repo, s)}, {"scene", scene_text(s.scene)},
                                          {"instruction", s.instruction}, {"code", c.skill_source + "\n\n" + c.task_code},
                                          {"traceback", c.rollout.error}, {"skill_name", s.skill}}));
      if (ctx.progress) ctx.progress("the code raised; asking for a fix…");
      auto g = ask_code(ctx, p, 1, 0, s.skill);
      if (!g) break;  // the first code stays, with its error
      Candidate fixed = g->candidates.front();
      fixed.bug_fix = "automatic bug fix of: " + first_line(c.rollout.error, 200);
      if (ctx.cancelled()) return interrupted_error();
      SKL_TRY(fixed.rollout, roll_out(repo, ctx, s, fixed, dir));
      t.transcript["bug_fix"] = g->transcript;
      c = fixed;
    }
  }
  if (ctx.on_rollouts) ctx.on_rollouts(s, t);
  if (ctx.progress) ctx.progress("running the skill's earlier tasks…");
  SKL_TRY(t.prior, prior_results(repo, ctx, s, t.current().skill_source));
  return ok();
}

// The skill's source at accept, merged three ways: base (the source the session started from),
// ours (the branch's now), theirs (the session's chosen attempt). `conflicts` holds each
// conflicting hunk, with its markers, when the merge is not clean.
struct SourceMerge {
  bool clean = true;
  std::string text;
  std::vector<std::string> conflicts;
};

struct MergeFileResult {
  git_merge_file_result r{};
  ~MergeFileResult() { git_merge_file_result_free(&r); }
};

SourceMerge merge_source(const std::string& path, const std::string& base, const std::string& ours, const std::string& theirs) {
  SourceMerge m;
  if (ours == base || ours == theirs) {
    m.text = theirs;
    return m;
  }
  if (theirs == base) {
    m.text = ours;
    return m;
  }
  git::ensure_initialised();
  git_merge_file_input in_base = GIT_MERGE_FILE_INPUT_INIT, in_ours = GIT_MERGE_FILE_INPUT_INIT,
                       in_theirs = GIT_MERGE_FILE_INPUT_INIT;
  in_base.ptr = base.data();
  in_base.size = base.size();
  in_base.path = path.c_str();
  in_ours.ptr = ours.data();
  in_ours.size = ours.size();
  in_ours.path = path.c_str();
  in_theirs.ptr = theirs.data();
  in_theirs.size = theirs.size();
  in_theirs.path = path.c_str();
  git_merge_file_options opts = GIT_MERGE_FILE_OPTIONS_INIT;
  opts.ancestor_label = "session start";
  opts.our_label = "branch";
  opts.their_label = "session";
  opts.flags = GIT_MERGE_FILE_STYLE_DIFF3;
  MergeFileResult res;
  git::check(git_merge_file(&res.r, &in_base, &in_ours, &in_theirs, &opts), "merging the skill's source three ways");
  m.text.assign(res.r.ptr, res.r.len);
  m.clean = res.r.automergeable != 0;
  if (!m.clean) {
    std::string hunk;
    bool in = false;
    for (size_t start = 0; start < m.text.size();) {
      size_t nl = m.text.find('\n', start);
      std::string line = m.text.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
      if (line.starts_with("<<<<<<< ")) in = true;
      if (in) hunk += line + "\n";
      if (in && line.starts_with(">>>>>>> ")) {
        m.conflicts.push_back(hunk);
        hunk.clear();
        in = false;
      }
      if (nl == std::string::npos) break;
      start = nl + 1;
    }
  }
  return m;
}

Result<Session> read_session(RepoImpl& r, const std::string& id) {
  auto head = r.ref_target("refs/skl/sessions/" + id);
  if (!head) return Error::not_found("no session '" + id + "'", "start one with 'skl teach SKILL --task TEXT --scene SCENE'");
  git::Commit c = git::lookup_commit(r.raw(), *head);
  git::Tree t = git::commit_tree(c.get());
  auto text = git::read_blob_at(r.raw(), t.get(), session_file(id));
  if (!text) return Error::invalid("session '" + id + "' has no " + session_file(id));
  try {
    Json j = Json::parse(*text);
    Session s;
    s.id = j.at("id").get<std::string>();
    s.skill = j.at("skill").get<std::string>();
    s.skill_id = j.at("skill_id").get<std::string>();
    s.instruction = j.at("instruction").get<std::string>();
    s.branch = j.at("branch").get<std::string>();
    s.base_commit = j.at("base_commit").get<std::string>();
    s.scene = format::scene_from_json_at(j.at("scene"), "$.scene");
    s.seed = j.at("seed").get<std::uint64_t>();
    if (auto it = j.find("started_ms"); it != j.end()) s.started_ms = it->get<std::int64_t>();  // absent before 2026-12
    s.status = j.at("status").get<std::string>();
    for (int n = 1;; ++n) {
      auto tt = git::read_blob_at(r.raw(), t.get(), turn_file(id, n));
      if (!tt) break;
      Turn turn = turn_from(Json::parse(*tt));
      s.turns.push_back(std::move(turn));
    }
    // Each turn's commit: walk back from the head (one commit per turn, newest first).
    git_oid at = *head;
    for (int n = static_cast<int>(s.turns.size()); n >= 1; --n) {
      git::Commit cc = git::lookup_commit(r.raw(), at);
      format::CommitMessage m = format::parse_message(git_commit_message(cc.get()));
      bool is_turn = std::any_of(m.trailers.begin(), m.trailers.end(), [](const auto& kv) { return kv.first == "Skl-Turn"; });
      if (is_turn) s.turns[static_cast<size_t>(n - 1)].commit = git::hex(at);
      else ++n;  // an abandon commit: not a turn
      if (git_commit_parentcount(cc.get()) == 0) break;
      at = *git_commit_parent_id(cc.get(), 0);
    }
    // Accepted: the branch holds the session's head.
    if (s.status == "open") {
      auto tip = r.ref_target("refs/heads/" + s.branch);
      if (tip && (git_oid_equal(&*tip, &*head) || git_graph_descendant_of(r.raw(), &*tip, &*head) == 1)) s.status = "accepted";
    }
    return s;
  } catch (const format::PathError& e) {
    return Error::invalid("session '" + id + "' does not read: " + e.path + ": " + e.message);
  } catch (const std::exception& e) {
    return Error::invalid("session '" + id + "' does not read: " + e.what());
  }
}

std::string result_trailer(const Turn& t) {
  int pass = 0;
  for (const auto& p : t.prior) pass += p.result == "PASS";
  std::string s = t.current().rollout.ok ? "ok" : "error";
  if (!t.prior.empty()) s += "; prior " + std::to_string(pass) + "/" + std::to_string(t.prior.size()) + " pass";
  return s;
}

// Commits a turn on the session ref: the skill source as attempted, the session and turn records.
Status commit_turn(Repo& repo, Session& s, Turn& t, const std::string& model, const std::string& prompt_sha, bool first) {
  RepoImpl& r = repo.impl();
  return r.write_op("teach", t.event + " " + s.skill + " (session " + s.id + ")", [&](Writer& w) -> Status {
    (void)w;
    auto head = r.ref_target(s.ref());
    if (first && head) return Error::conflict("session " + s.id + " already exists");
    if (!first && (!head || (!s.turns.empty() && !s.turns.back().commit.empty() && git::hex(*head) != s.turns.back().commit)))
      return Error::conflict("session " + s.id + " changed since it was read", "run the command again");
    git_oid parent_id = head ? *head : *git::parse_oid(s.base_commit);
    git::Commit parent = git::lookup_commit(r.raw(), parent_id);
    git::Tree ptree = git::commit_tree(parent.get());
    std::vector<FileEdit> edits{{format::skill_source_path(s.skill), t.current().skill_source},
                                {session_file(s.id), format::canonical(session_json(s))},
                                {turn_file(s.id, t.number), format::canonical(turn_json(t))}};
    git_oid tree_id = build_tree(r.raw(), ptree.get(), edits);
    git::Tree tree = git::lookup_tree(r.raw(), tree_id);
    format::CommitMessage m;
    m.subject = t.event + " " + s.skill + ": " + first_line(t.text.empty() ? s.instruction : t.text);
    m.body = t.text;
    m.add(format::k_trailer_event, t.event);
    m.add(format::k_trailer_skill, s.skill);
    m.add(format::k_trailer_skill_id, s.skill_id);
    m.add(format::k_trailer_session, s.id);
    m.add("Skl-Turn", std::to_string(t.number));
    m.add(format::k_trailer_model, model);
    m.add(format::k_trailer_prompt, prompt_sha);
    m.add(format::k_trailer_result, result_trailer(t));
    git::Signature sig = r.signature();
    std::string text = format::format_message(m);
    const git_commit* parents[] = {parent.get()};
    git_oid id;
    git::check(git_commit_create(&id, r.raw(), nullptr, sig.get(), sig.get(), "UTF-8", text.c_str(), tree.get(), 1, parents),
               "writing a session commit");
    SKL_TRY_STATUS(w.set_ref(s.ref(), id, head, m.subject));
    t.commit = git::hex(id);
    return ok();
  });
}

}  // namespace

std::string turn_pictures_dir(const std::string& pictures_dir, const std::string& session_id, int turn, size_t candidates,
                              size_t candidate) {
  return pictures_dir + "/" + session_id + "/turn-" + std::to_string(turn) + (candidates > 1 ? "-" + std::to_string(candidate + 1) : "");
}

namespace {

Status set_current(RepoImpl& r, const std::string& id) {
  std::string path = current_file(r);
  std::error_code ec;
  if (id.empty()) {
    fs::remove(path, ec);
    return ok();
  }
  return write_file_atomic(path, id + "\n");
}

Result<Session> open_current(Repo& repo) {
  SKL_TRY(Session s, load_session(repo));
  if (s.status != "open")
    return Error::invalid("session " + s.id + " is " + s.status, "start a new one with 'skl teach SKILL --task TEXT --scene SCENE'");
  if (s.turns.empty()) return Error::invalid("session " + s.id + " has no turn yet");
  return s;
}

Result<Session> next_turn(Repo& repo, TeachContext& ctx, Session s, const std::string& event, const std::string& text,
                          const std::string& correction, const std::string& hint_text, int n, double temperature) {
  const Turn& cur = s.turns.back();
  std::map<std::string, std::string> values{
      {"skill_name", s.skill},
      {"skill_source", cur.current().skill_source},
      {"prior_tasks", prior_tasks_text(repo, s)},
      {"skills", other_skills(repo, s)},
      {"examples", examples_for(repo, s, hint_text)},
      {"scene", scene_text(s.scene)},
      {"instruction", s.instruction},
      {"previous_code", event == "generate" ? "" : cur.current().skill_source + "\n\n" + cur.current().task_code},
      {"outcome", event == "generate" ? "" : outcome_text(cur.current())},
      {"correction", correction},
      {"hint", hint_text}};
  SKL_TRY(prompts::RenderedPrompt p, prompts::render("skill_learning", values));
  SKL_TRY(Generated g, ask_code(ctx, p, n, temperature, s.skill));
  Turn t;
  t.number = static_cast<int>(s.turns.size()) + 1;
  t.continues = cur.number;
  t.event = event;
  t.text = text;
  t.candidates = std::move(g.candidates);
  t.transcript = g.transcript;
  SKL_TRY_STATUS(finish_turn(repo, ctx, s, t));
  SKL_TRY_STATUS(commit_turn(repo, s, t, g.model, g.prompt_sha, false));
  s.turns.push_back(std::move(t));
  return s;
}

}  // namespace

std::string text_diff(const std::string& a, const std::string& b, const std::string& name) {
  git::ensure_initialised();
  git_patch* raw = nullptr;
  if (git_patch_from_buffers(&raw, a.data(), a.size(), name.c_str(), b.data(), b.size(), name.c_str(), nullptr) < 0)
    return "";
  git::Patch patch(raw);
  git_buf buf = GIT_BUF_INIT;
  std::string out;
  if (git_patch_to_buf(&buf, patch.get()) == 0) out.assign(buf.ptr, buf.size);
  git_buf_dispose(&buf);
  return out;
}

Result<Session> load_session(Repo& repo, const std::string& id_in) {
  RepoImpl& r = repo.impl();
  std::string id = id_in;
  if (id.empty()) {
    std::ifstream f(current_file(r));
    if (!(f >> id)) return Error::not_found("no teaching session is open", "start one with 'skl teach SKILL --task TEXT --scene SCENE'");
  }
  return read_session(r, id);
}

Result<std::vector<SessionSummary>> list_sessions(Repo& repo) {
  RepoImpl& r = repo.impl();
  std::string current;
  {
    std::ifstream f(current_file(r));
    f >> current;
  }
  const std::string prefix = "refs/skl/sessions/";
  std::vector<SessionSummary> out;
  for (const auto& [name, target] : r.read_view().refs) {
    if (!name.starts_with(prefix)) continue;
    SKL_TRY(Session s, read_session(r, name.substr(prefix.size())));
    SessionSummary x;
    x.id = s.id;
    x.skill = s.skill;
    x.instruction = s.instruction;
    x.branch = s.branch;
    x.status = s.status;
    x.turns = static_cast<int>(s.turns.size());
    x.current = s.id == current;
    x.head = target;
    x.started_ms = s.started_ms;
    if (!x.started_ms && !s.turns.empty() && !s.turns.front().commit.empty())
      x.started_ms = 1000 * git_commit_time(git::lookup_commit(r.raw(), *git::parse_oid(s.turns.front().commit)).get());
    out.push_back(std::move(x));
  }
  std::stable_sort(out.begin(), out.end(), [](const SessionSummary& a, const SessionSummary& b) {
    return a.started_ms != b.started_ms ? a.started_ms < b.started_ms : a.id < b.id;
  });
  return out;
}

Result<Session> switch_session(Repo& repo, const std::string& id) {
  RepoImpl& r = repo.impl();
  if (id.empty()) return Error::invalid("which session? 'skl session list' shows them");
  auto s = read_session(r, id);
  if (!s) {
    if (s.error().kind == ErrorKind::not_found)
      return Error::not_found("no session '" + id + "'", "'skl session list' shows the sessions");
    return s.error();
  }
  if (s->status != "open")
    return Error::invalid("session " + id + " is " + s->status + "; only an open session can be continued",
                          "'skl session list' shows the open ones; start a new one with 'skl teach'");
  SKL_TRY(std::string branch_ref, r.head_branch_ref());
  std::string branch = branch_ref.substr(std::string("refs/heads/").size());
  if (s->branch != branch)
    return Error::invalid("session " + id + " was started on branch '" + s->branch + "', not on '" + branch + "'",
                          "switch to it first: 'skl switch " + s->branch + "'");
  SKL_TRY_STATUS(set_current(r, s->id));
  return s;
}

Result<SceneSetup> setup_scene(TeachContext& ctx, const std::string& description, const std::string& instruction,
                               std::uint64_t seed) {
  if (!ctx.llm) return Error::environment("no LLM configured", "set one with 'skl config llm.model NAME' (docs/LLM.md)");
  SKL_TRY(prompts::RenderedPrompt p, prompts::render("task_setup", {{"description", description}, {"instruction", instruction}}));
  SceneSetup out;
  out.model = ctx.llm->config().model;
  out.prompt_sha = p.rendered_sha256;
  Json msgs = Json::array();
  for (const auto& m : p.messages) msgs.push_back({{"role", m.role}, {"content", m.content}});
  out.transcript = {{"family", p.family}, {"family_sha256", p.family_sha256}, {"rendered_sha256", p.rendered_sha256},
                    {"messages", msgs}, {"answers", Json::array()}, {"reasks", Json::array()}, {"calls", Json::array()},
                    {"description", description}};
  if (ctx.progress) ctx.progress("asking " + out.model + " to set up the scene…");
  ChatRequest rq;
  rq.messages = to_chat(p);
  SKL_TRY(ChatResponse resp, ctx.llm->chat(rq));
  out.transcript["calls"].push_back(call_json(resp.call));
  if (resp.choices.empty()) return Error::environment("the LLM sent no answer");
  const std::string answer = resp.choices[0];
  out.transcript["answers"].push_back(answer);
  SKL_TRY(prompts::ParsedScene ps,
          prompts::parse_scene_with_one_reask(answer, seed, reask_once(ctx, p, answer, out.transcript, "the scene")));
  out.scene = std::move(ps.scene);
  out.spec = ps.spec;
  out.transcript["spec"] = out.spec;
  out.transcript["scene"] = format::to_json(out.scene);
  return out;
}

Result<Session> start_session(Repo& repo, TeachContext& ctx, const std::string& skill, const std::string& instruction,
                              const format::Scene& scene, std::uint64_t seed, const SceneSetup* setup) {
  RepoImpl& r = repo.impl();
  if (instruction.find_first_not_of(" \t\n") == std::string::npos) return Error::invalid("the task needs an instruction");
  SKL_TRY(SkillVersion v, resolve_skill(repo, {skill, ""}));
  SKL_TRY(std::string branch_ref, r.head_branch_ref());
  Session s;
  s.id = "s-" + format::new_task_id().substr(3, 12);
  s.skill = v.name;
  s.skill_id = v.id;
  s.instruction = instruction;
  s.branch = branch_ref.substr(std::string("refs/heads/").size());
  s.base_commit = v.commit;
  s.scene = scene;
  s.seed = seed;
  s.status = "open";
  s.started_ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::map<std::string, std::string> values{
      {"skill_name", s.skill}, {"skill_source", v.source}, {"prior_tasks", prior_tasks_text(repo, s)},
      {"skills", other_skills(repo, s)}, {"examples", examples_for(repo, s, "")}, {"scene", scene_text(scene)},
      {"instruction", instruction}, {"previous_code", ""}, {"outcome", ""}, {"correction", ""}, {"hint", ""}};
  SKL_TRY(prompts::RenderedPrompt p, prompts::render("skill_learning", values));
  SKL_TRY(Generated g, ask_code(ctx, p, std::max(1, ctx.candidates), ctx.candidates > 1 ? 0.7 : 0, s.skill));
  Turn t;
  t.number = 1;
  t.event = "generate";
  t.candidates = std::move(g.candidates);
  t.transcript = g.transcript;
  if (setup) t.transcript["task_setup"] = setup->transcript;
  SKL_TRY_STATUS(finish_turn(repo, ctx, s, t));
  SKL_TRY_STATUS(commit_turn(repo, s, t, g.model, g.prompt_sha, true));
  s.turns.push_back(std::move(t));
  SKL_TRY_STATUS(set_current(r, s.id));
  return s;
}

Result<Session> correct(Repo& repo, TeachContext& ctx, const std::string& text) {
  if (text.find_first_not_of(" \t\n") == std::string::npos) return Error::invalid("a correction needs some words");
  SKL_TRY(Session s, open_current(repo));
  return next_turn(repo, ctx, std::move(s), "correct", text, text, "", std::max(1, ctx.candidates), ctx.candidates > 1 ? 0.7 : 0);
}

Result<Session> hint(Repo& repo, TeachContext& ctx, const std::string& text) {
  if (text.find_first_not_of(" \t\n") == std::string::npos) return Error::invalid("a hint needs some words");
  SKL_TRY(Session s, open_current(repo));
  return next_turn(repo, ctx, std::move(s), "hint", text, "", text, std::max(1, ctx.candidates), ctx.candidates > 1 ? 0.7 : 0);
}

Result<Session> retry(Repo& repo, TeachContext& ctx) {
  SKL_TRY(Session s, open_current(repo));
  // Regenerate from the turn the current one continued from (its prompt), with some temperature.
  return next_turn(repo, ctx, std::move(s), "generate", "retry", "", "", std::max(1, ctx.candidates), 0.7);
}

Result<Session> edit_turn(Repo& repo, TeachContext& ctx, const std::string& skill_source, const std::string& task_code,
                          const std::string& note) {
  SKL_TRY(Session s, open_current(repo));
  SKL_TRY(std::string doc, check_skill_source(s.skill, skill_source, false));
  (void)doc;
  Turn t;
  t.number = static_cast<int>(s.turns.size()) + 1;
  t.continues = s.turns.back().number;
  t.event = "edit";
  t.text = note.empty() ? "edited by hand" : note;
  t.candidates = {{skill_source, task_code, {}, ""}};
  t.transcript = {{"edit", true}};
  SKL_TRY_STATUS(finish_turn(repo, ctx, s, t));
  SKL_TRY_STATUS(commit_turn(repo, s, t, "", "", false));
  s.turns.push_back(std::move(t));
  return s;
}

Result<Session> rerun(Repo& repo, TeachContext& ctx) {
  SKL_TRY(Session s, open_current(repo));
  Turn t;
  const Turn& cur = s.turns.back();
  t.number = static_cast<int>(s.turns.size()) + 1;
  t.continues = cur.number;
  t.event = "rollout";
  t.text = "rerun of turn " + std::to_string(cur.number);
  t.candidates = {cur.current()};
  t.transcript = Json::object();
  SKL_TRY_STATUS(finish_turn(repo, ctx, s, t));
  SKL_TRY_STATUS(commit_turn(repo, s, t, "", "", false));
  s.turns.push_back(std::move(t));
  return s;
}

Result<Session> back(Repo& repo, TeachContext& ctx, int turn) {
  SKL_TRY(Session s, open_current(repo));
  if (turn < 1 || turn > static_cast<int>(s.turns.size()))
    return Error::invalid("session " + s.id + " has turns 1 to " + std::to_string(s.turns.size()) + "; there is no turn " + std::to_string(turn),
                          "run 'skl status' to see the turns");
  (void)ctx;
  const Turn& old = s.turns[static_cast<size_t>(turn - 1)];
  Turn t = old;
  t.number = static_cast<int>(s.turns.size()) + 1;
  t.continues = old.number;
  t.event = "back";
  t.text = "back to turn " + std::to_string(turn);
  t.transcript = Json::object();
  t.commit.clear();
  SKL_TRY_STATUS(commit_turn(repo, s, t, "", "", false));
  s.turns.push_back(std::move(t));
  return s;
}

Result<Session> pick(Repo& repo, TeachContext& ctx, int candidate) {
  SKL_TRY(Session s, open_current(repo));
  const Turn& cur = s.turns.back();
  if (candidate < 1 || candidate > static_cast<int>(cur.candidates.size()))
    return Error::invalid("turn " + std::to_string(cur.number) + " has " + std::to_string(cur.candidates.size()) + " candidate" +
                              (cur.candidates.size() == 1 ? "" : "s") + "; there is no candidate " + std::to_string(candidate),
                          "generate several with 'skl retry --candidates N'");
  Turn t = cur;
  t.number = static_cast<int>(s.turns.size()) + 1;
  t.continues = cur.number;
  t.event = "pick";
  t.text = "pick candidate " + std::to_string(candidate) + " of turn " + std::to_string(cur.number);
  t.chosen = candidate - 1;
  t.transcript = Json::object();
  t.commit.clear();
  if (ctx.on_rollouts) ctx.on_rollouts(s, t);
  if (ctx.progress) ctx.progress("running the skill's earlier tasks…");
  SKL_TRY(t.prior, prior_results(repo, ctx, s, t.current().skill_source));
  SKL_TRY_STATUS(commit_turn(repo, s, t, "", "", false));
  s.turns.push_back(std::move(t));
  return s;
}

Result<AcceptResult> accept(Repo& repo, TeachContext& ctx, bool force) {
  SKL_TRY(Session s, open_current(repo));
  RepoImpl& r = repo.impl();
  const Turn& cur = s.turns.back();
  const Candidate& c = cur.current();
  if (!c.rollout.ok)
    return Error::failed("the current attempt (turn " + std::to_string(cur.number) + ") raised: " + first_line(c.rollout.error, 200),
                         "correct it ('skl correct TEXT'), go back to a working turn ('skl back N') or edit it");
  AcceptResult out;
  out.skill = s.skill;
  // What the branch did to the skill since the session started is kept: the session's attempt is
  // merged into the branch's source three ways, and the merge is what the gate runs and commits.
  std::string base_source, ours_source;
  {
    auto base = git::parse_oid(s.base_commit);
    git::Tree base_tree = git::commit_tree(git::lookup_commit(r.raw(), *base).get());
    TreeSkills base_skills = r.read_skills(base_tree.get());
    const SkillFile* bf = base_skills.by_id(s.skill_id);
    base_source = bf ? bf->source : "";
    SKL_TRY(std::string tip, resolve_commit(repo, ""));
    git::Tree tip_tree = git::commit_tree(git::lookup_commit(r.raw(), *git::parse_oid(tip)).get());
    TreeSkills tip_skills = r.read_skills(tip_tree.get());
    const SkillFile* of = tip_skills.by_id(s.skill_id);
    if (!of) return Error::not_found("skill '" + s.skill + "' is gone from the branch");
    // The attempt, its task code and the earlier tasks all use the session's name: accepting it
    // under another would commit a skill whose def does not match its file.
    if (of->meta.name != s.skill)
      return Error::conflict("accept refused: " + s.skill + " was renamed to " + of->meta.name + " on branch '" + s.branch +
                                 "' since the session started",
                             "rename it back ('skl mv " + of->meta.name + " " + s.skill + "'), accept, and rename it again; "
                             "or teach " + of->meta.name + " in a new session");
    ours_source = of->source;
  }
  SourceMerge merged = merge_source(format::skill_source_path(s.skill), base_source, ours_source, c.skill_source);
  if (!merged.clean) {
    std::string hunks;
    for (const auto& h : merged.conflicts) hunks += "\n" + h;
    while (!hunks.empty() && hunks.back() == '\n') hunks.pop_back();
    return Error::conflict("accept refused: " + s.skill + " changed on branch '" + s.branch + "' since the session started, and " +
                               std::to_string(merged.conflicts.size()) + " change" + (merged.conflicts.size() == 1 ? "" : "s") +
                               " of the session conflict" + (merged.conflicts.size() == 1 ? "s" : "") + " with it:" + hunks,
                           "take the branch's change into the attempt with 'skl edit' (it edits the session's current attempt), "
                           "then 'skl accept' again; 'skl show " + s.skill + "' shows the branch's version");
  }
  out.merged = ours_source != base_source && ours_source != c.skill_source;
  out.source = merged.text;
  const std::string& source = merged.text;
  if (ctx.progress) ctx.progress("re-running every earlier task of " + s.skill + " and of its callers…");
  TestOptions o;
  o.skills = {s.skill};
  o.skill_sources = {{s.skill, source}};
  o.cancel = ctx.cancel;
  if (ctx.on_prior)
    o.on_result = [&](const TaskResult& r) { ctx.on_prior(prior_of(r)); };
  SKL_TRY(TestRun run, run_tests(repo, o));
  for (const auto& t : run.results)  // a task whose recorded data is known to be wrong does not count
    if (t.outcome != Outcome::pass && t.outcome != Outcome::skip && t.known_bad.empty())
      out.failing.push_back({t.task_id, t.instruction, t.skill, std::string(to_string(t.outcome)), t.reason});
  if (!out.failing.empty() && !force) return out;
  out.forced = !out.failing.empty();
  SKL_TRY(std::string doc, check_skill_source(s.skill, source, false));
  format::Task task;
  task.id = format::new_task_id();
  task.skill_id = s.skill_id;
  task.instruction = s.instruction;
  task.scene = s.scene;
  task.code = c.task_code;
  task.final_scene = c.rollout.final_scene;
  task.seeds["rollout"] = static_cast<long long>(s.seed);
  task.provenance = {{"source", "teach"}, {"session", s.id}, {"turn", std::to_string(cur.number)}};
  task.created = now_rfc3339();
  auto head = r.ref_target(s.ref());
  SKL_TRY_STATUS(r.write_op("accept", "accept " + s.skill + " (session " + s.id + ")", [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* f = skills.by_id(s.skill_id);
    if (!f) return Error::not_found("skill '" + s.skill + "' is gone from the branch");
    if (f->source != ours_source)
      return Error::conflict("skill '" + s.skill + "' changed on the branch while accepting", "run 'skl accept' again");
    format::SkillMeta meta = f->meta;
    meta.status = format::SkillStatus::accepted;
    if (!doc.empty()) meta.description = doc;
    format::CommitMessage m;
    m.subject = "accept " + meta.name + ": " + first_line(s.instruction);
    m.body = "Accepted turn " + std::to_string(cur.number) + " of session " + s.id + " (" + std::to_string(s.turns.size()) + " turns).";
    if (out.merged) m.body += "\n\nMerged with the branch's change to " + meta.name + " since the session started.";
    if (out.forced) {
      m.body += "\n\nForced past " + std::to_string(out.failing.size()) + " failing earlier task" + (out.failing.size() == 1 ? "" : "s") + ":";
      for (const auto& fl : out.failing) m.body += "\n- " + fl.task + " (" + fl.skill + "): " + fl.reason;
    }
    m.add(format::k_trailer_event, "accept");
    m.add(format::k_trailer_skill, meta.name);
    m.add(format::k_trailer_skill_id, meta.id);
    m.add(format::k_trailer_task, task.id);
    m.add(format::k_trailer_session, s.id);
    m.add(format::k_trailer_result, out.forced ? "forced" : "pass");
    if (out.forced) m.add("Skl-Forced", std::to_string(out.failing.size()) + " failing");
    SKL_TRY(git_oid id, w.commit({{format::skill_source_path(meta.name), source},
                                  {format::skill_meta_path(meta.name), format::canonical(format::to_json(meta))},
                                  {format::task_path(task.id), format::canonical(format::to_json(task))}},
                                 m, {*head}));
    out.commit = {git::hex(id), m.subject};
    return ok();
  }));
  out.task_id = task.id;
  SKL_TRY_STATUS(set_current(r, ""));
  return out;
}

Result<CommitResult> abandon(Repo& repo, const std::string& note) {
  SKL_TRY(Session s, open_current(repo));
  RepoImpl& r = repo.impl();
  s.status = "abandoned";
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("abandon", "abandon session " + s.id, [&](Writer& w) -> Status {
    auto head = r.ref_target(s.ref());
    git::Commit parent = git::lookup_commit(r.raw(), *head);
    git::Tree ptree = git::commit_tree(parent.get());
    git_oid tree_id = build_tree(r.raw(), ptree.get(), {{session_file(s.id), format::canonical(session_json(s))}});
    git::Tree tree = git::lookup_tree(r.raw(), tree_id);
    format::CommitMessage m;
    m.subject = "abandon " + s.skill + ": " + first_line(note.empty() ? s.instruction : note);
    m.body = note;
    m.add(format::k_trailer_event, "abandon");
    m.add(format::k_trailer_skill, s.skill);
    m.add(format::k_trailer_skill_id, s.skill_id);
    m.add(format::k_trailer_session, s.id);
    git::Signature sig = r.signature();
    std::string text = format::format_message(m);
    const git_commit* parents[] = {parent.get()};
    git_oid id;
    git::check(git_commit_create(&id, r.raw(), nullptr, sig.get(), sig.get(), "UTF-8", text.c_str(), tree.get(), 1, parents),
               "writing a session commit");
    SKL_TRY_STATUS(w.set_ref(s.ref(), id, head, m.subject));
    out = {git::hex(id), m.subject};
    return ok();
  }));
  SKL_TRY_STATUS(set_current(r, ""));
  return out;
}

std::string code_error_text(const runtime::CodeError& e) { return error_paragraph(e); }

Result<ActorAnswer> actor_code(Repo* library, const std::string& rev, TeachContext& ctx, const std::string& instruction,
                               const format::Scene& scene, const std::string& hint_text) {
  if (instruction.find_first_not_of(" \t\n") == std::string::npos) return Error::invalid("an instruction is needed");
  ActorAnswer out;
  std::vector<std::string> texts;
  std::vector<prompts::Example> ex;
  if (library) {
    Repo& repo = *library;
    SKL_TRY(out.commit, resolve_commit(repo, rev));
    SKL_TRY(auto sources, skill_sources(repo, out.commit));
    RetrievalQuery q;
    q.text = instruction;
    q.hint = hint_text;
    q.k = 5;
    SKL_TRY(RetrievalResult found, search(repo, q, std::nullopt, rev));
    // The retrieved skills, and the skills those call (the code may need them too).
    std::vector<std::string> offered;
    for (const auto& h : found.skills) offered.push_back(h.text);
    std::sort(offered.begin(), offered.end());
    for (const auto& src : sources) {
      if (std::find(offered.begin(), offered.end(), src.name) != offered.end()) texts.push_back(src.source);
      out.skills.push_back(src);
    }
    out.skills_offered = offered;
    SKL_TRY(auto tasks, list_tasks(repo, out.commit));
    std::vector<std::pair<double, prompts::Example>> hits;
    for (const auto& h : found.tasks)
      for (const auto& t : tasks)
        if (t.task.id == h.id) hits.push_back({h.score, {t.task.instruction, t.task.code}});
    std::stable_sort(hits.begin(), hits.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second.instruction < b.second.instruction;
    });
    for (size_t i = 0; i < hits.size() && i < 3; ++i) ex.push_back(hits[i].second);
  }
  SKL_TRY(prompts::RenderedPrompt p,
          prompts::render("actor", {{"skills", prompts::join_sources(texts)}, {"examples", prompts::format_examples(ex)},
                                    {"scene", scene_text(scene)}, {"hint", hint_text}, {"instruction", instruction}}));
  Json unusable;
  auto generated = ask_code(ctx, p, 1, 0, "", &unusable);
  if (!generated && generated.error().kind == ErrorKind::failed && generated.error().message != "interrupted") {
    // An answer without usable code (after the one re-ask) is the model's result, not an error.
    out.problem = generated.error().message;
    out.model = ctx.llm->config().model;
    out.prompt_sha = p.rendered_sha256;
    out.family_sha = p.family_sha256;
    out.transcript = unusable;
    return out;
  }
  if (!generated) return generated.error();
  Generated& g = *generated;
  out.code = g.candidates.front().task_code.empty() ? g.candidates.front().skill_source : g.candidates.front().task_code;
  out.model = g.model;
  out.prompt_sha = g.prompt_sha;
  out.family_sha = p.family_sha256;
  out.transcript = g.transcript;
  return out;
}

Result<RunResult> run_instruction(Repo& repo, TeachContext& ctx, const std::string& instruction, const format::Scene& scene,
                                  std::uint64_t seed, const std::string& hint_text, const SceneSetup* setup) {
  RunResult out;
  out.instruction = instruction;
  out.hint = hint_text;
  out.scene = scene;
  out.seed = seed;
  SKL_TRY(ActorAnswer a, actor_code(&repo, "", ctx, instruction, scene, hint_text));
  if (!a.problem.empty()) return Error::failed(a.problem, "nothing was recorded; run the command again ('skl retry' regenerates)");
  out.skills_offered = a.skills_offered;
  out.code = a.code;
  out.model = a.model;
  out.prompt_sha = a.prompt_sha;
  out.transcript = a.transcript;
  if (setup) out.transcript["task_setup"] = setup->transcript;
  for (const auto& c : called_names(out.code))
    for (const auto& src : a.skills)
      if (src.name == c && std::find(out.skills_called.begin(), out.skills_called.end(), c) == out.skills_called.end())
        out.skills_called.push_back(c);
  runtime::RolloutRequest rq;
  rq.scene = scene;
  rq.task = {"", "task.py", out.code};
  for (const auto& src : a.skills) rq.skills.push_back({src.name, format::skill_source_path(src.name), src.source});
  rq.seed = seed;
  rq.trajectory = !ctx.pictures_dir.empty();
  if (ctx.progress) ctx.progress("rolling out…");
  SKL_TRY(runtime::RolloutResult res, ctx.runtime->run(rq, ctx.cancel));
  out.rollout = turn_rollout(res, ctx.pictures_dir.empty() ? "" : ctx.pictures_dir + "/" + format::new_task_id().substr(3, 12));
  return out;
}

Result<CommitResult> save_run(Repo& repo, const RunResult& run, std::string* task_id) {
  if (!run.rollout.ok)
    return Error::failed("the code raised, so it is not saved: " + first_line(run.rollout.error, 200), "run it again, with a --hint");
  if (run.skills_called.empty())
    return Error::invalid("the code calls no skill of the library; a task belongs to a skill", "teach one with 'skl teach'");
  NewTask nt;
  nt.skill = run.skills_called.front();
  nt.task.instruction = run.instruction;
  nt.task.scene = run.scene;
  nt.task.code = run.code;
  nt.task.final_scene = run.rollout.final_scene;
  nt.task.seeds["rollout"] = static_cast<long long>(run.seed);
  nt.task.provenance = {{"source", "run"}, {"model", run.model}, {"prompt", run.prompt_sha}};
  nt.message = "Saved from skl run" + (run.hint.empty() ? std::string() : " (hint: " + run.hint + ")") + ".";
  return add_task(repo, nt, task_id);
}

Result<format::Scene> named_scene(Repo* repo, const std::string& text, std::uint64_t seed) {
  if (repo && format::check_scene_name(text)) {
    std::string saved = "scenes/" + text + ".json";
    SKL_TRY(std::optional<std::string> file, read_working_file(*repo, saved));
    if (file) {
      SKL_TRY(Json j, format::parse_json(*file, repo->workdir() + saved));
      return format::scene_from_json(j, repo->workdir() + saved);
    }
  }
  auto spec = sim::scene_from_spec(text, seed);
  if (!spec)
    return Error::not_found("'" + text + "' is not a scene file" + std::string(repo ? ", a saved scene" : "") + " or a scene spec (" +
                                spec.error().message + ")",
                            "give a scene file, a saved scene's name, or a spec such as \"3 red blocks\"");
  return spec;
}

Result<SceneChoice> scene_or_words(Repo* repo, const std::string& text, std::uint64_t seed) {
  auto scene = named_scene(repo, text, seed);
  if (scene) return SceneChoice{std::move(*scene), false};
  bool words = text.find_first_not_of(" \t\n") != std::string::npos;
  if (!words || sim::looks_like_spec(text) || scene.error().kind != ErrorKind::not_found) return scene.error();
  return SceneChoice{{}, true};
}

Result<CommitResult> save_scene(Repo& repo, const std::string& name, const format::Scene& scene_in) {
  SKL_TRY_STATUS(format::check_scene_name(name));
  RepoImpl& r = repo.impl();
  format::Scene scene = scene_in;
  scene.name = name;
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("scene-save", "scene save " + name, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    if (git::blob_id_at(tip.get(), format::scene_path(name)))
      return Error::invalid("a scene named '" + name + "' already exists", "choose another name");
    format::CommitMessage m;
    m.subject = "save scene " + name;
    m.add(format::k_trailer_event, "scene");
    SKL_TRY(git_oid id, w.commit({{format::scene_path(name), format::canonical(format::to_json(scene))}}, m));
    out = {git::hex(id), m.subject};
    return ok();
  }));
  return out;
}

namespace {

std::map<std::string, std::string> session_states(Repo& repo) {
  std::map<std::string, std::string> states;
  if (auto all = list_sessions(repo))
    for (const auto& s : *all) states[s.id] = s.status;
  return states;
}

// An undone accept or abandon opens its session again: with no other session current, it becomes
// the current one, so the turn commands and accept act on it as before. Returns its id, or "".
std::string reopen_session(Repo& repo, const std::map<std::string, std::string>& before) {
  auto current = load_session(repo);
  if (current && current->status == "open") {
    auto was = before.find(current->id);  // still named current from before its accept was redone
    return was != before.end() && was->second != "open" ? current->id : "";
  }
  auto all = list_sessions(repo);
  if (!all) return "";
  for (auto it = all->rbegin(); it != all->rend(); ++it) {
    auto was = before.find(it->id);
    if (it->status != "open" || was == before.end() || was->second == "open") continue;
    if (switch_session(repo, it->id)) return it->id;
  }
  return "";
}

}  // namespace

Result<UndoResult> undo_reopening(Repo& repo, const std::string& expected_op) {
  auto sessions = session_states(repo);
  SKL_TRY(UndoResult r, undo(repo, expected_op));
  r.session_reopened = reopen_session(repo, sessions);
  return r;
}

Result<UndoResult> redo_reopening(Repo& repo) {
  auto sessions = session_states(repo);
  SKL_TRY(UndoResult r, redo(repo));
  r.session_reopened = reopen_session(repo, sessions);
  return r;
}

}  // namespace skl::engine
