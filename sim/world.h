// A rollout's world: the scene's objects, the arm and its suction cup, and the cap_options
// primitives acting on them (CAP-OPTIONS-NOTES.md). Every contact is simulated (sim/contact.h):
// the arm is position-controlled, and its links and what it carries push the scene. Objects at
// rest for a while sleep; what is released, bumped, approached or uncovered wakes with what it
// touches, and only awake bodies are integrated by Simbody (sim/dynamics.cpp). What the arm
// carries follows the cup rigidly. Frames and units: sim/NOTATION.md.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "repo_format/records.h"
#include "repo_format/result.h"
#include "sim/arm.h"
#include "sim/geometry.h"
#include "sim/math.h"

namespace skl::sim {

struct Settings {
  double record_hz = 50;          // trajectory frames per simulated second (>= 30)
  double rest_speed = 5e-4;       // m/s: every linear speed below this (and angular below
  double rest_angular_speed = 0.01;  // rad/s) for rest_time means at rest
  double rest_time = 0.25;        // s
  double max_settle_time = 3;     // s: settle() stops here and warns
  double approach_height = 0.32;  // m above pick and place poses (cap_options)
  double release_gap = 2e-4;      // m: a held object is released this far above what it touches
  // The arm's links and the held object collide with the scene (pushed, knocked over, blocked);
  // off: they pass through (for tests of the kinematic side only).
  bool arm_contact = true;
  // A contact force on the arm or the held object above this stops the arm (a RobotError).
  double protective_stop_force = 150;  // N (a UR5's default force limit)
  // Objects at rest for rest_time sleep (are not integrated until something wakes them). Off:
  // every object is integrated all the time; the outcome must be the same (tests/sim).
  bool sleeping = true;
};

struct TrajectoryFrame {
  double t = 0;                // s
  std::vector<Pose> objects;   // X_WB per object, in the scene's order
  Pose tool;                   // X_WG
  Joints joints{};
  int held = -1;               // index of the held object, -1 for none
  bool suction = false;
};

struct Trajectory {
  std::vector<std::string> ids;  // object ids, in the scene's order
  std::vector<TrajectoryFrame> frames;
};

// Counters for benchmarks and tests.
struct SimStats {
  double sim_time = 0;           // s simulated in total (kinematic and dynamic)
  double dynamic_time = 0;       // s of that integrated by Simbody
  long steps = 0;                // integrator steps taken
  long islands = 0;              // Simbody systems built
  long bodies_integrated = 0;    // sum over islands of awake bodies
  double body_time = 0;          // body-seconds: sum over integrations of awake bodies x time
};

class World {
 public:
  // Builds the world from a scene (validated: sizes > 0, unit quaternions, known types). The
  // arm starts at home_joints(), suction off. `seed` is recorded for perturbations made later.
  static Result<World> create(const format::Scene& scene, const Settings& settings = {});
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;
  ~World();

  // ---- queries (cheap, const) -------------------------------------------------------------
  const std::vector<std::string>& object_ids() const;
  std::optional<int> find_object(const std::string& id) const;
  const format::SceneObject& object(int i) const;   // the initial record (type, colour, size…)
  Pose object_pose(int i) const;                     // full pose X_WB of the centre
  Pose object_pose_yaw(int i) const;                 // cap_options: centre, yaw-only rotation
  Aabb object_bbox(int i) const;                     // world axis-aligned box
  Pose end_effector_pose() const;                    // X_WG
  const Joints& joints() const;
  bool suction_on() const;
  std::optional<int> held() const;                   // the grasped object, if any
  double time() const;                               // s since the rollout began
  format::Scene scene() const;                       // current poses as a scene record
  const Trajectory& trajectory() const;
  const SimStats& stats() const;
  // Warnings collected so far (arm touching objects, nothing grasped, settle timeouts…).
  const std::vector<std::string>& warnings() const;
  // Ids of the objects the gripper has held during the rollout, in first-grasp order (the test
  // oracle's collateral: what moved without being picked up).
  const std::vector<std::string>& grasped() const;
  // FNV-1a of the bytes of every pose, velocity, joint angle, grasp and the time.
  std::uint64_t state_hash() const;

  // ---- motions and primitives ----------------------------------------------------------------
  // Moves the cup to X_WG: joint-space (smooth in joint angles, as cap_options) or along the
  // straight line between the cup positions (rotation interpolated). An unreachable target is
  // an error naming it, and nothing moves.
  Status move_end_effector_to(const Pose& X_WG, bool straight_line = false);
  // Suction on: grasps the rigid object the cup touches. Returns the grasped index, or nullopt
  // (a warning says what the cup touched: nothing, the table, a zone or a fixed object).
  std::optional<int> activate_end_effector();
  // Suction off: what was held is let go and everything settles. An error when the simulation
  // of what it touches fails (the watchdog).
  Status release_end_effector();
  bool check_grasp() const { return held().has_value(); }
  // Descends straight down from the cup's position until the cup touches something; returns
  // what it touched (-1 the table, -2 nothing below within reach).
  int descend_until_contact();
  // cap_options pick(obj): above the object's top centre, descend, grasp; stays at contact height.
  Result<bool> pick(int i);
  // cap_options put_first_on_second: see CAP-OPTIONS-NOTES.md. Returns whether something was
  // grasped and placed; a miss is reported in warnings, not an error. Errors: unreachable poses.
  Result<bool> put_first_on_second(const Pose& pick, const Pose& place);
  // Integrates until every awake body is at rest (at most Settings::max_settle_time).
  Status settle();
  // Integrates for `duration` seconds with the given objects awake, and whatever they touch or
  // come near (default: every object), none put to sleep during it. Tests measure drift with it.
  Status simulate_for(double duration, const std::vector<int>& wake = {});

 private:
  struct Impl;
  explicit World(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

// Seeded perturbation of a scene for robustness trials: every rigid object's x-y moved by up to
// `jitter_mm` (uniform in a disc), yaw turned by up to ±`jitter_deg`, friction scaled by a factor
// in [1 - friction_scale, 1 + friction_scale]; z kept. The same seed gives the same scene.
struct Perturbation {
  double jitter_mm = 0, jitter_deg = 0, friction_scale = 0;
};
format::Scene perturb(const format::Scene& scene, const Perturbation& p, std::uint64_t seed);

// The simulator's behaviour version, part of every cached test result's key (engine/testing.cpp):
// bump it with any change to sim/ that can move an object differently.
inline constexpr const char* k_simulator_version = "skl-sim-2 (Simbody 3.7, skl contact)";

// Physical constants of objects whose record leaves them out.
constexpr double k_default_block_mass = 0.1;   // kg
constexpr double k_default_friction = 0.7;     // static; dynamic is 5/7 of it
constexpr double k_table_top_z = -0.001;       // m, the table surface (cap_options)

}  // namespace skl::sim
