// Pictures of worlds and rollouts: the arm is drawn, an animation has one frame per tick.
#include "sim/pictures.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>

#include "sim/arm.h"
#include "sim/playback.h"
#include "tests/support/temp_dir.h"

namespace skl::sim {
namespace {

format::SceneObject cube(const std::string& id, const std::string& color, double x, double y) {
  format::SceneObject o;
  o.id = id;
  o.type = "block";
  o.color = color;
  o.size = {0.04, 0.04, 0.04};
  o.position = {x, y, 0.019};
  return o;
}

bool reddish(Rgb c) { return c.r > 150 && c.r > c.g + 60 && c.r > c.b + 60; }

TEST(Pictures, TheRedBlockIsRedWhereItStandsAfterARollout) {
  format::Scene s;
  s.objects = {cube("red", "red", 0.40, -0.20), cube("blue", "blue", 0.55, 0.30)};
  auto w = World::create(s);
  ASSERT_TRUE(w);
  ASSERT_TRUE(w->put_first_on_second(w->object_pose_yaw(0), {{0.65, 0.10, 0.02}, {}}));
  format::Scene end = w->scene();
  Image img = render(frame_with_arm(end, home_joints()), View::top, 640, 480);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 480);
  double px, py;
  ASSERT_TRUE(project(View::top, 640, 480, {0.65, 0.10, 0.039}, px, py));
  EXPECT_TRUE(reddish(img.at(static_cast<int>(px), static_cast<int>(py))));
  // Where it started is table now.
  ASSERT_TRUE(project(View::top, 640, 480, {0.40, -0.20, 0.0}, px, py));
  EXPECT_FALSE(reddish(img.at(static_cast<int>(px), static_cast<int>(py))));
}

TEST(Pictures, TheArmIsDrawn) {
  format::Scene empty;
  Image without = render(frame_of(empty), View::perspective, 320, 240);
  Image with = render(frame_with_arm(empty, home_joints()), View::perspective, 320, 240);
  // The cup above the workspace middle covers its pixel.
  Pose G = forward_kinematics(home_joints());
  double px, py;
  ASSERT_TRUE(project(View::perspective, 320, 240, G.p + Vec3{0, 0, 0.02}, px, py));
  EXPECT_NE(with.at(static_cast<int>(px), static_cast<int>(py)), without.at(static_cast<int>(px), static_cast<int>(py)));
  size_t differing = 0;
  for (size_t i = 0; i < with.rgb.size(); i += 3) differing += with.rgb[i] != without.rgb[i];
  EXPECT_GT(differing, 500u);
}

TEST(Pictures, AnimationHasAFramePerTickOfTheRollout) {
  skl::testing::TempDir dir;
  format::Scene s;
  s.objects = {cube("red", "red", 0.40, -0.20)};
  auto w = World::create(s);
  ASSERT_TRUE(w);
  ASSERT_TRUE(w->put_first_on_second(w->object_pose_yaw(0), {{0.6, 0.2, 0.02}, {}}));
  std::string path = dir.path() + "/rollout.gif";
  AnimationOptions o;
  o.fps = 10;
  o.width = 160;
  o.height = 120;
  ASSERT_TRUE(write_animation(s, w->trajectory(), path, o));
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(bytes.size(), 100u);
  EXPECT_EQ(bytes.substr(0, 6), "GIF89a");
  EXPECT_EQ(static_cast<unsigned char>(bytes[6]) | static_cast<unsigned char>(bytes[7]) << 8, 160);
  // One image descriptor (0x2c after a graphic control extension) per frame.
  size_t frames = 0;
  for (size_t p = bytes.find("\x21\xf9\x04"); p != std::string::npos; p = bytes.find("\x21\xf9\x04", p + 1)) ++frames;
  size_t expected = static_cast<size_t>(w->time() * 10) + 1;
  EXPECT_GE(frames, expected);
  EXPECT_LE(frames, expected + 1);
  // An empty trajectory is an error, not an empty file.
  EXPECT_FALSE(write_animation(s, Trajectory{}, dir.path() + "/none.gif", o));
}

// The browser's playback: the GIF's frames, the shapes the pictures draw, the carried block going
// where the rollout put it, the arm's links where the kinematics put them.
TEST(Pictures, PlaybackHasTheAnimationsFramesAndTheRolloutsPoses) {
  format::Scene s;
  s.objects = {cube("red", "red", 0.40, -0.20), cube("blue", "blue", 0.55, 0.30)};
  s.objects[1].type = "cylinder";
  auto w = World::create(s);
  ASSERT_TRUE(w);
  ASSERT_TRUE(w->put_first_on_second(w->object_pose_yaw(0), {{0.6, 0.2, 0.02}, {}}));
  const Trajectory& traj = w->trajectory();
  format::Json j = playback_json(s, traj, 10, 400);
  EXPECT_EQ(j["format"], "skl-playback");
  const auto& frames = j["frames"];
  std::vector<size_t> picks = resample(traj, 10, 400);
  ASSERT_EQ(frames.size(), picks.size());
  EXPECT_GE(picks.size(), static_cast<size_t>(w->time() * 10) + 1);
  EXPECT_LE(picks.size(), static_cast<size_t>(w->time() * 10) + 2);
  size_t links = arm_capsules(home_joints()).size();
  ASSERT_EQ(j["shapes"].size(), 2 + links);
  EXPECT_EQ(j["shapes"][0]["kind"], "box");
  EXPECT_EQ(j["shapes"][0]["id"], "red");
  EXPECT_EQ(j["shapes"][1]["kind"], "cylinder");
  EXPECT_EQ(j["shapes"][1]["id"], "blue");
  EXPECT_EQ(j["shapes"][2]["kind"], "link");
  // The last frame: the red block where the rollout ended, the cylinder untouched.
  const auto& last = frames.back();
  format::Scene end = w->scene();
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(last["poses"][0][k].get<double>(), end.objects[0].position[static_cast<size_t>(k)], 1e-5);
    EXPECT_NEAR(last["poses"][1][k].get<double>(), s.objects[1].position[static_cast<size_t>(k)], 1e-3);
  }
  EXPECT_NEAR(last["t"].get<double>(), traj.frames.back().t - traj.frames.front().t, 1e-6);
  // Somewhere in between the arm holds the red block, and its last link ends at the cup.
  bool held = false;
  for (size_t n = 0; n < frames.size(); ++n) {
    held = held || frames[n]["held"] == "red";
    auto caps = arm_capsules(traj.frames[picks[n]].joints);
    ASSERT_EQ(frames[n]["links"].size(), caps.size());
    EXPECT_NEAR(frames[n]["links"][caps.size() - 1][3].get<double>(), caps.back().b.x, 1e-5);
  }
  EXPECT_TRUE(held);
  EXPECT_TRUE(playback_json(s, Trajectory{})["frames"].empty());
}

}  // namespace
}  // namespace skl::sim
