// skl test (SPEC §9): which tasks a change puts at risk, re-running them in the simulator through
// the sandboxed runtime, judging each final scene with the oracle (engine/oracle.h), trials on
// seeded perturbations, parallel rollouts and a result cache keyed by everything that can change
// an outcome. Also the machinery of bisect and diff --behaviour: run tasks with the skills of any
// revision, or with one skill's source replaced. Plain data in, plain data out; cli/ prints.
#pragma once

#include <cstdint>
#include <atomic>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/oracle.h"
#include "engine/repo.h"
#include "repo_format/json_io.h"
#include "repo_format/records.h"

namespace skl::engine {

enum class Outcome { pass, fail, flaky, error, skip };
struct TaskResult;
std::string_view to_string(Outcome o);  // PASS FAIL FLAKY ERROR SKIP

struct TestOptions {
  std::vector<std::string> skills;  // scope: these skills' tasks and their callers' (empty: all)
  std::string changed_since;        // scope: what changed since this revision (with `skills`: union)
  std::string task;                 // scope: one task (id or prefix)
  std::string rev;                  // skills and tasks as of this revision (empty: HEAD)
  std::map<std::string, std::string> skill_sources;  // name → source replacing the revision's
  std::string tasks_rev;            // tasks from another revision than the skills (bisect); empty: rev
  int trials = 1;
  double jitter_mm = 0, jitter_deg = 0;
  int jobs = 0;                     // parallel rollouts; 0: the number of cores
  bool use_cache = true;
  int shard_index = 1, shard_count = 1;  // run only the tasks of shard I of N (1-based)
  double time_limit_sec = 120;      // per rollout
  // --physics physical: each object's recorded inertia is left out (that of a uniform solid of its
  // mass and shape instead); recorded (false): the scene's values, as stored. Only skl import writes
  // an inertia (cap_options' 1 kg m^2 blocks, docs/IMPORT.md); without one both are the same.
  bool physical = false;
  std::string artifacts_dir;        // pictures of failing tasks go to DIR/<task-id>/ (empty: none)
  // Called after each task finishes (from the calling thread): done, total, cached so far.
  std::function<void(int done, int total, int cached, const std::string& last)> progress;
  // Called with each task's result as it is known (from the calling thread, with progress).
  std::function<void(const TaskResult&)> on_result;
  // Set from any thread to stop the run: no further rollout starts, those running are stopped,
  // and run_tests returns ErrorKind::failed "interrupted" (nothing is cached for them). Null: never.
  const std::atomic<bool>* cancel = nullptr;
};

struct TrialResult {
  Outcome outcome = Outcome::fail;
  std::uint64_t seed = 0;
  std::string reason;               // one line, empty for a pass
  Verdict verdict;                  // per-object diagnostics, checks, collateral
  std::optional<format::Json> error;  // the code's error (kind, type, message, file, line) for ERROR
  format::Scene initial_scene, final_scene;
  double wall_ms = 0;               // the rollout's wall-clock time in its process
};

struct TaskResult {
  std::string task_id, skill, skill_id, instruction;
  Outcome outcome = Outcome::fail;
  int passed = 0, trials = 0;       // trials that passed, of how many
  std::string reason;               // the first failing trial's reason
  std::vector<TrialResult> trial_results;
  bool cached = false;
  std::string cache_key;
  double rollout_ms = 0;            // sum of the trials' rollout times (when run, or when cached: then)
  std::vector<std::string> pictures;  // expected.png, actual.png of a failing task
  // The task's recorded data is known to be wrong (format::Task::known_bad): the task still runs
  // and shows its outcome, but the counts below, the exit status and the accept gate leave it out.
  std::string known_bad;
};

struct TestRun {
  std::string commit;               // the revision the skills came from
  std::vector<TaskResult> results;  // sorted by skill, then task id
  int rollouts = 0;                 // rollouts executed by this run (0 when everything was cached)
  int cached = 0;                   // tasks answered from the cache
  int jobs = 1;
  double wall_ms = 0;
  double runtime_start_ms = 0;      // starting skl-runtime (interpreter, numpy, scipy), once per run
  std::vector<std::string> scope_skills;  // the skills whose tasks are in scope, sorted
  bool physical = false;            // TestOptions::physical
  // Counts of the results not marked known-bad; known_bad() counts those.
  int passed() const, failed() const, flaky() const, skipped() const, errors() const, known_bad() const;
};

Result<TestRun> run_tests(Repo& repo, const TestOptions& opts);

format::Json to_json(const TaskResult& r);
format::Json to_json(const TestRun& run);
Result<TaskResult> task_result_from_json(const format::Json& j);

// Stores a run's results as a git note on its commit (refs/notes/skl-tests), one operation
// (undoable). The note is canonical JSON: per task result and reason, and the counts.
Status record_results(Repo& repo, const TestRun& run);
// The recorded results of a commit, if any.
Result<std::optional<format::Json>> recorded_results(Repo& repo, const std::string& rev);

// skl bisect: the first commit on the current branch's first-parent line between `good` and `bad`
// at which `task` stops passing, re-running the task (as recorded at `bad`) with the skills of each
// probed commit. `good` empty: the commit that added the task; `bad` empty: HEAD.
struct BisectProbe {
  std::string commit, subject;
  Outcome outcome = Outcome::fail;
  std::string reason;
  bool cached = false;
};
struct BisectResult {
  std::string task_id, instruction;
  std::string good, bad;            // the ends, resolved
  int candidates = 0;               // commits after good up to bad
  std::string first_bad, subject, event, body;  // the answer
  std::vector<BisectProbe> probes;  // in the order they ran (good and bad first)
};
Result<BisectResult> bisect(Repo& repo, const std::string& task, const std::string& good, const std::string& bad,
                            const std::function<void(const BisectProbe&)>& on_probe = {});

// skl diff --behaviour: the tasks in scope (SKILL's and its callers') run with SKILL's source
// `a` and then `b`, everything else as `base` says (its skills and skill_sources are set here;
// its jobs, cancel and progress are used). One row per task, in the run's order; `changed` when
// the outcome differs or the largest object error moved by 1 mm or more.
struct BehaviourRow {
  std::string task, skill, instruction;
  Outcome a = Outcome::fail, b = Outcome::fail;
  std::string reason_a, reason_b;
  double error_a_mm = 0, error_b_mm = 0;  // worst_error_mm of each
  bool changed = false;
};
Result<std::vector<BehaviourRow>> behaviour_diff(Repo& repo, const std::string& skill, const std::string& source_a,
                                                 const std::string& source_b, TestOptions base = {});
// skl test --shard I/N: which shard (0-based) runs each of `ids`, balancing `durations` (ms per
// task id; a task without one counts as their median): longest first, each to the least-loaded
// shard. Deterministic: every machine of a sharded run computes the same plan.
std::vector<int> shard_plan(const std::vector<std::string>& ids, const std::map<std::string, double>& durations, int shards);
// The tasks' rollout times from the nearest test note on `commit`'s first-parent line (within
// `depth` commits) that records them; empty when none does.
Result<std::map<std::string, double>> recorded_durations(Repo& repo, const std::string& commit, int depth = 50);
// The largest x-y error of any object against the recorded final scene, over a result's trials.
double worst_error_mm(const TaskResult& r);

// The skills that call `names`, transitively, plus `names` themselves, from the calls each skill
// source makes (a skill → the skills it calls).
std::vector<std::string> with_callers(const std::map<std::string, std::vector<std::string>>& calls,
                                      const std::vector<std::string>& names);

}  // namespace skl::engine
