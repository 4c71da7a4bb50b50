// The tabletop pick-and-place workload shared by every engine in bench/sim (README.md there).
//
// Plain C++ and no engine headers: each engine's program implements `World` (a handful of
// queries and commands on its own simulation) and calls `bench_main`, which parses the common
// command line, builds the scene through the engine's factory, runs the task with the one driver
// below and prints one JSON line per repeat. The scene, the trajectories, the guards and the
// settle test are therefore identical in every engine; only the physics differs.
//
// Frames and units (sim/NOTATION.md): SI, z up, everything in W. E is the tool frame, at the
// centre of the bottom face of the suction tip; the tool never rotates (R_WE = identity) and every
// cube starts at yaw 0.
#pragma once

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace skl_bench {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline double norm(const Vec3& a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
inline double dist_xy(const Vec3& a, const Vec3& b) { return std::hypot(a.x - b.x, a.y - b.y); }

// ---- Scene -------------------------------------------------------------------------------------

inline constexpr double k_gravity = 9.81;          // m/s^2, along -z
inline constexpr double k_cube_half = 0.02;        // m, half edge of every cube
inline constexpr double k_cube_mass = 0.1;         // kg, uniform density
inline constexpr double k_friction = 0.5;          // Coulomb coefficient of every contact pair
inline constexpr double k_table_top_z = -0.001;    // m, the table's top surface
inline constexpr double k_cube_rest_z = k_table_top_z + k_cube_half;  // 0.019 m, centre on table
// The table as a box (engines may use a half-space at k_table_top_z instead).
inline constexpr Vec3 k_table_centre = {0.5, 0.0, k_table_top_z - 0.02};  // m
inline constexpr Vec3 k_table_half = {0.5, 0.75, 0.02};                    // m
// Workspace, where the cubes are placed (centres keep k_cube_half + 1 cm inside it).
inline constexpr double k_work_x_min = 0.25, k_work_x_max = 0.75;  // m
inline constexpr double k_work_y_min = -0.5, k_work_y_max = 0.5;   // m
// Suction tip: a box hanging from E, so its centre is E + (0, 0, k_tip_half.z). Kinematic.
inline constexpr Vec3 k_tip_half = {0.015, 0.015, 0.01};  // m

// Pick spots: cube k (k < 3) starts at k_pick_spot[k]; the pick task picks cube 0, the tower
// task cubes 0, 1, 2 in turn. Everything is placed at k_place_spot (B), which stays free.
inline constexpr Vec3 k_pick_spot[3] = {{0.40, -0.20, k_cube_rest_z},
                                        {0.40, 0.00, k_cube_rest_z},
                                        {0.40, 0.20, k_cube_rest_z}};
inline constexpr Vec3 k_place_spot = {0.60, 0.20, k_cube_rest_z};
inline constexpr double k_spot_clearance = 0.08;  // m, other cubes' centres from A0..A2 and B
inline constexpr double k_cube_spacing = 0.06;    // m, between centres (> the 5.7 cm diagonal)
inline constexpr std::uint64_t k_layout_seed = 20261201;
inline constexpr int k_max_objects = 40;

// ---- Task --------------------------------------------------------------------------------------

inline constexpr double k_approach_dz = 0.32;  // m, travel height of E above a resting cube centre
inline constexpr double k_travel_z = k_cube_rest_z + k_approach_dz;  // 0.339 m, z of E in transit
inline constexpr Vec3 k_tool_start = {k_pick_spot[0].x, k_pick_spot[0].y, k_travel_z};  // p_WE
inline constexpr double k_retreat_dz = 0.10;     // m, tool raise after release
inline constexpr double k_stack_clearance = 0.05;  // m, least gap between a carried cube and the stack
inline constexpr double k_mean_speed = 0.3;      // m/s, every segment lasts distance / this
inline constexpr double k_min_move_s = 0.2;      // s, shortest segment
// Guarded moves aim this far past the expected contact and stop at the first contact, so they
// touch at about 0.06 m/s (the quintic is nearly at rest there) instead of the 0.45 m/s peak.
inline constexpr double k_guard_overshoot = 0.002;  // m
inline constexpr double k_guard_period = 1e-3;      // s, guards are checked this often (or every
                                                    // step, when the engine's step is longer)
inline constexpr double k_grasp_dwell_s = 0.1;      // s, suction builds up before the lift
inline constexpr double k_release_dwell_s = 0.1;    // s, suction vents before the retreat
inline constexpr double k_rest_speed = 5e-3;        // m/s, every cube below it ...
inline constexpr double k_rest_window_s = 0.1;      // s, ... this long counts as at rest
inline constexpr double k_settle_max_s = 2.0;       // s, settle gives up (not a failure) after it
inline constexpr double k_tower_hold_s = 2.0;       // s, the tower stands this long for the drift

// pick: one pick-and-place; tower: cubes 0, 1, 2 stacked on B; stack10: cubes 0..9 stacked on B.
enum class Task { pick, tower, stack10 };
inline const char* task_name(Task t) { return t == Task::pick ? "pick" : t == Task::tower ? "tower" : "stack10"; }
// Pick-and-places in a task: cubes 0 .. n-1 go onto B in turn, cube k at stack level k.
inline int task_placements(Task t) { return t == Task::pick ? 1 : t == Task::tower ? 3 : 10; }

// The initial cube centres, p_WBo for cube i (n x 3), in W: cubes 0..2 on the pick spots, the
// rest from a fixed-seed integer generator on a 1 mm lattice (so every platform gets the same
// layout), k_cube_spacing apart and k_spot_clearance from A0..A2 and B. All at yaw 0, at rest.
struct Scene {
  std::vector<Vec3> objects;
};

// splitmix64: a generator defined entirely by integer arithmetic.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : m_state(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (m_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform integer in [lo, hi] (the modulo bias is irrelevant here and platform-independent).
  std::int64_t uniform(std::int64_t lo, std::int64_t hi) {
    return lo + static_cast<std::int64_t>(next() % std::uint64_t(hi - lo + 1));
  }

 private:
  std::uint64_t m_state;
};

inline Scene make_scene(int n_objects) {
  if (n_objects < 1 || n_objects > k_max_objects) throw std::invalid_argument("n_objects out of range");
  struct Mm {
    std::int64_t x, y;
  };
  auto mm = [](double m) { return std::int64_t(std::llround(m * 1000.0)); };
  auto sq = [](std::int64_t v) { return v * v; };
  const std::int64_t margin = mm(k_cube_half) + 10;
  const std::int64_t x_lo = mm(k_work_x_min) + margin, x_hi = mm(k_work_x_max) - margin;
  const std::int64_t y_lo = mm(k_work_y_min) + margin, y_hi = mm(k_work_y_max) - margin;
  std::vector<Mm> spots;  // A0..A2 and B
  for (const Vec3& p : k_pick_spot) spots.push_back({mm(p.x), mm(p.y)});
  spots.push_back({mm(k_place_spot.x), mm(k_place_spot.y)});
  std::vector<Mm> placed;
  Rng rng(k_layout_seed);
  Scene scene;
  for (int i = 0; i < n_objects; ++i) {
    if (i < 3) {
      placed.push_back(spots[i]);
      scene.objects.push_back(k_pick_spot[i]);
      continue;
    }
    for (int attempt = 0;; ++attempt) {
      if (attempt == 100000) throw std::runtime_error("make_scene: no room for another cube");
      const Mm c{rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi)};
      bool ok = true;
      for (const Mm& s : spots) ok = ok && sq(c.x - s.x) + sq(c.y - s.y) >= sq(mm(k_spot_clearance));
      for (const Mm& p : placed) ok = ok && sq(c.x - p.x) + sq(c.y - p.y) >= sq(mm(k_cube_spacing));
      if (!ok) continue;
      placed.push_back(c);
      scene.objects.push_back({c.x / 1000.0, c.y / 1000.0, k_cube_rest_z});
      break;
    }
  }
  return scene;
}

// The scene of a task: make_scene(n), except stack10's: ten cubes in a row at y = -0.35 m, 4.5 cm
// apart from x = 0.30 m, far enough from B that the arm reaching for the next cube clears the
// rising stack (on make_scene(10)'s layout skl's arm meets the 8-cube stack with its wrist
// reaching for cube 8, a protective stop, as a real arm would).
inline Scene make_task_scene(Task task, int n_objects) {
  if (task != Task::stack10) return make_scene(n_objects);
  if (n_objects != 10) throw std::invalid_argument("the stack10 task has exactly 10 cubes");
  Scene scene;
  for (int k = 0; k < 10; ++k) scene.objects.push_back({0.30 + 0.045 * k, -0.35, k_cube_rest_z});
  return scene;
}

// ---- Tool motion -------------------------------------------------------------------------------

// A straight-line move of E from p0 at t0 to p1 at t1 on a quintic (minimum-jerk) profile: zero
// velocity and acceleration at both ends; E holds p0 before t0 and p1 after t1. A hold is a
// segment with p0 == p1. Peak speed is 1.875 |p1 - p0| / (t1 - t0).
struct ToolSegment {
  double t0 = 0, t1 = 0;  // s
  Vec3 p0, p1;            // p_WE, m

  static ToolSegment hold(double t, const Vec3& p) { return {t, t, p, p}; }
  double duration() const { return t1 - t0; }
  // Position of E at time t, p_WE(t).
  Vec3 position(double t) const {
    const double T = duration();
    if (T <= 0 || t >= t1) return p1;
    if (t <= t0) return p0;
    const double u = (t - t0) / T;
    const double s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    return p0 + s * (p1 - p0);
  }
  // Velocity of E at time t, v_WE(t).
  Vec3 velocity(double t) const {
    const double T = duration();
    if (T <= 0 || t <= t0 || t >= t1) return {};
    const double u = (t - t0) / T;
    const double ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / T;
    return ds * (p1 - p0);
  }
};

inline double move_duration(const Vec3& from, const Vec3& to) {
  return std::max(k_min_move_s, norm(to - from) / k_mean_speed);
}

// ---- What an engine provides -------------------------------------------------------------------

// One live simulation of a Scene. Objects are numbered as in Scene::objects. The tool starts at
// k_tool_start, at rest, holding nothing; time starts at 0.
class World {
 public:
  virtual ~World() = default;
  // Simulated time, s.
  virtual double time() const = 0;
  // How often the driver looks at the world (guards, settle test): k_guard_period, or the step
  // when the engine's step is longer. Every advance_to target is a multiple of it or a segment end.
  virtual double control_period() const = 0;
  // From now on E follows seg.position(t) (and holds seg.p1 after seg.t1). seg.t0 == time(); the
  // new segment starts where the tool is, but its velocity may jump (a guarded stop).
  virtual void set_tool_motion(const ToolSegment& seg) = 0;
  // Integrates until time() >= t - 1e-9.
  virtual void advance_to(double t) = 0;
  // The tip is in contact with object `obj` (engine's contact detection, or a gap under 0.3 mm).
  virtual bool tool_touches(int obj) const = 0;
  // Object `obj` is in contact with the table or another object (the tool does not count).
  virtual bool object_touches_other(int obj) const = 0;
  // Welds object `obj` to the tool at their current relative pose / removes that weld.
  virtual void grasp(int obj) = 0;
  virtual void release(int obj) = 0;
  // Centre of object `obj`, p_WBo, m.
  virtual Vec3 object_position(int obj) const = 0;
  // Largest linear speed of any object's centre, m/s.
  virtual double max_object_speed() const = 0;
};

// ---- The driver --------------------------------------------------------------------------------

struct TaskResult {
  bool ok = false;
  std::string error;        // why, when !ok
  double sim_s = 0;         // simulated time of the whole task
  double place_err_mm = 0;  // x-y distance of the (top) placed cube's final centre from B
  double drift_mm = 0;      // tower: max x-y displacement of cubes 0..2 over the 2 s hold
};

class Driver {
 public:
  Driver(World& world, bool verbose) : m_w(world), m_verbose(verbose), m_tool(k_tool_start) {}

  // One put_first_on_second: pick `obj` from where it lies, place it on B at stack level
  // `level` (0 = on the table, k = on top of k cubes), retreat, settle. Returns "" or an error.
  std::string pick_and_place(int obj, int level) {
    m_obj = obj;
    // Transit to above the cube (a no-op for the first pick: the tool starts there).
    const Vec3 p_obj = m_w.object_position(obj);
    const Vec3 above_obj{p_obj.x, p_obj.y, k_travel_z};
    if (norm(above_obj - m_tool) > 1e-6) move("transit", above_obj, Guard::none, obj);

    // Descend onto the cube's top face, guarded by tip contact.
    const double top_z = p_obj.z + k_cube_half;
    if (!move("descend", {m_tool.x, m_tool.y, top_z - k_guard_overshoot}, Guard::tool_touches, obj))
      return "descend: the tip never touched cube " + std::to_string(obj);
    m_w.grasp(obj);
    hold("grasp", k_grasp_dwell_s);
    const Vec3 r_EB = m_w.object_position(obj) - m_tool;  // held cube centre from E, in W

    // Lift, carry above B (compensating the grasp offset), lower until the cube touches anything.
    // The held cube clears the stack by k_stack_clearance (k_travel_z up to a 7-cube stack).
    const double stack_top_z = k_table_top_z + 2.0 * k_cube_half * level;
    const double travel_z = std::max(k_travel_z, stack_top_z + 2.0 * k_cube_half + k_stack_clearance);
    move("lift", {m_tool.x, m_tool.y, travel_z}, Guard::none, obj);
    move("carry", {k_place_spot.x - r_EB.x, k_place_spot.y - r_EB.y, travel_z}, Guard::none, obj);
    const double surface_z = k_table_top_z + 2.0 * k_cube_half * level;
    const double contact_z = surface_z + k_cube_half - r_EB.z;  // E when the cube lands
    if (!move("lower", {m_tool.x, m_tool.y, contact_z - k_guard_overshoot},
              Guard::object_touches_other, obj))
      return "lower: cube " + std::to_string(obj) + " never touched anything";
    m_w.release(obj);
    hold("release", k_release_dwell_s);
    move("retreat", m_tool + Vec3{0, 0, k_retreat_dz}, Guard::none, obj);
    settle();
    return "";
  }

  // Holds the tool still until every object is at rest (k_rest_window_s below k_rest_speed) or
  // k_settle_max_s have passed.
  void settle() {
    const double t0 = m_w.time(), tick = m_w.control_period();
    m_w.set_tool_motion(ToolSegment::hold(t0, m_tool));
    double quiet = 0;
    for (long k = 1; quiet < k_rest_window_s - 1e-9 && m_w.time() < t0 + k_settle_max_s - 1e-9; ++k) {
      const double before = m_w.time();
      m_w.advance_to(t0 + k * tick);
      quiet = m_w.max_object_speed() < k_rest_speed ? quiet + (m_w.time() - before) : 0.0;
    }
    log("settle", t0);
  }

  void hold(const char* phase, double duration) {
    const double t0 = m_w.time();
    m_w.set_tool_motion(ToolSegment::hold(t0, m_tool));
    m_w.advance_to(t0 + duration);
    log(phase, t0);
  }

 private:
  enum class Guard { none, tool_touches, object_touches_other };

  // A quintic move of E from where it is to `to`, checked every control period; a guarded move
  // stops where the guard first holds and reports whether it did.
  bool move(const char* phase, const Vec3& to, Guard guard, int obj) {
    const double t0 = m_w.time(), tick = m_w.control_period();
    const ToolSegment seg{t0, t0 + move_duration(m_tool, to), m_tool, to};
    m_w.set_tool_motion(seg);
    for (long k = 1; m_w.time() < seg.t1 - 1e-9; ++k) {
      m_w.advance_to(std::min(t0 + k * tick, seg.t1));
      const bool hit = (guard == Guard::tool_touches && m_w.tool_touches(obj)) ||
                       (guard == Guard::object_touches_other && m_w.object_touches_other(obj));
      if (hit) {
        m_tool = seg.position(m_w.time());
        m_w.set_tool_motion(ToolSegment::hold(m_w.time(), m_tool));
        log(phase, t0);
        return true;
      }
    }
    m_tool = to;
    log(phase, t0);
    return guard == Guard::none;
  }

  void log(const char* phase, double t0) const {
    if (!m_verbose) return;
    const Vec3 p = m_w.object_position(m_obj);
    std::fprintf(stderr,
                 "  %-8s %6.3f..%6.3f s  E = (%.4f, %.4f, %.4f)  cube %d at (%.5f, %.5f, %.5f)"
                 "  max cube speed %.2e m/s\n",
                 phase, t0, m_w.time(), m_tool.x, m_tool.y, m_tool.z, m_obj, p.x, p.y, p.z,
                 m_w.max_object_speed());
  }

  World& m_w;
  bool m_verbose;
  Vec3 m_tool;    // p_WE as commanded
  int m_obj = 0;  // the cube being moved, for the log
};

// Runs a whole task on a freshly built world.
inline TaskResult run_task(World& world, Task task, bool verbose) {
  TaskResult r;
  Driver d(world, verbose);
  const int n_place = task_placements(task);
  for (int k = 0; k < n_place; ++k) {
    r.error = d.pick_and_place(k, k);
    if (!r.error.empty()) {
      r.sim_s = world.time();
      return r;
    }
  }
  if (task != Task::pick) {
    std::vector<Vec3> before;
    for (int k = 0; k < n_place; ++k) before.push_back(world.object_position(k));
    d.hold("stand", k_tower_hold_s);
    for (int k = 0; k < n_place; ++k)
      r.drift_mm = std::max(r.drift_mm, 1000.0 * dist_xy(world.object_position(k), before[k]));
    // The tower must actually stand: each cube one edge above the one below it, near B.
    for (int k = 0; k < n_place && r.error.empty(); ++k) {
      const Vec3 p = world.object_position(k);
      if (std::abs(p.z - (k_cube_rest_z + 2.0 * k_cube_half * k)) > 0.005 || dist_xy(p, k_place_spot) > 0.01)
        r.error = "tower: cube " + std::to_string(k) + " is not in the stack";
    }
  }
  const Vec3 placed = world.object_position(n_place - 1);
  r.place_err_mm = 1000.0 * dist_xy(placed, k_place_spot);
  if (r.error.empty() && r.place_err_mm > 10.0) r.error = "placed cube ended more than 10 mm from B";
  r.sim_s = world.time();
  r.ok = r.error.empty();
  return r;
}

// ---- Command line and output -------------------------------------------------------------------

struct Options {
  Task task = Task::pick;
  int objects = 5;
  int repeats = 1;
  bool verbose = false;
};

inline bool parse_int(const char* s, int lo, int hi, int& out) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi) return false;
  out = static_cast<int>(v);
  return true;
}

// Returns 0 to go on, or the exit status (0 after --help, 2 on a bad argument).
inline int parse_args(int argc, char** argv, const char* program, Options& o, bool& stop) {
  stop = false;
  auto usage = [&](std::FILE* f) {
    std::fprintf(f,
                 "usage: %s --task pick|tower|stack10 [--objects N] [--repeats R] [--verbose]\n"
                 "  Runs the bench/sim tabletop workload R times (default 1) with N cubes (1..%d,\n"
                 "  default 5; tower needs 3, stack10 10) and prints one JSON object per repeat.\n"
                 "  --verbose logs every phase to stderr.\n",
                 program, k_max_objects);
  };
  bool have_task = false, have_objects = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      stop = true;
      return 0;
    } else if (a == "--verbose") {
      o.verbose = true;
    } else if (a == "--task") {
      const char* v = value();
      if (v && std::strcmp(v, "pick") == 0) o.task = Task::pick;
      else if (v && std::strcmp(v, "tower") == 0) o.task = Task::tower;
      else if (v && std::strcmp(v, "stack10") == 0) o.task = Task::stack10;
      else {
        std::fprintf(stderr, "%s: --task must be pick, tower or stack10\n", program);
        stop = true;
        return 2;
      }
      have_task = true;
    } else if (a == "--objects" || a == "--repeats") {
      const char* v = value();
      int& dst = a == "--objects" ? o.objects : o.repeats;
      have_objects = have_objects || a == "--objects";
      const int hi = a == "--objects" ? k_max_objects : 1000000;
      if (!v || !parse_int(v, 1, hi, dst)) {
        std::fprintf(stderr, "%s: %s needs an integer in 1..%d\n", program, a.c_str(), hi);
        stop = true;
        return 2;
      }
    } else {
      std::fprintf(stderr, "%s: unknown argument '%s'\n", program, a.c_str());
      usage(stderr);
      stop = true;
      return 2;
    }
  }
  if (!have_task) {
    std::fprintf(stderr, "%s: --task is required\n", program);
    usage(stderr);
    stop = true;
    return 2;
  }
  if (o.task == Task::stack10 && !have_objects) o.objects = 10;
  if (o.task == Task::stack10 && o.objects != 10) {
    std::fprintf(stderr, "%s: the stack10 task has exactly 10 cubes (--objects 10)\n", program);
    stop = true;
    return 2;
  }
  if (o.objects < task_placements(o.task)) {
    std::fprintf(stderr, "%s: the %s task needs --objects %d or more\n", program, task_name(o.task),
                 task_placements(o.task));
    stop = true;
    return 2;
  }
  return 0;
}

// The whole program of an engine's benchmark: `make_world(const Scene&)` returns a
// std::unique_ptr<World> (derived) and may throw with a message. build_ms times make_world;
// wall_ms times run_task only. Exit status 0, 1 if a repeat failed or a world could not be
// built, 2 on bad arguments.
template <class MakeWorld>
int bench_main(int argc, char** argv, const char* engine, MakeWorld make_world) {
  const char* program = argc > 0 ? argv[0] : engine;
  Options o;
  bool stop = false;
  const int rc = parse_args(argc, argv, program, o, stop);
  if (stop) return rc;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  int status = 0;
  try {
    const Scene scene = make_task_scene(o.task, o.objects);
    for (int rep = 0; rep < o.repeats; ++rep) {
      const auto t_build = Clock::now();
      auto world = make_world(scene);
      const auto t_run = Clock::now();
      const TaskResult r = run_task(*world, o.task, o.verbose);
      const auto t_end = Clock::now();
      const double wall_ms = ms(t_end - t_run);
      std::printf("{\"engine\": \"%s\", \"task\": \"%s\", \"objects\": %d, \"repeat\": %d, "
                  "\"wall_ms\": %.3f, \"sim_s\": %.4f, \"rtf\": %.3f, \"place_err_mm\": %.4f, "
                  "\"drift_mm\": %.4f, \"build_ms\": %.3f, \"ok\": %s}\n",
                  engine, task_name(o.task), o.objects, rep, wall_ms, r.sim_s,
                  wall_ms > 0 ? r.sim_s / (wall_ms / 1000.0) : 0.0, r.place_err_mm, r.drift_mm,
                  ms(t_run - t_build), r.ok ? "true" : "false");
      std::fflush(stdout);
      if (!r.ok) {
        std::fprintf(stderr, "%s: repeat %d failed: %s\n", program, rep, r.error.c_str());
        status = 1;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 1;
  }
  return status;
}

}  // namespace skl_bench
