// Teaching (SPEC §2, §4, §8): a session teaches one skill on one task. Every turn (an attempt:
// generated, corrected, hinted, retried, edited by hand, rerun, stepped back to, picked among
// candidates) is a commit on refs/skl/sessions/<id> holding the skill source, the task code, the
// rendered prompt and the raw LLM answers, the rollout's summary and the user's words. Accept is
// gated by every earlier task of the skill and of its callers (engine/testing.h) and merges the
// session into the branch, so `git log` shows every correction.
#pragma once

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/llm.h"
#include "engine/oplog.h"
#include "engine/repo.h"
#include "engine/skills.h"
#include "repo_format/json_io.h"
#include "repo_format/records.h"

namespace skl::runtime {
class Runtime;
struct CodeError;
}

namespace skl::engine {

// What a turn's rollout did, as stored in its turn record.
struct TurnRollout {
  bool ok = false;                  // ran to the end without an error
  std::string error;                // one paragraph: what was raised, where (file, line, text)
  std::vector<std::string> account; // "moved red block … from … to …", relations made and broken
  std::vector<std::string> messages, warnings;
  format::Scene initial_scene, final_scene;
  std::vector<std::string> pictures;  // start.png, end.png, rollout.gif (when drawn)
};

struct Candidate {
  std::string skill_source, task_code;
  TurnRollout rollout;
  std::string bug_fix;              // "" or the note of the automatic bug-fix request that produced this code
};

struct PriorResult {
  std::string task, instruction, skill, result, reason;
};

struct Turn {
  int number = 0;
  int continues = 0;                // the turn this one continued from (0: none)
  std::string event;                // generate | correct | hint | edit | rollout | back | pick
  std::string text;                 // the user's words (correction, hint) or a note
  std::vector<Candidate> candidates;
  int chosen = 0;                   // index into candidates
  std::vector<PriorResult> prior;   // the skill's earlier tasks with the chosen version
  std::string commit;               // the turn's commit on the session ref
  format::Json transcript;          // rendered prompt, answers, re-asks, call records
  const Candidate& current() const { return candidates.at(static_cast<size_t>(chosen)); }
};

struct Session {
  std::string id, skill, skill_id, instruction, branch, base_commit;
  format::Scene scene;
  std::uint64_t seed = 0;
  std::string status;               // open | accepted | abandoned
  std::int64_t started_ms = 0;      // when it was opened (ms since the epoch); 0: not recorded
  std::vector<Turn> turns;          // in order; turns.back() is the current one
  std::string ref() const { return "refs/skl/sessions/" + id; }
};

// Where the teaching commands (and skl demo) keep turn pictures, under the working tree; skl serve
// reads them from there.
inline constexpr const char* k_session_pictures = ".skl/sessions";
// A turn's pictures and playback under a pictures directory: DIR/<session>/turn-N, or turn-N-C
// for candidate C (1-based) of several.
std::string turn_pictures_dir(const std::string& pictures_dir, const std::string& session_id, int turn, size_t candidates,
                              size_t candidate);

struct TeachContext {
  LlmClient* llm = nullptr;         // needed by generate, correct, hint, retry
  runtime::Runtime* runtime = nullptr;
  int candidates = 1;
  int bug_fix_attempts = 1;         // automatic bug-fix requests after an exception
  std::string pictures_dir;         // where turn pictures go (DIR/<session>/turn-N/); empty: none
  std::function<void(const std::string&)> progress;  // one line at a time, for stderr
  // For a front end that shows a turn while its earlier tasks run (SPEC §8): on_rollouts is called
  // once the turn's rollouts are done, before the earlier tasks are re-run and before the turn is
  // committed (`turn.prior` and `turn.commit` are still empty; `session` is the session before
  // this turn); then on_prior once per earlier task as its result arrives. Both are called from
  // the thread running the turn; the call returns only after the turn, with those results, is
  // committed. Unset: nothing is reported early.
  std::function<void(const Session& session, const Turn& turn)> on_rollouts;
  std::function<void(const PriorResult&)> on_prior;
  // Set (from any thread) to stop the turn: no further rollout starts, the earlier tasks' run
  // stops, and the turn ends as ErrorKind::failed "interrupted" without being recorded (the
  // session stays as it was). LLM calls stop on engine::llm_interrupt_flag(), which a front end
  // sets with it (the CLI's Ctrl-C sets that flag, and this points at it). Null: never.
  const std::atomic<bool>* cancel = nullptr;
  bool cancelled() const { return cancel && cancel->load(); }
};

// A scene set up from words (SPEC §8): the task_setup prompt, the answer parsed strictly into a
// compact spec (laid out with the seed) or a scene record, validated, one re-ask naming the
// problem. `transcript` is recorded with the first turn (or skl run's result) like the other
// LLM calls: the rendered prompt, the raw answers, the re-ask, the call records and the scene.
struct SceneSetup {
  format::Scene scene;
  std::string spec;                 // the compact spec the answer gave, or "" for a full scene
  std::string model, prompt_sha;
  format::Json transcript;
};
Result<SceneSetup> setup_scene(TeachContext& ctx, const std::string& description, const std::string& instruction,
                               std::uint64_t seed);

// Opens a session for SKILL on the current branch and runs its first turn (generate). `setup`:
// the scene came from words; its transcript goes into the first turn's ("task_setup").
Result<Session> start_session(Repo& repo, TeachContext& ctx, const std::string& skill, const std::string& instruction,
                              const format::Scene& scene, std::uint64_t seed, const SceneSetup* setup = nullptr);
// The current session (.git/skl/session), or a named one.
Result<Session> load_session(Repo& repo, const std::string& id = "");
// Every teaching session of the repository (refs/skl/sessions/*), the oldest first.
struct SessionSummary {
  std::string id, skill, instruction, branch;
  std::string status;               // open | accepted | abandoned
  int turns = 0;
  bool current = false;             // the one .git/skl/session names
  // When it was opened (ms since the epoch): the session record's, else its first turn's commit
  // time; 0: neither. Sessions opened within one second still sort in the order they were opened.
  std::int64_t started_ms = 0;
  std::string head;                 // the session ref's commit
};
Result<std::vector<SessionSummary>> list_sessions(Repo& repo);
// Makes an open session the current one again (.git/skl/session), so the turn commands, accept
// and abandon act on it. Refused, changing nothing: an unknown id (not_found), a session that is
// accepted or abandoned, or one started on another branch than the current one (invalid).
Result<Session> switch_session(Repo& repo, const std::string& id);
// The next turns, on the current session.
Result<Session> correct(Repo& repo, TeachContext& ctx, const std::string& text);
Result<Session> hint(Repo& repo, TeachContext& ctx, const std::string& text);
Result<Session> retry(Repo& repo, TeachContext& ctx);
Result<Session> edit_turn(Repo& repo, TeachContext& ctx, const std::string& skill_source, const std::string& task_code,
                          const std::string& note);
Result<Session> rerun(Repo& repo, TeachContext& ctx);
Result<Session> back(Repo& repo, TeachContext& ctx, int turn);
Result<Session> pick(Repo& repo, TeachContext& ctx, int candidate);
struct AcceptResult {
  CommitResult commit;
  std::string skill;
  std::string task_id;
  std::vector<PriorResult> failing;  // non-empty: refused (unless forced)
  bool forced = false;
  bool merged = false;               // the branch changed the skill since the session started: merged
  std::string source;                // the skill's source the gate ran and the commit holds
};
// Accept: the chosen attempt's skill source is merged three ways with the branch's (base: the
// source at the commit the session started from; ours: the branch's now; theirs: the attempt),
// so a change made on the branch meanwhile is kept. The merge is what the gate re-runs (every
// earlier task of the skill and of its callers) and what is committed. A conflicting merge is
// ErrorKind::conflict naming the skill and showing each conflicting hunk; nothing changes and the
// session stays open (edit the attempt with edit_turn, then accept again).
Result<AcceptResult> accept(Repo& repo, TeachContext& ctx, bool force);
Result<CommitResult> abandon(Repo& repo, const std::string& note);
// skl undo / redo as every front end does them: an undone accept or abandon opens its session
// again, and with no other session current it becomes the current one, so the turn commands and
// accept act on it as before (UndoResult::session_reopened names it).
Result<UndoResult> undo_reopening(Repo& repo, const std::string& expected_op = "");
Result<UndoResult> redo_reopening(Repo& repo);
// A scene named in words, as skl teach and skl run read --scene after its file forms and as the
// workbench's new-session form reads its scene field: a saved scene's name (scenes/NAME.json in
// the working tree, read without following a link; needs `repo`), else a compact spec laid out
// with `seed` ("3 red blocks, 1 zone"). not_found when it is neither.
Result<format::Scene> named_scene(Repo* repo, const std::string& text, std::uint64_t seed);
// named_scene, or else words for the task-setup prompt (`words` true, `scene` empty; set it up
// with setup_scene). A text that looks like a spec but does not read ("4 blu blocks",
// sim::looks_like_spec) is named_scene's error, as is empty text.
struct SceneChoice {
  format::Scene scene;
  bool words = false;
};
Result<SceneChoice> scene_or_words(Repo* repo, const std::string& text, std::uint64_t seed);
// Saves the current turn's final scene as scenes/NAME.json on the branch.
Result<CommitResult> save_scene(Repo& repo, const std::string& name, const format::Scene& scene);

// skl run: the library used without learning. Retrieves examples and skills for the instruction,
// asks for flat task code (the actor prompt, one re-ask), rolls it out. Nothing is committed;
// save_run records a good result as an accepted task of the first skill the code calls.
// The actor's task code for an instruction on a scene (SPEC §3: the prompt `skl run` uses), with
// the skills and examples retrieved from `library` at `rev` (a branch's tip, any other revision's
// commit; empty: the current branch), or primitives only when `library` is null. One LLM call and at most one re-ask. An
// answer that holds no usable code even then is no error: `problem` says why, `code` is empty.
struct ActorAnswer {
  std::string code, model, prompt_sha, family_sha;  // prompt_sha: of the rendered prompt; family: of the templates
  std::string problem;                               // why no answer was usable code (else empty)
  std::string commit;                                // the library's commit (empty without one)
  std::vector<std::string> skills_offered;
  std::vector<SkillSource> skills;                   // every skill of the library, for the rollout
  format::Json transcript;                           // rendered prompt, answers, re-asks, call records
};
Result<ActorAnswer> actor_code(Repo* library, const std::string& rev, TeachContext& ctx, const std::string& instruction,
                               const format::Scene& scene, const std::string& hint = "");

// A rollout's code error as people read it: the kind or type, the message, and the frames in skill
// and task files with their lines ("NameError: … \n  at task.py line 3").
std::string code_error_text(const runtime::CodeError& e);

struct RunResult {
  std::string instruction, hint, code, model, prompt_sha;
  format::Scene scene;
  std::uint64_t seed = 0;
  std::vector<std::string> skills_offered, skills_called;
  TurnRollout rollout;
  format::Json transcript;
};
Result<RunResult> run_instruction(Repo& repo, TeachContext& ctx, const std::string& instruction, const format::Scene& scene,
                                  std::uint64_t seed, const std::string& hint, const SceneSetup* setup = nullptr);
Result<CommitResult> save_run(Repo& repo, const RunResult& run, std::string* task_id);

// Unified diff of two texts (the code diff against the previous attempt).
std::string text_diff(const std::string& a, const std::string& b, const std::string& name);

}  // namespace skl::engine
