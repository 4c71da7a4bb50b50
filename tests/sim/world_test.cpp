// Physical outcomes of the simulator's primitives, with tolerances (issue 3). Scenes are built
// inline; every test asserts positions, angles or messages.
#include "sim/world.h"

#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace skl::sim {
namespace {

format::SceneObject block(const std::string& id, double x, double y, Vec3 size = {0.04, 0.04, 0.04}, double yaw = 0,
                          const std::string& type = "block") {
  format::SceneObject o;
  o.id = id;
  o.type = type;
  o.color = "red";
  o.size = size.array();
  o.position = {x, y, size.z / 2 + k_table_top_z};
  if (type == "zone") o.position[2] = k_table_top_z + size.z / 2, o.category = "fixed";
  o.quaternion = quat_from_yaw(yaw).array();
  return o;
}

World make(const format::Scene& s) {
  auto w = World::create(s);
  EXPECT_TRUE(w) << (w ? "" : w.error().message);
  return std::move(*w);
}

double xy_error(Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y); }
double yaw_error_deg(double a, double b) { return std::abs(deg(wrap_angle(a - b))); }

// Found by tests/fuzz/fuzz_world_link (corpus/world_link/far-straight-line): a straight-line
// target 1e300 m away overflowed the sample count. Now an error naming the target; nothing moves.
TEST(World, AStraightLineFarOutOfReachIsAnErrorAndNothingMoves) {
  format::Scene s;
  s.objects = {block("a", 0.5, 0.0)};
  World w = make(s);
  Joints before = w.joints();
  for (double far : {1e300, -1e300, 1e6}) {
    Status st = w.move_end_effector_to(Pose{{far, 0, 0.2}, {0, 0, 0, 1}}, /*straight_line=*/true);
    ASSERT_FALSE(st);
    EXPECT_NE(st.error().message.find("out of the arm's reach"), std::string::npos) << st.error().message;
    EXPECT_EQ(w.joints(), before);
  }
}

TEST(World, PickAndPlaceOfA4cmCubeLandsWithin2mmAnd1Degree) {
  format::Scene s;
  s.objects = {block("cube", 0.40, -0.20, {0.04, 0.04, 0.04}, 0.3), block("other", 0.55, -0.30)};
  World w = make(s);
  Pose place{{0.62, 0.18, 0.1}, quat_from_yaw(rad(30))};
  auto r = w.put_first_on_second(w.object_pose_yaw(0), place);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(*r);
  Pose X = w.object_pose(0);
  EXPECT_LT(xy_error(X.p, place.p), 0.002);
  EXPECT_LT(yaw_error_deg(yaw_of(X.q), rad(30)), 1.0);
  EXPECT_NEAR(X.p.z, 0.02 + k_table_top_z, 1e-3);  // resting on the table
  EXPECT_FALSE(w.check_grasp());
  // The other cube was not touched.
  EXPECT_LT(norm(w.object_pose(1).p - Vec3(s.objects[1].position)), 1e-6);
}

TEST(World, FinalYawIsPlaceYawTimesInversePickYawTimesObjectYaw) {
  format::Scene s;
  s.objects = {block("cube", 0.45, 0.0, {0.04, 0.04, 0.04}, rad(10))};
  World w = make(s);
  // Pick with a yaw that is not the object's: the object keeps its offset from the cup.
  Pose pick{w.object_pose(0).p, quat_from_yaw(rad(25))};
  Pose place{{0.55, 0.1, 0.02}, quat_from_yaw(rad(60))};
  ASSERT_TRUE(w.put_first_on_second(pick, place));
  EXPECT_LT(yaw_error_deg(yaw_of(w.object_pose(0).q), rad(60 - 25 + 10)), 1.0);
}

std::vector<Pose> poses(const World& w) {
  std::vector<Pose> out;
  for (size_t i = 0; i < w.object_ids().size(); ++i) out.push_back(w.object_pose(static_cast<int>(i)));
  return out;
}

TEST(World, FiveBlockTowerStandsForTwoSecondsAfterTheLastRelease) {
  format::Scene s;
  for (int i = 0; i < 5; ++i) s.objects.push_back(block("b" + std::to_string(i), 0.32 + 0.09 * i, -0.3, {0.04, 0.04, 0.04}, 0.25 * i));
  World w = make(s);
  Pose place{{0.55, 0.25, 0.02}, quat_from_yaw(0.1)};
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(w.put_first_on_second(w.object_pose_yaw(i), place));
  for (int i = 0; i < 5; ++i) {
    Pose X = w.object_pose(i);
    EXPECT_LT(xy_error(X.p, place.p), 0.002) << i;
    EXPECT_NEAR(X.p.z, 0.02 + 0.04 * i + k_table_top_z, 1.5e-3) << i;  // layer i
  }
  auto before = poses(w);
  ASSERT_TRUE(w.simulate_for(2.0));  // every block integrated: no sleeping
  double drift = 0;
  for (int i = 0; i < 5; ++i) drift = std::max(drift, norm(w.object_pose(i).p - before[i].p));
  EXPECT_LE(drift, 0.5e-3);
  EXPECT_GT(w.stats().dynamic_time, 2.0);
}

TEST(World, ABeamBridgesTwoCubes) {
  format::Scene s;
  s.objects = {block("left", 0.50, -0.045), block("right", 0.50, 0.045),
               block("beam", 0.35, -0.3, {0.13, 0.06, 0.06})};
  World w = make(s);
  // Pick the beam at its own pose and place it across, its long axis along y.
  Pose place{{0.50, 0.0, 0.2}, quat_from_yaw(rad(90))};
  ASSERT_TRUE(w.put_first_on_second(w.object_pose_yaw(2), place));
  ASSERT_TRUE(w.simulate_for(2.0));
  Pose beam = w.object_pose(2);
  EXPECT_NEAR(beam.p.z, 0.04 + 0.03 + k_table_top_z, 1.5e-3);  // on the cubes' tops, not between
  EXPECT_LT(xy_error(beam.p, place.p), 0.003);
  EXPECT_GT(rotate(beam.q, {0, 0, 1}).z, std::cos(rad(2)));     // level
  EXPECT_LT(norm(w.object_pose(0).p - Vec3(s.objects[0].position)), 1e-3);
  EXPECT_LT(norm(w.object_pose(1).p - Vec3(s.objects[1].position)), 1e-3);
}

TEST(World, PlacingOntoAnOccupiedSpotLandsOnTop) {
  format::Scene s;
  s.objects = {block("top", 0.40, 0.20), block("bottom", 0.60, -0.10, {0.05, 0.05, 0.05})};
  World w = make(s);
  // The place pose is the bottom block's own pose: z is only a start height.
  ASSERT_TRUE(w.put_first_on_second(w.object_pose_yaw(0), w.object_pose_yaw(1)));
  Pose X = w.object_pose(0);
  EXPECT_LT(xy_error(X.p, w.object_pose(1).p), 0.002);
  EXPECT_NEAR(X.p.z, 0.05 + 0.02 + k_table_top_z, 1.5e-3);
}

// Distance from p to the segment a-b.
double distance_to_segment(Vec3 p, Vec3 a, Vec3 b) {
  Vec3 d = b - a;
  double u = std::clamp(dot(p - a, d) / dot(d, d), 0.0, 1.0);
  return norm(p - (a + u * d));
}

double max_deviation(const World& w, size_t first_frame, Vec3 a, Vec3 b) {
  double dev = 0;
  const auto& f = w.trajectory().frames;
  for (size_t k = first_frame; k < f.size(); ++k) dev = std::max(dev, distance_to_segment(f[k].tool.p, a, b));
  return dev;
}

TEST(World, StraightLineMoveStaysWithin1mmOfTheLine) {
  World w = make({});
  Pose a{{0.30, -0.35, 0.15}, quat_from_yaw(0)}, b{{0.72, 0.40, 0.05}, quat_from_yaw(rad(45))};
  ASSERT_TRUE(w.move_end_effector_to(a));
  size_t first = w.trajectory().frames.size();
  ASSERT_TRUE(w.move_end_effector_to(b, /*straight_line=*/true));
  ASSERT_GT(w.trajectory().frames.size(), first + 10);
  EXPECT_LE(max_deviation(w, first, a.p, b.p), 1e-3);
  EXPECT_LT(norm(w.end_effector_pose().p - b.p), 1e-5);
  EXPECT_LT(deg(quat_angle(w.end_effector_pose().q, b.q)), 0.01);
  // The same move in joint space is not a line: the check above can fail.
  World j = make({});
  ASSERT_TRUE(j.move_end_effector_to(a));
  first = j.trajectory().frames.size();
  ASSERT_TRUE(j.move_end_effector_to(b));
  EXPECT_GT(max_deviation(j, first, a.p, b.p), 5e-3);
}

TEST(World, AnUnreachableTargetIsAnErrorNamingItAndNothingMoves) {
  World w = make({});
  Joints before = w.joints();
  double t = w.time();
  auto st = w.move_end_effector_to({{1.6, 0.0, 0.10}, {}});
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("(1.600, 0.000, 0.100)"), std::string::npos) << st.error().message;
  EXPECT_NE(st.error().message.find("out of reach"), std::string::npos) << st.error().message;
  EXPECT_EQ(w.joints(), before);
  EXPECT_EQ(w.time(), t);
  // Straight-line moves check the whole line before moving.
  auto line = w.move_end_effector_to({{1.6, 0.0, 0.10}, {}}, true);
  ASSERT_FALSE(line);
  EXPECT_EQ(w.joints(), before);
  // put_first_on_second checks both poses first.
  format::Scene s;
  s.objects = {block("cube", 0.4, 0.0)};
  World p = make(s);
  auto r = p.put_first_on_second(p.object_pose_yaw(0), {{1.7, 0.5, 0.02}, {}});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("(1.700, 0.500, 0.340)"), std::string::npos) << r.error().message;
  EXPECT_EQ(p.object_pose(0).p, Vec3(s.objects[0].position));
  EXPECT_EQ(p.time(), 0.0);
}

TEST(World, ThirtyObjectSceneRunsAPickAndPlace) {
  format::Scene s;
  for (int i = 0; i < 30; ++i) {
    double x = 0.30 + 0.07 * (i % 6), y = -0.42 + 0.14 * (i / 6);
    Vec3 size = i % 3 == 0 ? Vec3{0.03, 0.03, 0.03} : Vec3{0.04, 0.04, 0.04};
    s.objects.push_back(block("o" + std::to_string(i), x, y, size, 0.1 * i, i % 5 == 4 ? "cylinder" : "block"));
  }
  s.objects.push_back(block("zone", 0.62, 0.30, {0.12, 0.12, 0.001}, 0, "zone"));
  World w = make(s);
  auto before = poses(w);
  ASSERT_TRUE(w.put_first_on_second(w.object_pose_yaw(1), {{0.335, -0.35, 0.0}, {}}));
  Pose X = w.object_pose(1);
  EXPECT_LT(xy_error(X.p, {0.335, -0.35, 0}), 0.002);
  // Every other object stayed where it was.
  for (size_t i = 0; i < before.size(); ++i) {
    if (i == 1) continue;
    EXPECT_LT(norm(w.object_pose(static_cast<int>(i)).p - before[i].p), 1e-4) << s.objects[i].id;
  }
}

TEST(World, SameSceneAndCodePathGiveBitIdenticalStatesInOneProcess) {
  format::Scene s;
  for (int i = 0; i < 4; ++i) s.objects.push_back(block("b" + std::to_string(i), 0.35 + 0.1 * i, -0.2, {0.04, 0.04, 0.04}, 0.2 * i));
  auto run = [&] {
    World w = make(s);
    for (int i = 1; i < 4; ++i) EXPECT_TRUE(w.put_first_on_second(w.object_pose_yaw(i), w.object_pose_yaw(0)));
    EXPECT_TRUE(w.simulate_for(0.5));
    return w.state_hash();
  };
  std::uint64_t a = run(), b = run();
  EXPECT_EQ(a, b);
  // And a different scene gives a different state (the hash sees the physics).
  s.objects[0].position[1] += 0.001;
  EXPECT_NE(run(), a);
}

std::uint64_t determinism_run() {
  format::Scene s;
  for (int i = 0; i < 3; ++i) s.objects.push_back(block("b" + std::to_string(i), 0.4 + 0.1 * i, 0.1, {0.04, 0.04, 0.04}, 0.3 * i));
  World w = make(s);
  for (int i = 1; i < 3; ++i) EXPECT_TRUE(w.put_first_on_second(w.object_pose_yaw(i), w.object_pose_yaw(0)));
  EXPECT_TRUE(w.simulate_for(0.3));
  return w.state_hash();
}

// Run in a child process (a fresh exec, so a fresh address-space layout) by the test below.
TEST(World, DeterminismChild) {
  const char* out = std::getenv("SKL_DETERMINISM_OUT");
  if (!out) GTEST_SKIP() << "run by SameSceneGivesBitIdenticalStatesInTwoProcesses";
  std::ofstream(out) << determinism_run() << "\n";
}

TEST(World, SameSceneGivesBitIdenticalStatesInTwoProcesses) {
  char exe[4096];
  ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  ASSERT_GT(n, 0);
  exe[n] = 0;
  std::string out = ::testing::TempDir() + "/skl_determinism_" + std::to_string(getpid());
  std::string env = "SKL_DETERMINISM_OUT=" + out;
  char filter[] = "--gtest_filter=World.DeterminismChild";
  char* argv[] = {exe, filter, nullptr};
  char* envp[] = {env.data(), nullptr};
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, exe, nullptr, nullptr, argv, envp), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  std::uint64_t child = 0;
  std::ifstream(out) >> child;
  std::remove(out.c_str());
  EXPECT_EQ(child, determinism_run());
}

TEST(World, TrajectoryIsRecordedAtLeast30HzWithTheGraspState) {
  format::Scene s;
  s.objects = {block("cube", 0.40, 0.0)};
  World w = make(s);
  ASSERT_TRUE(w.put_first_on_second(w.object_pose_yaw(0), {{0.6, 0.1, 0.02}, {}}));
  const auto& f = w.trajectory().frames;
  ASSERT_GT(f.size(), 100u);
  EXPECT_EQ(f.front().t, 0.0);
  bool held = false;
  for (size_t k = 1; k < f.size(); ++k) {
    EXPECT_LE(f[k].t - f[k - 1].t, 1.0 / 30) << k;
    EXPECT_GT(f[k].t, f[k - 1].t);
    if (f[k].held == 0) {
      held = true;
      // While held, the cube follows the cup.
      EXPECT_LT(std::abs(f[k].objects[0].p.z - (f[k].tool.p.z - 0.02)), 1e-3);
    }
  }
  EXPECT_TRUE(held);
  EXPECT_LT(norm(f.back().objects[0].p - w.object_pose(0).p), 1e-4);
  EXPECT_NEAR(f.back().t, w.time(), 1.0 / 30);
  // The final scene carries the final poses.
  format::Scene fin = w.scene();
  EXPECT_NEAR(fin.objects[0].position[0], 0.6, 0.002);
}

TEST(World, SuctionGraspsOnlyRigidObjectsTheCupTouches) {
  format::Scene s;
  s.objects = {block("cube", 0.40, 0.0), block("zone", 0.60, 0.2, {0.12, 0.12, 0.001}, 0, "zone")};
  World w = make(s);
  // Over the table: nothing.
  ASSERT_TRUE(w.move_end_effector_to({{0.5, -0.3, 0.1}, {}}));
  EXPECT_EQ(w.descend_until_contact(), -1);
  EXPECT_FALSE(w.activate_end_effector());
  EXPECT_NE(w.warnings().back().find("the table"), std::string::npos) << w.warnings().back();
  ASSERT_TRUE(w.release_end_effector());
  // Over the zone: touched, not grasped.
  ASSERT_TRUE(w.move_end_effector_to({{0.6, 0.2, 0.1}, {}}));
  EXPECT_EQ(w.descend_until_contact(), 1);
  EXPECT_FALSE(w.activate_end_effector());
  EXPECT_NE(w.warnings().back().find("'zone' (a zone)"), std::string::npos) << w.warnings().back();
  ASSERT_TRUE(w.release_end_effector());
  // In the air: nothing.
  ASSERT_TRUE(w.move_end_effector_to({{0.4, 0.0, 0.2}, {}}));
  EXPECT_FALSE(w.activate_end_effector());
  EXPECT_NE(w.warnings().back().find("touches nothing"), std::string::npos);
  ASSERT_TRUE(w.release_end_effector());
  // pick(): grasps the cube at its top and stays there.
  auto r = w.pick(0);
  ASSERT_TRUE(r);
  EXPECT_TRUE(*r);
  EXPECT_TRUE(w.check_grasp());
  EXPECT_NEAR(w.end_effector_pose().p.z, 0.04 + k_table_top_z, 1e-4);
  // Lift, then let go in the air: it falls and lands on the table.
  ASSERT_TRUE(w.move_end_effector_to({{0.45, -0.1, 0.15}, {}}));
  EXPECT_NEAR(w.object_pose(0).p.z, 0.13, 1e-3);
  ASSERT_TRUE(w.release_end_effector());
  EXPECT_FALSE(w.check_grasp());
  EXPECT_NEAR(w.object_pose(0).p.z, 0.02 + k_table_top_z, 1e-3);
  EXPECT_LT(xy_error(w.object_pose(0).p, {0.45, -0.1, 0}), 0.01);
}

// Issue 14: the arm's contact is simulated. Moving through a standing object knocks it over or
// stops the arm; it never passes through with the object unmoved.
TEST(World, TheArmMovingThroughAnObjectKnocksItOverOrStops) {
  format::Scene s;
  s.objects = {block("tall", 0.50, 0.0, {0.05, 0.05, 0.20})};
  World w = make(s);
  ASSERT_TRUE(w.move_end_effector_to({{0.5, -0.3, 0.08}, {}}));
  EXPECT_TRUE(w.warnings().empty());
  Status st = w.move_end_effector_to({{0.5, 0.3, 0.08}, {}}, true);  // straight through it
  ASSERT_TRUE(w.settle());
  Pose X = w.object_pose(0);
  if (st) {
    EXPECT_GT(norm(X.p - Vec3(s.objects[0].position)), 0.02) << "the arm passed through 'tall'";
  } else {
    EXPECT_NE(st.error().message.find("protective stop"), std::string::npos) << st.error().message;
    EXPECT_NE(st.error().message.find("'tall'"), std::string::npos) << st.error().message;
    EXPECT_LT(w.end_effector_pose().p.y, 0.0) << "the arm went on after its stop";
  }
}

TEST(World, ObjectsRecordedInTheAirSettleBeforeTheRolloutStarts) {
  format::Scene s;
  s.objects = {block("floating", 0.5, 0.0), block("resting", 0.6, 0.1)};
  s.objects[0].position[2] = 0.10;
  World w = make(s);
  EXPECT_NEAR(w.object_pose(0).p.z, 0.02 + k_table_top_z, 1e-3);
  EXPECT_EQ(w.object_pose(1).p, Vec3(s.objects[1].position));
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_EQ(w.trajectory().frames.size(), 1u);
}

TEST(World, BadScenesAreClearErrors) {
  format::Scene s;
  s.objects = {block("x", 0.4, 0.0)};
  s.objects[0].type = "sphere";
  auto w = World::create(s);
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("object 'x': unknown type 'sphere'"), std::string::npos);
  s.objects[0].type = "block";
  s.objects[0].size = {0.04, -1, 0.04};
  EXPECT_FALSE(World::create(s));
  s.objects[0].size = {0.04, 0.04, 0.04};
  s.objects[0].quaternion = {0, 0, 0, 2};
  EXPECT_FALSE(World::create(s));
}

TEST(Perturb, SeededJitterWithinBoundsAndReproducible) {
  format::Scene s;
  for (int i = 0; i < 10; ++i) s.objects.push_back(block("b" + std::to_string(i), 0.3 + 0.04 * i, 0.1, {0.04, 0.04, 0.04}, 0.1));
  s.objects.push_back(block("zone", 0.6, -0.2, {0.1, 0.1, 0.001}, 0, "zone"));
  Perturbation p{5, 10, 0.2};
  format::Scene a = perturb(s, p, 7), b = perturb(s, p, 7), c = perturb(s, p, 8);
  EXPECT_EQ(format::to_json(a), format::to_json(b));
  EXPECT_NE(format::to_json(a), format::to_json(c));
  double max_shift = 0;
  for (size_t i = 0; i < 10; ++i) {
    double shift = xy_error(Vec3(a.objects[i].position), Vec3(s.objects[i].position));
    max_shift = std::max(max_shift, shift);
    EXPECT_LE(shift, 0.005 + 1e-12);
    EXPECT_EQ(a.objects[i].position[2], s.objects[i].position[2]);
    EXPECT_LE(yaw_error_deg(yaw_of(Quat(a.objects[i].quaternion)), 0.1), 10 + 1e-9);
    ASSERT_TRUE(a.objects[i].friction);
    EXPECT_GE(*a.objects[i].friction, k_default_friction * 0.8 - 1e-12);
    EXPECT_LE(*a.objects[i].friction, k_default_friction * 1.2 + 1e-12);
  }
  EXPECT_GT(max_shift, 0.001);  // it does move things
  EXPECT_EQ(a.objects[10].position, s.objects[10].position);  // zones stay
  // The perturbed scene simulates.
  EXPECT_TRUE(World::create(a));
}

}  // namespace
}  // namespace skl::sim
