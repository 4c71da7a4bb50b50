// Exact convex geometry of scene objects for the kinematic side of the simulator: where a
// descending suction cup or a lowered held object first touches something, whether two objects
// overlap, and axis-aligned bounding boxes. Boxes are exact; a cylinder is a 24-sided prism
// (within 0.9% of its radius). Plain data, no Simbody.
#pragma once

#include <optional>
#include <vector>

#include "sim/math.h"

namespace skl::sim {

enum class ShapeKind { box, cylinder };

struct Shape {
  ShapeKind kind = ShapeKind::box;
  Vec3 size;  // full extents in the body frame; a cylinder's diameter is size.x, height size.z
};

struct Aabb {
  Vec3 lo, hi;
};

// A convex polytope in W: vertices, face normals and edge directions (up to sign).
struct Polytope {
  std::vector<Vec3> vertices, normals, edges;
  std::vector<double> offsets;  // face i: dot(normals[i], x) <= offsets[i] inside (outward normals)
  std::vector<Vec3> all_normals;  // with both signs where the shape has opposite faces
};

Polytope polytope_of(const Shape& shape, const Pose& X_WB);
Aabb aabb_of(const Polytope& p);
bool overlaps(const Aabb& a, const Aabb& b, double margin = 0);

// Distance t >= 0 that `moving` can travel along -z before touching `fixed`, or nullopt when it
// never touches (no overlap of their footprints). Negative when they already overlap vertically
// in an interpenetrating way (t is then the amount to move *up* as a negative number).
std::optional<double> drop_distance(const Polytope& moving, const Polytope& fixed);

// Penetration depth of two polytopes (the smallest overlap over all separating-axis candidates),
// or a value <= 0 when they are separated (minus the gap along the best axis).
double penetration(const Polytope& a, const Polytope& b);

// First hit of the ray p + s*d (s >= 0, d unit) with the polytope: s, or nullopt.
std::optional<double> ray_hit(const Polytope& p, Vec3 origin, Vec3 dir);

// Distance from a point to the polytope (0 inside).
double point_distance(const Polytope& p, Vec3 point);

}  // namespace skl::sim
