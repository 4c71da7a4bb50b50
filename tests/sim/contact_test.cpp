// The contact model's geometry (sim/contact.h): hulls, manifolds on the exact shapes, the skin,
// and the forces of a body at rest.
#include "sim/contact.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace skl::sim {
namespace {

const Shape k_cube{ShapeKind::box, {0.04, 0.04, 0.04}};

TEST(ContactHull, BoxesAndPrismsHaveTheirFacesAndEdges) {
  Hull box = hull_of(k_cube, {});
  EXPECT_EQ(box.vertices.size(), 8u);
  EXPECT_EQ(box.faces.size(), 6u);
  EXPECT_EQ(box.edges.size(), 12u);
  EXPECT_EQ(box.edge_dirs.size(), 3u);
  for (const auto& f : box.faces) EXPECT_EQ(f.loop.size(), 4u);
  Hull cyl = hull_of({ShapeKind::cylinder, {0.04, 0.04, 0.06}}, {});
  EXPECT_EQ(cyl.vertices.size(), 48u);
  EXPECT_EQ(cyl.faces.size(), 26u);
  EXPECT_EQ(cyl.edges.size(), 72u);
  EXPECT_EQ(cyl.edge_dirs.size(), 13u);  // the axis and 12 rim directions (opposite rims are parallel)
  // Every loop runs counter-clockwise seen from outside.
  for (const Hull* h : {&box, &cyl})
    for (const auto& f : h->faces) {
      Vec3 a = h->vertices[f.loop[0]], b = h->vertices[f.loop[1]], c = h->vertices[f.loop[2]];
      EXPECT_GT(dot(cross(b - a, c - b), f.normal), 0);
    }
}

// A cube sunk 1 mm into another, offset along x: the contact points are the corners of the
// overlap of the two faces, so the support reaches the lower cube's edge.
TEST(ContactManifold, ABlockOnABlockIsHeldAtTheCornersOfTheOverlap) {
  Hull lower = hull_of(k_cube, {{0, 0, 0.02}, {}});
  Hull upper = hull_of(k_cube, {{0.015, 0, 0.059}, {}});
  auto pts = manifold(lower, upper);
  ASSERT_EQ(pts.size(), 4u);
  double xmin = 1, xmax = -1;
  for (const auto& p : pts) {
    EXPECT_NEAR(p.depth, 1e-3, 1e-9);
    EXPECT_NEAR(p.n.z, 1, 1e-12);  // from the lower to the upper
    EXPECT_NEAR(std::abs(p.p.y), 0.02, 1e-9);
    xmin = std::min(xmin, p.p.x), xmax = std::max(xmax, p.p.x);
  }
  EXPECT_NEAR(xmin, -0.005, 1e-9);  // the upper cube's edge
  EXPECT_NEAR(xmax, 0.02, 1e-9);    // the lower cube's edge: the full footprint
}

TEST(ContactManifold, ATurnedBaseSupportsAtItsOwnCorners) {
  // 45-degree base under an aligned cube: the overlap is an octagon.
  Hull base = hull_of(k_cube, {{0, 0, 0.02}, quat_from_yaw(k_pi / 4)});
  Hull top = hull_of(k_cube, {{0, 0, 0.0595}, {}});
  auto pts = manifold(base, top);
  EXPECT_EQ(pts.size(), 8u);
  double reach = 0;
  for (const auto& p : pts) reach = std::max(reach, std::hypot(p.p.x, p.p.y));
  EXPECT_NEAR(reach, 0.02 / std::cos(k_pi / 8), 1e-6);
}

TEST(ContactManifold, SeparatedHullsHaveNoPointsAndTheSkinReachesJustBeyond) {
  Hull a = hull_of(k_cube, {{0, 0, 0.02}, {}});
  Hull b = hull_of(k_cube, {{0, 0, 0.0605}, {}});  // 0.5 mm apart
  EXPECT_TRUE(manifold(a, b).empty());
  EXPECT_TRUE(manifold(a, b, 1e-4).empty());
  auto pts = manifold(a, b, 1e-3);
  ASSERT_EQ(pts.size(), 4u);
  for (const auto& p : pts) EXPECT_NEAR(p.depth, 0.5e-3, 1e-9);
}

TEST(ContactManifold, EdgeAgainstEdgeIsOnePoint) {
  // Two cubes turned so that only an edge of each meets the other's, crossed at right angles.
  Quat tilt_x = quat_from_axis_angle({1, 0, 0}, k_pi / 4), tilt_y = quat_from_axis_angle({0, 1, 0}, k_pi / 4);
  double h = 0.02 * std::sqrt(2.0);
  Hull a = hull_of(k_cube, {{0, 0, 0}, tilt_x});
  Hull b = hull_of(k_cube, {{0, 0, 2 * h - 1e-3}, tilt_y});
  auto pts = manifold(a, b);
  ASSERT_EQ(pts.size(), 1u);
  EXPECT_NEAR(pts[0].depth, 1e-3, 1e-6);
  EXPECT_NEAR(pts[0].n.z, 1, 1e-6);
  EXPECT_NEAR(pts[0].p.z, h - 0.5e-3, 1e-6);
}

TEST(ContactManifold, TheTableHoldsEveryVertexBelowIt) {
  Hull tilted = hull_of(k_cube, {{0, 0, 0.0195}, quat_from_axis_angle({0, 1, 0}, 0.01)});
  auto pts = manifold_table(tilted, 0.0);
  EXPECT_GE(pts.size(), 1u);
  EXPECT_LE(pts.size(), 4u);
  for (const auto& p : pts) EXPECT_GT(p.depth, 0);
  EXPECT_TRUE(manifold_table(hull_of(k_cube, {{0, 0, 0.021}, {}}), 0.0).empty());
}

// A cube standing exactly on the table: the skin's springs carry exactly its weight, and no
// friction acts; so it is in equilibrium where it stands.
// A 0.1 kg cube standing exactly on a table at z = 0, the one dynamic body of `model`.
void cube_on_table(ContactModel& model, std::vector<IslandBody>& island) {
  ContactBody b;
  b.shape = k_cube, b.X = {{0.5, 0, 0.02}, {}}, b.mass = 0.1, b.friction = 0.7;
  model.set_bodies({b}, {0});
  island.assign(1, {});
  island[0].p = {0.5, 0, 0.02};
}

TEST(ContactModel, ACubeOnTheTableIsHeldWithItsWeightByTheSkin) {
  ContactModel model(ContactParams{0.0, 0.7});
  std::vector<IslandBody> island;
  cube_on_table(model, island);
  std::vector<std::array<double, 6>> out(1);
  model.forces(0, island, out);
  EXPECT_NEAR(out[0][5], 0.1 * 9.81, 1e-9);  // force z
  EXPECT_NEAR(out[0][3], 0, 1e-12);
  EXPECT_NEAR(out[0][4], 0, 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(out[0][k], 0, 1e-12);  // no torque
  ASSERT_EQ(model.pairs().size(), 1u);
  EXPECT_EQ(model.pairs()[0].a, -1);
}

TEST(ContactModel, FrictionHoldsAStuckPointUntilItsCapThenSlides) {
  // A cube on the table pushed sideways by 1 mm of displacement since it stuck: the stick spring
  // pulls it back, no more than mu times the normal force.
  ContactModel model(ContactParams{0.0, 0.7});
  std::vector<IslandBody> island;
  cube_on_table(model, island);
  std::vector<std::array<double, 6>> out(1);
  model.forces(0, island, out);
  model.after_step(0, island);  // the stick points are where it stands
  island[0].p = {0.5 + 1e-6, 0, 0.02};  // 1 micrometre
  model.forces(0, island, out);
  double small = out[0][3];
  EXPECT_LT(small, 0);
  EXPECT_GT(small, -0.7 * 0.981);
  island[0].p = {0.5 + 1e-2, 0, 0.02};  // 1 cm: beyond what friction holds
  model.forces(0, island, out);
  EXPECT_NEAR(out[0][3], -0.7 * 0.1 * 9.81, 1e-6);
}

}  // namespace
}  // namespace skl::sim
