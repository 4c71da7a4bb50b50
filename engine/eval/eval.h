// skl eval (issue 16, docs/EVAL.md): a model and a library measured on a suite. For every case and
// seed the actor prompt that `skl run` uses (engine/teach.h actor_code: the library's retrieved
// skills and examples, or primitives only) writes task code, the code is rolled out in the
// sandbox, and the case's checks judge the final scene. Or, for a suite's author, the code comes
// from hand-written solutions (DIR/<case>.py) and no LLM is asked. The result is plain data
// (to_json) with what makes it reproducible: the model, the prompt hashes, the library's commit,
// the suite's hash and skl's version.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "engine/eval/suite.h"
#include "engine/oracle.h"
#include "engine/repo.h"
#include "engine/teach.h"
#include "repo_format/json_io.h"
#include "repo_format/result.h"

namespace skl::runtime {
class Runtime;
}

namespace skl::engine {

struct EvalOptions {
  Repo* library = nullptr;          // null: primitives only (the ablation --no-library)
  std::string rev;                  // the library's revision: a branch, tag or commit (empty: the current branch)
  int seeds = 0;                    // the first K seeds of each case (0: all of them)
  std::vector<std::string> cases;   // only these case ids (empty: every case)
  int jobs = 0;                     // rollouts at once (0: the number of cores)
  std::string solutions_dir;        // code from DIR/<case>.py instead of the LLM
  double time_limit_sec = 120;      // per rollout
  std::string skl_version;
  double price_input = -1, price_output = -1;  // USD per million tokens; < 0: unknown (no cost)
  // Called from the calling thread as each attempt is judged: it, and how many of how many are done.
  std::function<void(const struct EvalAttempt&, int done, int total)> on_attempt;
};

struct EvalAttempt {
  std::string case_id;
  std::uint64_t seed = 0;
  // pass | check-failed | exception (the code raised, did not compile or exited) | limit (time,
  // memory or output) | no-code (the LLM's answer held no usable code; a missing solution file) |
  // setup (the scene could not be set up)
  std::string outcome;
  std::string reason;               // one line; empty for a pass
  std::string error;                // the code's error with file and line (exception, limit)
  std::string code;
  std::vector<CheckResult> checks;
  int llm_calls = 0;
  std::int64_t prompt_tokens = 0, completion_tokens = 0;
  double llm_ms = 0, rollout_ms = 0;
  std::string prompt_sha;           // of the rendered actor prompt (empty with solutions)
  format::Scene final_scene;        // where the rollout ended (none without one), for pictures
};

struct EvalCaseSummary {
  std::string id, kind, instruction;
  int attempts = 0, passed = 0;
  double rate = 0, lo = 0, hi = 0;  // success rate and its 95 % Wilson interval
  std::map<std::string, int> outcomes;
};

struct EvalRun {
  std::string suite, suite_origin, suite_hash;
  std::string mode;                 // llm | solutions
  std::string model, provider;      // empty with solutions
  bool library = false;
  std::string library_rev, library_commit;  // the revision as asked (or the current branch's name), its commit
  std::string actor_family_sha;     // SHA-256 of the actor prompt's templates
  std::string skl_version, started;
  int seeds = 0;                    // EvalOptions::seeds
  bool interrupted = false;         // Ctrl-C: only the finished attempts are here
  std::string stopped;              // an environment error that stopped the run (the LLM service)
  std::vector<EvalAttempt> attempts;  // by case (suite order), then seed
  std::vector<EvalCaseSummary> cases;  // every case of the suite in scope, with what finished
  double wall_ms = 0, llm_ms = 0, skl_ms = 0;  // skl's own time: wall minus waiting for the LLM
  double price_input = -1, price_output = -1;
  EvalCaseSummary total;            // over every attempt ("id" empty)
  double cost() const;              // USD, < 0 when the prices are unknown
};

// The 95 % Wilson score interval of k successes in n trials ({0, 1} for n = 0).
std::pair<double, double> wilson_interval(int k, int n);

// Runs the suite. `ctx` gives the LLM (unused with solutions) and the runtime for parsing the
// LLM's answers; `rollouts` runs the rollouts (another connection, so both can go on at once).
// An ErrorKind::environment failure of the LLM stops the run with `stopped` set; Ctrl-C
// (llm_interrupt_flag, in both modes) stops it with `interrupted`; so does a runtime that fails
// (`stopped`); all keep what finished. Errors, before anything runs: a case id not in the suite, a
// library branch that does not exist, a solutions folder that does not.
Result<EvalRun> run_eval(const Suite& suite, const EvalOptions& opts, TeachContext& ctx, runtime::Runtime& rollouts);

format::Json to_json(const EvalRun& run);
// Reads a result written by to_json (for --compare and reports); strict about what it uses.
Result<EvalRun> eval_from_json(const format::Json& j, const std::string& source);

}  // namespace skl::engine
