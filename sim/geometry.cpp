#include "sim/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace skl::sim {

namespace {
constexpr int k_cylinder_sides = 24;
constexpr double k_inf = std::numeric_limits<double>::infinity();

void project(const Polytope& p, Vec3 n, double& lo, double& hi) {
  lo = k_inf, hi = -k_inf;
  for (const Vec3& v : p.vertices) {
    double s = dot(v, n);
    lo = std::min(lo, s), hi = std::max(hi, s);
  }
}

// Candidate separating axes of two convex polytopes: face normals of both and the cross products
// of their edge directions.
template <class F>
void for_each_axis(const Polytope& a, const Polytope& b, F&& f) {
  for (const Vec3& n : a.normals) f(n);
  for (const Vec3& n : b.normals) f(n);
  for (const Vec3& ea : a.edges)
    for (const Vec3& eb : b.edges) {
      Vec3 n = cross(ea, eb);
      double len = norm(n);
      if (len > 1e-9) f(n / len);
    }
}
}  // namespace

Polytope polytope_of(const Shape& shape, const Pose& X_WB) {
  Polytope p;
  Vec3 h = 0.5 * shape.size;
  auto add_face = [&](Vec3 n_B, double offset_B) {
    Vec3 n = rotate(X_WB.q, n_B);
    p.all_normals.push_back(n);
    p.offsets.push_back(offset_B + dot(n, X_WB.p));
  };
  if (shape.kind == ShapeKind::box) {
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        for (int sz : {-1, 1}) p.vertices.push_back(X_WB * Vec3{sx * h.x, sy * h.y, sz * h.z});
    for (int i = 0; i < 3; ++i) {
      Vec3 e{i == 0 ? 1.0 : 0.0, i == 1 ? 1.0 : 0.0, i == 2 ? 1.0 : 0.0};
      p.normals.push_back(rotate(X_WB.q, e));
      p.edges.push_back(rotate(X_WB.q, e));
      add_face(e, h[i]);
      add_face(-e, h[i]);
    }
    return p;
  }
  // A prism circumscribing the cylinder would overstate it; the inscribed one understates it by
  // 1 - cos(pi/24) = 0.86%. Use the mean radius so the error is split either way.
  double r = 0.5 * shape.size.x / std::cos(k_pi / k_cylinder_sides / 2);
  r = 0.5 * (r + 0.5 * shape.size.x);
  for (int k = 0; k < k_cylinder_sides; ++k) {
    double a = 2 * k_pi * k / k_cylinder_sides;
    for (int sz : {-1, 1}) p.vertices.push_back(X_WB * Vec3{r * std::cos(a), r * std::sin(a), sz * h.z});
  }
  Vec3 z{0, 0, 1};
  p.normals.push_back(rotate(X_WB.q, z));
  p.edges.push_back(rotate(X_WB.q, z));
  add_face(z, h.z);
  add_face(-z, h.z);
  double apothem = r * std::cos(k_pi / k_cylinder_sides);
  for (int k = 0; k < k_cylinder_sides; ++k) {
    double a = 2 * k_pi * (k + 0.5) / k_cylinder_sides;  // normal of the side between vertex k and k+1
    Vec3 n{std::cos(a), std::sin(a), 0};
    add_face(n, apothem);
    if (k < k_cylinder_sides / 2) {
      p.normals.push_back(rotate(X_WB.q, n));
      p.edges.push_back(rotate(X_WB.q, Vec3{-std::sin(a), std::cos(a), 0}));  // rim edge direction
    }
  }
  return p;
}

Aabb aabb_of(const Polytope& p) {
  Aabb b{{k_inf, k_inf, k_inf}, {-k_inf, -k_inf, -k_inf}};
  for (const Vec3& v : p.vertices)
    for (int i = 0; i < 3; ++i) b.lo[i] = std::min(b.lo[i], v[i]), b.hi[i] = std::max(b.hi[i], v[i]);
  return b;
}

bool overlaps(const Aabb& a, const Aabb& b, double margin) {
  for (int i = 0; i < 3; ++i)
    if (a.lo[i] > b.hi[i] + margin || b.lo[i] > a.hi[i] + margin) return false;
  return true;
}

std::optional<double> drop_distance(const Polytope& moving, const Polytope& fixed) {
  // Moving down by t shifts every projection on axis n by -t*n.z. On each axis the overlapping t
  // form an interval; the first touch is the largest lower end over all axes (exact for convex
  // polytopes, as the candidate axes are complete).
  double t_lo = -k_inf, t_hi = k_inf;
  bool never = false;
  for_each_axis(moving, fixed, [&](Vec3 n) {
    if (never) return;
    double alo, ahi, blo, bhi;
    project(moving, n, alo, ahi);
    project(fixed, n, blo, bhi);
    if (std::abs(n.z) < 1e-12) {
      if (alo >= bhi - 1e-12 || blo >= ahi - 1e-12) never = true;
      return;
    }
    // Overlap: alo - t n.z < bhi and ahi - t n.z > blo.
    double t1 = (alo - bhi) / n.z, t2 = (ahi - blo) / n.z;
    if (t1 > t2) std::swap(t1, t2);
    t_lo = std::max(t_lo, t1), t_hi = std::min(t_hi, t2);
  });
  if (never || t_lo >= t_hi) return std::nullopt;
  if (t_hi <= 0) return std::nullopt;  // the overlap interval lies behind (fixed is above moving)
  return t_lo;
}

double penetration(const Polytope& a, const Polytope& b) {
  double best = k_inf;
  for_each_axis(a, b, [&](Vec3 n) {
    double alo, ahi, blo, bhi;
    project(a, n, alo, ahi);
    project(b, n, blo, bhi);
    best = std::min(best, std::min(ahi - blo, bhi - alo));
  });
  return best;
}

std::optional<double> ray_hit(const Polytope& p, Vec3 origin, Vec3 dir) {
  // Clip the ray against every face plane (Cyrus-Beck).
  double s_in = 0, s_out = k_inf;
  for (size_t i = 0; i < p.all_normals.size(); ++i) {
    double denom = dot(p.all_normals[i], dir), dist = p.offsets[i] - dot(p.all_normals[i], origin);
    if (std::abs(denom) < 1e-15) {
      if (dist < 0) return std::nullopt;
      continue;
    }
    double s = dist / denom;
    if (denom < 0) s_in = std::max(s_in, s);
    else s_out = std::min(s_out, s);
    if (s_in > s_out) return std::nullopt;
  }
  return s_in;
}

double point_distance(const Polytope& p, Vec3 point) {
  // Exact for boxes (the faces are the slabs); for prisms the max over face planes is a lower
  // bound that is exact near faces, which is what collision warnings need.
  double d = -k_inf;
  for (size_t i = 0; i < p.all_normals.size(); ++i) d = std::max(d, dot(p.all_normals[i], point) - p.offsets[i]);
  if (d <= 0) return 0;
  // Outside: for a box, the distance to the box is the norm of the per-slab excesses.
  double s = 0;
  int n = 0;
  for (size_t i = 0; i < p.all_normals.size(); ++i) {
    double e = dot(p.all_normals[i], point) - p.offsets[i];
    if (e > 0) s += e * e, ++n;
  }
  return p.all_normals.size() == 6 ? std::sqrt(s) : d;
}

}  // namespace skl::sim
