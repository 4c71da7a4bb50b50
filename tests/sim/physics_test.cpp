// The physics conformance suite (issue 14): scenarios with physical expectations — what statics
// and a stiff rigid-body model say — each run with sleeping on and off, which must end in the same
// scene (within 1 mm and 1 degree): sleeping is an optimisation, never an outcome.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <optional>
#include <string>

#include "sim/world.h"

namespace skl::sim {
namespace {

format::SceneObject box(const std::string& id, Vec3 centre, Vec3 size = {0.04, 0.04, 0.04}, double yaw = 0) {
  format::SceneObject o;
  o.id = id;
  o.type = "block";
  o.color = "red";
  o.size = size.array();
  o.position = centre.array();
  o.quaternion = quat_from_yaw(yaw).array();
  return o;
}
// A block resting on the table (or at height z0 of its bottom face).
format::SceneObject block(const std::string& id, double x, double y, Vec3 size = {0.04, 0.04, 0.04}, double yaw = 0,
                          double bottom = k_table_top_z) {
  return box(id, {x, y, bottom + size.z / 2}, size, yaw);
}
format::SceneObject cylinder(const std::string& id, Vec3 centre, double diameter, double height, Quat q = {}) {
  format::SceneObject o;
  o.id = id;
  o.type = "cylinder";
  o.color = "blue";
  o.size = {diameter, diameter, height};
  o.position = centre.array();
  o.quaternion = q.array();
  return o;
}

struct Outcome {
  std::vector<Pose> poses;
  std::vector<std::string> warnings;
  std::string error;  // of the first primitive that failed
  SimStats stats;
};

using Script = std::function<Status(World&)>;

Outcome run(const format::Scene& scene, const Script& script, bool sleeping) {
  Settings settings;
  settings.sleeping = sleeping;
  auto w = World::create(scene, settings);
  EXPECT_TRUE(w) << (w ? "" : w.error().message);
  Outcome out;
  if (!w) return out;
  Status st = script(*w);
  if (!st) out.error = st.error().message;
  if (Status s = w->settle(); !s && out.error.empty()) out.error = s.error().message;
  for (size_t i = 0; i < w->object_ids().size(); ++i) out.poses.push_back(w->object_pose(static_cast<int>(i)));
  out.warnings = w->warnings();
  out.stats = w->stats();
  return out;
}

// Runs the scenario with sleeping on and off, requires the same end within 1 mm and 1 degree, and
// returns the run with sleeping on (where every expectation is checked).
Outcome both(const format::Scene& scene, const Script& script) {
  Outcome on = run(scene, script, true), off = run(scene, script, false);
  EXPECT_EQ(on.error.empty(), off.error.empty()) << "on: " << on.error << "\noff: " << off.error;
  EXPECT_EQ(on.poses.size(), off.poses.size());
  for (size_t i = 0; i < on.poses.size() && i < off.poses.size(); ++i) {
    EXPECT_LE(norm(on.poses[i].p - off.poses[i].p), 1e-3) << scene.objects[i].id << " ends elsewhere with sleeping off";
    EXPECT_LE(deg(quat_angle(on.poses[i].q, off.poses[i].q)), 1.0) << scene.objects[i].id << " turned otherwise with sleeping off";
  }
  return on;
}

double tilt_deg(const Pose& X) { return deg(std::acos(std::clamp(rotate(X.q, {0, 0, 1}).z, -1.0, 1.0))); }
double moved(const Outcome& o, const format::Scene& s, int i) { return norm(o.poses[i].p - Vec3(s.objects[i].position)); }

Status ok_status(Result<bool> r) {
  if (!r) return r.error();
  return ok();
}

// ---- the arm and what it holds act on the scene -------------------------------------------

TEST(Physics, CarryingABlockLowThroughATowerKnocksItOver) {
  format::Scene s;
  s.objects = {block("carried", 0.45, -0.30)};
  for (int k = 0; k < 3; ++k) s.objects.push_back(block("t" + std::to_string(k), 0.50, 0.0, {0.04, 0.04, 0.04}, 0, k_table_top_z + 0.04 * k));
  Outcome o = both(s, [](World& w) -> Status {
    SKL_TRY_STATUS(ok_status(w.pick(0)));
    Pose X = w.end_effector_pose();
    SKL_TRY_STATUS(w.move_end_effector_to({{0.45, -0.30, 0.09}, X.q}, true));
    SKL_TRY_STATUS(w.move_end_effector_to({{0.50, 0.25, 0.09}, X.q}, true));  // through the tower at 3-7 cm
    return ok();
  });
  double most = 0;
  for (int k = 1; k <= 3; ++k) most = std::max(most, moved(o, s, k));
  EXPECT_GT(most, 0.018) << "the tower was not knocked over";
}

TEST(Physics, SweepingTheCupThroughABlockPushesIt) {
  format::Scene s;
  s.objects = {block("b", 0.50, 0.0)};
  Outcome o = both(s, [](World& w) -> Status {
    SKL_TRY_STATUS(w.move_end_effector_to({{0.50, -0.15, 0.02}, {}}));
    return w.move_end_effector_to({{0.50, 0.15, 0.02}, {}}, true);
  });
  EXPECT_TRUE(o.error.empty()) << o.error;
  EXPECT_GT(o.poses[0].p.y, 0.10) << "the block was not pushed ahead of the cup";
}

TEST(Physics, PressingTheCupIntoABlockIsAProtectiveStop) {
  format::Scene s;
  s.objects = {block("pressed", 0.50, 0.0)};
  Outcome o = both(s, [](World& w) -> Status {
    SKL_TRY_STATUS(w.move_end_effector_to({{0.50, 0.0, 0.10}, {}}));
    return w.move_end_effector_to({{0.50, 0.0, 0.01}, {}}, true);  // 3 cm into the block
  });
  EXPECT_NE(o.error.find("protective stop"), std::string::npos) << o.error;
  EXPECT_NE(o.error.find("'pressed'"), std::string::npos) << o.error;
  EXPECT_LT(moved(o, s, 0), 2e-3);
}

// ---- full-footprint support -----------------------------------------------------------------

// A block on a block of the same size, overhanging by `over` along x: statics says it stands
// while its centre of mass is over the support, up to half its width.
Outcome overhang(double size, double over) {
  format::Scene s;
  Vec3 sz{size, size, size};
  s.objects = {block("base", 0.50, 0.0, sz), block("top", 0.50 + over, 0.0, sz, 0, k_table_top_z + size)};
  return both(s, [](World& w) { return w.simulate_for(1.0); });
}

TEST(Physics, AnOverhangingBlockToplesAtTheStaticsAnswerWithin1mm) {
  for (double size : {0.03, 0.04, 0.06}) {
    Outcome stands = overhang(size, size / 2 - 1e-3), falls = overhang(size, size / 2 + 1e-3);
    EXPECT_LT(tilt_deg(stands.poses[1]), 1.0) << size << " m block fell with its centre 1 mm inside the edge";
    EXPECT_GT(tilt_deg(falls.poses[1]), 30.0) << size << " m block stood with its centre 1 mm beyond the edge";
  }
}

// ---- recorded inertia (format: SceneObject::inertia) ------------------------------------------

// cap_options' pybullet scenes gave every block 1 kg m^2 per axis: such a block barely turns in
// the seconds of a rollout, so one overhanging its support by 10 mm beyond its centre of mass
// stays up, where a physical block of the same mass topples.
TEST(Physics, ARecordedInertiaOf1KgM2KeepsAnOverhangingBlockUp) {
  auto scene = [](std::optional<std::array<double, 3>> inertia) {
    format::Scene s;
    s.objects = {block("base", 0.50, 0.0), block("top", 0.53, 0.0, {0.04, 0.04, 0.04}, 0, k_table_top_z + 0.04)};
    for (auto& o : s.objects) o.mass = 0.1, o.friction = 1.0, o.inertia = inertia;
    return s;
  };
  auto script = [](World& w) { return w.simulate_for(1.0); };
  Outcome physical = both(scene(std::nullopt), script), recorded = both(scene(std::array<double, 3>{1, 1, 1}), script);
  EXPECT_GT(tilt_deg(physical.poses[1]), 30.0) << "a physical block with its centre 10 mm beyond the edge stood";
  // It does turn, as the torque says: m g d / I = 0.0098 rad/s^2 about the edge, about 4.5 degrees
  // in the 1 s simulated and the up to 3 s of settling after it (the block is never at rest).
  EXPECT_GT(tilt_deg(recorded.poses[1]), 0.5) << "a block of 1 kg m^2 did not turn at all";
  EXPECT_LT(tilt_deg(recorded.poses[1]), 8.0) << "a block of 1 kg m^2 turned as a physical one";
  EXPECT_LT(moved(recorded, scene(std::nullopt), 1), 5e-3);
}

// The record's inertia is the principal moments in kg m^2 (not per unit mass): a block given its
// own solid inertia explicitly ends where the block without one does.
TEST(Physics, AnExplicitSolidInertiaEndsAsTheDefaultOne) {
  auto scene = [](bool explicit_inertia) {
    format::Scene s;
    const double m = 0.1, a = 0.04, b = 0.05, c = 0.12;  // a != b: the moments are per axis  // a tall block, off balance on a smaller one
    s.objects = {block("base", 0.50, 0.0, {0.03, 0.03, 0.03}), block("top", 0.525, 0.0, {a, b, c}, rad(20), k_table_top_z + 0.03)};
    s.objects[1].mass = m;
    if (explicit_inertia) s.objects[1].inertia = std::array<double, 3>{m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12};
    return s;
  };
  auto script = [](World& w) { return w.simulate_for(1.0); };
  Outcome implicit = run(scene(false), script, true), explicit_ = run(scene(true), script, true);
  ASSERT_EQ(implicit.poses.size(), 2u);
  ASSERT_EQ(explicit_.poses.size(), 2u);
  EXPECT_GT(tilt_deg(implicit.poses[1]), 30.0) << "the scenario should topple, or it shows nothing";
  EXPECT_LT(norm(implicit.poses[1].p - explicit_.poses[1].p), 1e-4);
  EXPECT_LT(deg(quat_angle(implicit.poses[1].q, explicit_.poses[1].q)), 0.1);
}

TEST(Physics, AnInertiaNoRigidBodyHasIsRefused) {
  format::Scene s;
  s.objects = {block("b", 0.5, 0.0)};
  s.objects[0].inertia = std::array<double, 3>{1, 1, 3};
  auto w = World::create(s);
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("inertia"), std::string::npos) << w.error().message;
  // Far below a solid's (2.7e-5 for 0.1 kg, 4 cm): it would turn unstably at the fixed step.
  s.objects[0].inertia = std::array<double, 3>{1e-6, 1e-6, 1e-6};
  auto tiny = World::create(s);
  ASSERT_FALSE(tiny);
  EXPECT_NE(tiny.error().message.find("under half the smallest moment of a solid"), std::string::npos) << tiny.error().message;
}

TEST(Physics, ABlockOnATurnedBaseHoldsWhatItsFootprintHolds) {
  // The base turned 45 degrees: its corner reaches 28 mm from its centre along x.
  format::Scene s;
  s.objects = {block("base", 0.50, 0.0, {0.04, 0.04, 0.04}, rad(45)),
               block("top", 0.525, 0.0, {0.04, 0.04, 0.04}, rad(45), k_table_top_z + 0.04)};
  Outcome o = both(s, [](World& w) { return w.simulate_for(1.0); });
  EXPECT_LT(tilt_deg(o.poses[1]), 1.0);
  EXPECT_LT(moved(o, s, 1), 1e-3);
}

TEST(Physics, CylindersStandingAndLyingStay) {
  format::Scene s;
  s.objects = {cylinder("standing", {0.45, -0.1, k_table_top_z + 0.03}, 0.04, 0.06),
               cylinder("lying", {0.55, 0.1, k_table_top_z + 0.02}, 0.04, 0.08, quat_from_axis_angle({1, 0, 0}, k_pi / 2))};
  Outcome o = both(s, [](World& w) { return w.simulate_for(1.0); });
  EXPECT_LT(moved(o, s, 0), 1e-3);
  EXPECT_LT(tilt_deg(o.poses[0]), 1.0);
  EXPECT_LT(moved(o, s, 1), 2e-3);
}

TEST(Physics, ABlockStandsOnAStandingAndOnALyingCylinder) {
  format::Scene s;
  s.objects = {cylinder("post", {0.45, -0.1, k_table_top_z + 0.03}, 0.05, 0.06),
               block("on_post", 0.45, -0.1, {0.04, 0.04, 0.04}, 0, k_table_top_z + 0.06),
               cylinder("log", {0.55, 0.1, k_table_top_z + 0.025}, 0.05, 0.10, quat_from_axis_angle({0, 1, 0}, k_pi / 2)),
               block("on_log", 0.55, 0.1, {0.06, 0.04, 0.02}, 0, k_table_top_z + 0.05)};
  Outcome o = both(s, [](World& w) { return w.simulate_for(1.0); });
  EXPECT_LT(moved(o, s, 1), 2e-3);
  EXPECT_LT(moved(o, s, 3), 3e-3);
}

// ---- rest is equilibrium ---------------------------------------------------------------------

TEST(Physics, TenAlignedBlocksStandTenSecondsAwakeWithoutDrift) {
  format::Scene s;
  // Clear of the arm, which stands above the middle of the table.
  for (int k = 0; k < 10; ++k) s.objects.push_back(block("b" + std::to_string(k), 0.45, -0.30, {0.04, 0.04, 0.04}, 0, k_table_top_z + 0.04 * k));
  Settings settings;
  auto w = World::create(s, settings);
  ASSERT_TRUE(w);
  ASSERT_TRUE(w->simulate_for(10.0));
  double drift = 0;
  for (int k = 0; k < 10; ++k) {
    Vec3 d = w->object_pose(k).p - Vec3(s.objects[k].position);
    drift = std::max(drift, std::hypot(d.x, d.y));
  }
  EXPECT_LE(drift, 0.2e-3);
  EXPECT_GT(w->stats().dynamic_time, 10.0 - 1e-6);
}

TEST(Physics, ATenBlockStackBuiltByPutFirstOnSecondStands) {
  format::Scene s;
  for (int k = 0; k < 10; ++k) s.objects.push_back(block("b" + std::to_string(k), 0.30 + 0.045 * k, -0.35));
  // As skill code stacks: each block onto the one placed before (the approach is 32 cm above the
  // place pose, so the held block clears the stack).
  Outcome o = both(s, [](World& w) -> Status {
    SKL_TRY_STATUS(ok_status(w.put_first_on_second(w.object_pose_yaw(0), Pose{{0.55, 0.20, 0.02}, {}})));
    for (int k = 1; k < 10; ++k) SKL_TRY_STATUS(ok_status(w.put_first_on_second(w.object_pose_yaw(k), w.object_pose_yaw(k - 1))));
    return w.simulate_for(2.0);
  });
  ASSERT_TRUE(o.error.empty()) << o.error;
  for (int k = 0; k < 10; ++k) {
    EXPECT_NEAR(o.poses[k].p.z, k_table_top_z + 0.02 + 0.04 * k, 1.5e-3) << k;
    EXPECT_LT(std::hypot(o.poses[k].p.x - 0.55, o.poses[k].p.y - 0.20), 2e-3) << k;
  }
}

// ---- bounded cost, clear failures -------------------------------------------------------------

TEST(Physics, ReleasingAHeldBlockThatOverlapsAnotherPopsThemApart) {
  format::Scene s;
  s.objects = {block("held", 0.45, -0.2), block("other", 0.50, 0.0)};
  double release_took = -1;
  Outcome o = both(s, [&](World& w) -> Status {
    SKL_TRY_STATUS(ok_status(w.pick(0)));
    Pose X = w.end_effector_pose();
    // Down into the other block: the arm presses it into the table and stops (a protective
    // stop) with the held block some way into it; then suction is let go.
    SKL_TRY_STATUS(w.move_end_effector_to({{0.50, 0.0, 0.10}, X.q}));
    Status st = w.move_end_effector_to({{0.50, 0.0, 0.05}, X.q}, true);
    EXPECT_FALSE(st);
    double t0 = w.time();
    Status released = w.release_end_effector();
    release_took = w.time() - t0;
    return released;
  });
  EXPECT_TRUE(o.error.empty()) << o.error;
  EXPECT_GE(release_took, 0);
  EXPECT_LT(release_took, 1.0) << "simulated seconds until both were at rest; " << (o.warnings.empty() ? "" : o.warnings.back());
  EXPECT_GT(o.poses[0].p.z, 0.04 + 0.02 + k_table_top_z - 1.5e-3) << "the released block is not on top";
}

TEST(Physics, ObjectsOverlappingInTheSceneArePushedApartBeforeTheRollout) {
  // 15 mm of one block inside another, as a scene recorded elsewhere may have them.
  format::Scene s;
  s.objects = {block("a", 0.50, 0.0), block("b", 0.525, 0.0)};
  Outcome o = both(s, [](World&) { return ok(); });
  EXPECT_GE(std::abs(o.poses[1].p.x - o.poses[0].p.x), 0.04 - 1e-3);
  EXPECT_LT(o.stats.dynamic_time, 5.0);
}

// ---- what already worked ------------------------------------------------------------------------

TEST(Physics, ABlockDroppedFromHeightLandsOnTheTable) {
  format::Scene s;
  s.objects = {box("dropped", {0.5, 0.0, 0.15})};
  Outcome o = both(s, [](World& w) { return w.settle(); });
  EXPECT_NEAR(o.poses[0].p.z, k_table_top_z + 0.02, 1e-3);
  EXPECT_LT(std::hypot(o.poses[0].p.x - 0.5, o.poses[0].p.y), 2e-3);
}

// Sleeping off is the full dynamics the sleeping-on runs are compared with: every object is
// integrated from the first instant, not only once something wakes it.
TEST(Physics, SleepingOffIntegratesEveryObjectFromTheStart) {
  format::Scene s;
  s.objects = {block("moved", 0.40, 0.20), block("far", 0.70, -0.40), block("other", 0.30, -0.40)};
  Script pick = [](World& w) { return ok_status(w.put_first_on_second(w.object_pose_yaw(0), Pose{{0.60, 0.10, 0.02}, {}})); };
  Outcome on = run(s, pick, true), off = run(s, pick, false);
  ASSERT_TRUE(on.error.empty() && off.error.empty()) << on.error << off.error;
  // Off: the two untouched blocks for the whole rollout, the moved one whenever it is not held.
  EXPECT_GT(off.stats.body_time, 2 * off.stats.sim_time);
  EXPECT_NEAR(off.stats.dynamic_time, off.stats.sim_time, 1e-9);
  // On: the untouched blocks sleep throughout.
  EXPECT_LT(on.stats.body_time, 0.5 * on.stats.sim_time);
  for (int i = 0; i < 3; ++i) EXPECT_LE(norm(on.poses[i].p - off.poses[i].p), 1e-3) << s.objects[i].id;
}

TEST(Physics, AnOccupiedPlaceLandsOnTop) {
  format::Scene s;
  s.objects = {block("moved", 0.40, 0.20), block("there", 0.60, -0.10, {0.05, 0.05, 0.05})};
  Outcome o = both(s, [](World& w) { return ok_status(w.put_first_on_second(w.object_pose_yaw(0), w.object_pose_yaw(1))); });
  EXPECT_NEAR(o.poses[0].p.z, 0.05 + 0.02 + k_table_top_z, 1.5e-3);
  EXPECT_LT(std::hypot(o.poses[0].p.x - 0.60, o.poses[0].p.y + 0.10), 2e-3);
}

TEST(Physics, APlaceHalfOverAnotherBlockLandsOnItOrNextToIt) {
  format::Scene s;
  s.objects = {block("moved", 0.40, 0.20), block("there", 0.60, -0.10)};
  Outcome o = both(s, [](World& w) {
    return ok_status(w.put_first_on_second(w.object_pose_yaw(0), Pose{{0.60, -0.07, 0.02}, {}}));
  });
  // 30 mm off a 40 mm block: its centre is beyond the edge, so it tips off and lies beside it.
  EXPECT_LT(o.poses[0].p.z, 0.04);
  EXPECT_GT(std::hypot(o.poses[0].p.x - 0.60, o.poses[0].p.y + 0.10), 0.02);
}

TEST(Physics, SameScriptGivesBitIdenticalStates) {
  format::Scene s;
  for (int k = 0; k < 4; ++k) s.objects.push_back(block("b" + std::to_string(k), 0.35 + 0.08 * k, -0.2));
  auto script = [](World& w) {
    for (int k = 1; k < 4; ++k) ASSERT_TRUE(w.put_first_on_second(w.object_pose_yaw(k), w.object_pose_yaw(0)));
  };
  auto a = World::create(s), b = World::create(s);
  ASSERT_TRUE(a && b);
  script(*a);
  script(*b);
  EXPECT_EQ(a->state_hash(), b->state_hash());
}

}  // namespace
}  // namespace skl::sim
