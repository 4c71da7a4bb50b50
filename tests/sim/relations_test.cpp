#include "sim/relations.h"

#include <gtest/gtest.h>

#include "sim/math.h"

namespace skl::sim {
namespace {

format::SceneObject box(const std::string& id, const std::string& color, std::array<double, 3> size, double x, double y,
                        double z_bottom, double yaw_deg = 0) {
  format::SceneObject o;
  o.id = id;
  o.type = "block";
  o.color = color;
  o.size = size;
  o.position = {x, y, z_bottom + size[2] / 2};
  o.quaternion = quat_from_yaw(rad(yaw_deg)).array();
  return o;
}
format::SceneObject cube(const std::string& id, const std::string& color, double x, double y, double z_bottom = -0.001,
                         double yaw_deg = 0) {
  return box(id, color, {0.04, 0.04, 0.04}, x, y, z_bottom, yaw_deg);
}
format::SceneObject zone(const std::string& id, double x, double y, double side = 0.12) {
  format::SceneObject o;
  o.id = id;
  o.type = "zone";
  o.category = "fixed";
  o.size = {side, side, 0.001};
  o.position = {x, y, -0.0005};
  return o;
}

std::vector<Relation> of_kind(const std::vector<Relation>& rels, const std::string& kind) {
  std::vector<Relation> out;
  for (const auto& r : rels)
    if (r.kind == kind) out.push_back(r);
  return out;
}

TEST(Relations, BlockOnBlock) {
  format::Scene s;
  s.objects = {cube("blue_block_1", "blue", 0.5, 0.0), cube("red_block_1", "red", 0.505, 0.003, 0.039, 30)};
  auto rels = relations_of(s);
  ASSERT_EQ(rels.size(), 1u);
  EXPECT_EQ(rels[0], (Relation{"on", "red_block_1", "blue_block_1", 0}));
  EXPECT_EQ(describe(rels[0], s), "red block on blue block");
}

TEST(Relations, LiftedTwoCentimetresIsNotOn) {
  format::Scene s;
  s.objects = {cube("blue_block_1", "blue", 0.5, 0.0), cube("red_block_1", "red", 0.5, 0.0, 0.039 + 0.02)};
  EXPECT_TRUE(of_kind(relations_of(s), "on").empty());
  // Within the 5 mm tolerance it still rests.
  s.objects[1] = cube("red_block_1", "red", 0.5, 0.0, 0.039 + 0.004);
  EXPECT_EQ(of_kind(relations_of(s), "on").size(), 1u);
}

TEST(Relations, BesideIsNotOnEvenAtTheRightHeight) {
  format::Scene s;
  // The top block's footprint only touches the lower one's edge.
  s.objects = {cube("blue_block_1", "blue", 0.5, 0.0), cube("red_block_1", "red", 0.5, 0.04, 0.039)};
  EXPECT_TRUE(of_kind(relations_of(s), "on").empty());
}

TEST(Relations, BeamBridgesTwoCubes) {
  format::Scene s;
  s.objects = {cube("green_cube_1", "green", 0.5, -0.045), cube("green_cube_2", "green", 0.5, 0.045),
               box("beam_1", "", {0.13, 0.06, 0.06}, 0.5, 0.0, 0.039, 90)};
  auto on = of_kind(relations_of(s), "on");
  ASSERT_EQ(on.size(), 2u);
  EXPECT_EQ(on[0], (Relation{"on", "beam_1", "green_cube_1", 0}));
  EXPECT_EQ(on[1], (Relation{"on", "beam_1", "green_cube_2", 0}));
  EXPECT_EQ(describe(on[0], s), "beam 'beam_1' on green cube 'green_cube_1'");
}

TEST(Relations, InZone) {
  format::Scene s;
  s.objects = {zone("zone_1", 0.4, 0.2), cube("blue_block_1", "blue", 0.42, 0.18),
               cube("red_block_1", "red", 0.42, 0.18, 0.039),            // on the blue block, so in the zone too
               cube("green_block_1", "green", 0.6, -0.2),                // elsewhere
               cube("yellow_block_1", "yellow", 0.4, 0.2, 0.1)};         // above the zone, in the air
  auto rels = relations_of(s);
  auto in = of_kind(rels, "in");
  ASSERT_EQ(in.size(), 2u);
  EXPECT_EQ(in[0], (Relation{"in", "blue_block_1", "zone_1", 0}));
  EXPECT_EQ(in[1], (Relation{"in", "red_block_1", "zone_1", 0}));
  EXPECT_EQ(describe(in[0], s), "blue block in zone 'zone_1'");
  // Order: on before in.
  ASSERT_FALSE(rels.empty());
  EXPECT_EQ(rels[0].kind, "on");
  // Centre outside the zone: not in, even when overlapping its border.
  s.objects[1] = cube("blue_block_1", "blue", 0.47, 0.2);
  s.objects.erase(s.objects.begin() + 2);
  EXPECT_TRUE(of_kind(relations_of(s), "in").empty());
}

TEST(Relations, NextToWithDistance) {
  format::Scene s;
  s.objects = {cube("red_block_1", "red", 0.5, 0.0), cube("green_cube_1", "green", 0.5, 0.052),
               cube("blue_block_1", "blue", 0.5, -0.07)};  // 5 cm gap to red: too far
  auto rels = relations_of(s);
  ASSERT_EQ(rels.size(), 1u);
  EXPECT_EQ(rels[0].kind, "next_to");
  EXPECT_EQ(rels[0].a, "red_block_1");
  EXPECT_EQ(rels[0].b, "green_cube_1");
  EXPECT_NEAR(rels[0].distance, 0.012, 1e-9);
  EXPECT_EQ(describe(rels[0], s), "red block next to green cube (12 mm)");
}

TEST(Relations, NextToMeasuresRotatedFootprints) {
  format::Scene s;
  // Rotated 45°: the corner reaches sqrt(2) * 2 cm = 28.3 mm from the centre, 8.3 mm closer.
  s.objects = {cube("a", "red", 0.5, 0.0), cube("b", "blue", 0.5, 0.02 + 0.0283 + 0.01, -0.001, 45)};
  auto rels = relations_of(s);
  ASSERT_EQ(rels.size(), 1u);
  EXPECT_NEAR(rels[0].distance, 0.01, 2e-4);
  // Different support levels are not side by side.
  s.objects[1].position[2] += 0.04;
  EXPECT_TRUE(relations_of(s).empty());
}

TEST(Relations, CylinderNextToBlockAndOnIt) {
  format::Scene s;
  format::SceneObject c;
  c.id = "cylinder_1";
  c.type = "cylinder";
  c.color = "pink";
  c.size = {0.04, 0.04, 0.04};
  c.position = {0.5, 0.055, 0.019};
  s.objects = {cube("red_block_1", "red", 0.5, 0.0), c};
  auto rels = relations_of(s);
  ASSERT_EQ(rels.size(), 1u);
  EXPECT_EQ(rels[0].kind, "next_to");
  EXPECT_NEAR(rels[0].distance, 0.015, 1e-3);
  EXPECT_EQ(describe(rels[0], s), "red block next to pink cylinder (15 mm)");
  s.objects[1].position = {0.5, 0.0, 0.059};
  rels = relations_of(s);
  ASSERT_EQ(rels.size(), 1u);
  EXPECT_EQ(rels[0], (Relation{"on", "cylinder_1", "red_block_1", 0}));
}

TEST(Relations, LabelsFallBackToIds) {
  format::Scene s;
  s.objects = {cube("blue_block_1", "blue", 0.5, 0.0), cube("blue_block_2", "blue", 0.5, 0.05), cube("x", "", 0.3, 0.3)};
  EXPECT_EQ(object_label(s.objects[0], s), "blue block 'blue_block_1'");
  EXPECT_EQ(object_label(s.objects[2], s), "block 'x'");
  EXPECT_EQ(describe(Relation{"on", "nope", "x", 0}, s), "'nope' on block 'x'");
}

TEST(Relations, TiltedFootprintIsItsShadow) {
  format::SceneObject o = cube("a", "red", 0.5, 0.0);
  o.quaternion = quat_from_axis_angle({1, 0, 0}, rad(45)).array();
  Footprint f = footprint_of(o);
  double ymax = -1, zmax = -1;
  for (const auto& p : f.polygon) ymax = std::max(ymax, p[1]);
  zmax = f.top - o.position[2];
  EXPECT_NEAR(ymax, 0.02 * std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(zmax, 0.02 * std::sqrt(2.0), 1e-9);
  EXPECT_TRUE(footprint_contains(f, 0.5, 0.0));
  EXPECT_FALSE(footprint_contains(f, 0.5, 0.03));
}

}  // namespace
}  // namespace skl::sim
