// Internal to runtime/: the link between a rollout's code and its simulator (issue 13, point 2).
//
// A rollout is two processes. The simulator process (the zygote's child, trusted: it runs no
// Python) owns the sim::World and writes the rollout's result; the code process (its child,
// confined like the simulator process, and untrusted) runs the Python code, and reaches the
// world only through this link: one fixed-size call, one reply, over a Unix stream socket. The
// code cannot write the result channel (it never has that descriptor) nor the world's memory
// (another process), so the final scene a task is judged on is the simulator's.
//
// Plain C++ (no Python, no Simbody), so it can be tested and fuzzed on its own.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace skl::sim {
class World;
}

namespace skl::runtime::link {

enum class Op : std::uint32_t {
  objects = 1,  // -> text: JSON array of {id, type, color, size, category}
  pose,         // (index) -> 7 values: x y z qx qy qz qw, yaw-only rotation
  pose_full,    // (index) -> 7 values, the full rotation
  size,         // (index) -> 3 values
  color,        // (index) -> text; flag 1 when there is no colour
  bbox,         // (index) -> 6 values: lo xyz, hi xyz
  ee_pose,      // -> 7 values
  put,          // (v[0..7) pick, v[7..14) place) -> flag: something was grasped and placed
  move,         // (v[0..7) pose, flag: straight line)
  pick,         // (index) -> flag
  activate,     // -> flag: something was grasped
  release,      //
  check_grasp,  // -> flag
  time,         // -> 1 value, s
  ready,        // the code process is warm: the reply (when a request came) is the rollout to run
  report,       // `length` bytes of the runner's report (JSON text) follow; no reply
  state,        // -> the state (see Reply::state)
};

// What the code process sends: 136 bytes, the same on both sides (one build).
struct Call {
  Op op;
  std::int32_t index;
  std::uint32_t flag;
  std::uint32_t length;  // report only
  double v[14];
  std::uint32_t pad[2];
};
static_assert(sizeof(Call) == 136);

struct Reply {
  bool robot_error = false;  // text is the simulator's message (RobotError in Python)
  bool flag = false;
  std::vector<double> values;
  std::string text;
  // After every call that can change the world (and `objects`), its state as the queries would
  // answer it, so that the code process answers queries itself until the next such call: a
  // query costs no round trip. Layout: time, grasping (0/1), X_WG (7), then per object its
  // yaw-only pose (7), full pose (7) and world box (6). Empty on other replies.
  std::vector<double> state;
};
constexpr std::size_t k_state_head = 9, k_state_per_object = 20;

// Whether a call can change the world (its reply carries the state).
constexpr bool changes_world(Op op) {
  return op == Op::put || op == Op::move || op == Op::pick || op == Op::activate || op == Op::release;
}

// A broken link: the simulator process is gone or answered something impossible.
struct LinkError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ---- the code process's side -------------------------------------------------------------------
class Client {
 public:
  explicit Client(int fd) : m_fd(fd) {}
  Reply call(const Call& c);                 // throws LinkError
  void send_report(const std::string& json);  // throws LinkError
  int fd() const { return m_fd; }

 private:
  int m_fd;
};

// ---- the simulator process's side --------------------------------------------------------------
constexpr std::size_t k_max_report = 4u << 20;  // the runner's report (messages, output, error)

struct ServeOptions {
  pid_t code_pid = -1;       // signalled at the deadlines
  double abort_after_sec = 0;  // SIGABRT (faulthandler prints the stack) this long after the start; 0: never
  double kill_after_sec = 0;   // then SIGKILL; 0: never
  bool stop_at_ready = false;  // warm-up: return when the code process says it is ready
  int code_stat_fd = -1;       // /proc/<code_pid>/stat, opened before confinement: its CPU time
  // When the code process was told to start (its own wall-clock alarm runs from then): the origin
  // of the deadlines and of wall_ms and report_ms. Default: when serve() begins.
  std::chrono::steady_clock::time_point start{};
};

struct Served {
  std::string report;             // the runner's report, unparsed (untrusted)
  bool have_report = false;
  bool report_too_large = false;  // the code process was killed for it
  bool timed_out = false;         // the deadlines were reached
  bool ready = false;             // stop_at_ready: the code process is waiting for its rollout
  bool protocol_error = false;    // the code process sent something that is not a call (and was killed)
  double wall_ms = 0;             // until the link closed
  double report_ms = -1;          // when the report began to arrive (-1: none came)
  double report_cpu_ms = -1;      // the code process's CPU time then (-1: unknown)
};

// Answers calls on `fd` against `world` until the code process closes the link (or, with
// stop_at_ready, says it is ready). Never trusts what comes: indexes, numbers and lengths are
// checked, and the world's own checks apply.
Served serve(sim::World& world, int fd, const ServeOptions& options);

// Sends the answer to a pending `ready`: the rollout the code process runs (JSON text).
bool answer_ready(int fd, const std::string& rollout);

}  // namespace skl::runtime::link
