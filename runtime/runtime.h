// The Python skill runtime (SPEC §6): runs skill and task code on a scene in a sandboxed child
// process and returns what happened as plain data. The interpreter lives in a separate
// executable, skl-runtime (the "zygote"): started once, it imports numpy and scipy, then forks one
// confined child per rollout. This header is plain C++ (no Python, no Simbody): the engine and
// cli/ include it. Design: docs/ARCHITECTURE.md, "Why rollouts fork from a zygote".
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "repo_format/result.h"
#include "sim/world.h"

namespace skl::runtime {

struct Source {
  std::string name;  // the skill's name; empty for task code
  std::string file;  // the name tracebacks show: "skills/<name>.py", or the task file
  std::string code;
};

struct Limits {
  double wall_sec = 120;             // wall-clock time of the whole rollout
  double cpu_sec = 0;                // CPU time; 0 = the wall-clock limit
  std::uint64_t memory_mb = 2048;    // address space the code may add to the interpreter's
  std::uint64_t output_bytes = 1 << 20;  // printed characters before the rollout is stopped
};

struct RolloutRequest {
  format::Scene scene;
  Source task;
  std::vector<Source> skills;        // the skills available (the code's calls pick from them)
  std::vector<std::string> include;  // skill names loaded even when the code does not call them
  Limits limits;
  std::uint64_t seed = 0;            // seeds Python's random and numpy's global generator
  bool trajectory = false;           // return the recorded trajectory (for pictures)
  // The code answers pose and box queries from the state the simulator sent with its last
  // world-changing call (the same numbers, no round trip); off, each query asks the simulator.
  // Only tests turn it off, to show it changes nothing.
  bool cache_queries = true;
};

struct TraceFrame {
  std::string file, function, text;
  int line = 0;
};

// Why a rollout's code did not finish normally.
struct CodeError {
  // exception (the code raised), syntax (it does not compile), limit (time, CPU, memory or
  // output), exit (sys.exit, SystemExit, KeyboardInterrupt, os._exit), crash (a fatal signal).
  std::string kind;
  std::string type;     // exception type or signal name, e.g. "NameError", "SIGSEGV"
  std::string message;  // one line, for people
  std::string file;     // where, in skill or task source (empty when unknown)
  int line = 0, column = 0;
  std::vector<TraceFrame> frames;  // innermost last; only frames in skill and task files
};

struct RolloutResult {
  std::optional<CodeError> error;  // none: the code ran to its end
  format::Scene initial_scene, final_scene;
  std::vector<std::string> messages;  // say()
  std::string output;                 // printed, truncated to 64 KiB
  std::uint64_t output_chars = 0;     // printed in total
  std::vector<std::string> warnings;  // the simulator's (protective stops, nothing grasped, still moving…)
  std::vector<std::string> skills;    // skills loaded, in load order
  std::vector<std::string> grasped;   // ids of objects the gripper held at some point
  std::optional<sim::Trajectory> trajectory;
  double sim_time = 0;                // simulated seconds
  double wall_ms = 0, cpu_ms = 0;     // the child process's
  std::map<std::string, double> phases_ms;  // request, confine, world, runner: where the time went
  std::int64_t max_rss_kb = 0;
};

struct RuntimeOptions {
  std::string executable;  // skl-runtime; empty: find_runtime_executable()
  std::string scratch_parent;  // where per-rollout scratch directories go; empty: $TMPDIR or /tmp
  // Use (and start when none runs) the persistent runtime, which stays after this process exits
  // and saves the next one the interpreter's start. Unset: on unless SKL_RUNTIME_DAEMON=0.
  std::optional<bool> daemon;
  double idle_sec = 0;  // the persistent runtime exits after this long unused; 0: SKL_RUNTIME_IDLE_SEC or 600
};

// skl-runtime next to the running executable (build tree and install), or $SKL_RUNTIME.
std::string find_runtime_executable();

class Runtime {
 public:
  // Starts skl-runtime and waits until its interpreter is ready (numpy and scipy imported).
  // ErrorKind::environment when it cannot start (missing executable, no Landlock, Python error).
  static Result<Runtime> start(const RuntimeOptions& opts = {});
  Runtime(Runtime&&) noexcept;
  Runtime& operator=(Runtime&&) noexcept;
  ~Runtime();  // stops skl-runtime (and any rollout still running)

  // Runs one rollout and waits for it. Errors of the code are in the result (error); an Error is
  // returned only when the runtime itself failed (ErrorKind::environment) or the request is bad.
  // `cancel` (set from any thread or a signal handler): the wait ends within 0.1 s as
  // ErrorKind::failed "interrupted". The rollout itself runs on until this Runtime is destroyed,
  // which stops it: after an interruption, start a new Runtime for the next rollouts.
  Result<RolloutResult> run(const RolloutRequest& request, const std::atomic<bool>* cancel = nullptr);

  // Several rollouts at once: submit returns a ticket; wait returns the next finished rollout.
  Result<std::uint64_t> submit(const RolloutRequest& request);
  Result<std::pair<std::uint64_t, RolloutResult>> wait();
  // The same, keeping the ticket when that rollout failed (a scene that cannot be set up): the
  // outer error is the runtime's own failure, the inner one the rollout's.
  Result<std::pair<std::uint64_t, Result<RolloutResult>>> wait_each(const std::atomic<bool>* cancel = nullptr);

  // Parsing helpers (runtime/python/skl_parsing.py), run in skl-runtime with Python's ast.
  // what: "split" (one function + flat task code; args: expected function name), "header",
  // "calls", "check", "cap_convert" (a cap_options skill file as one function; arg: its name),
  // "free_calls" (called names the code does not define and Python does not provide).
  // Returns the helper's JSON object.
  Result<format::Json> parse(const std::string& what, const std::string& code, const std::string& arg = "");

  // Reads one cap_options pickle (kind "example": example.pkl, "skill": skill.pkl) as plain data
  // (runtime/python/skl_capread.py, "read"), in a confined child of skl-runtime: a pickle is
  // untrusted, and one that refers to anything but cap_options' records, numpy arrays, scipy
  // rotations and uuids is refused. ErrorKind::invalid with the reader's message for a bad pickle.
  Result<format::Json> unpickle(const std::string& kind, const std::string& bytes);

  // python version, landlock ABI, preloaded modules; with the persistent runtime also
  // daemon: {pid, socket, started (this call started it)}.
  const format::Json& info() const;

 private:
  struct Impl;
  explicit Runtime(std::unique_ptr<Impl> impl);
  static std::unique_ptr<Impl> connect_daemon(const std::string& exe, const std::string& scratch, double idle_sec);
  std::unique_ptr<Impl> m_impl;
};

// Validates a rollout result as sent by the child. The channel is untrusted (the code can write to
// it): every field is checked; object ids must be the scene's; numbers must be finite.
Result<RolloutResult> result_from_json(const format::Json& j, const format::Scene& scene);

}  // namespace skl::runtime
