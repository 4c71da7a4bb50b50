#include "sim/relations.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "sim/math.h"

namespace skl::sim {

namespace {

using P2 = std::array<double, 2>;

constexpr double k_table_z = -0.001;      // table surface in W, m
constexpr double k_on_overlap = 0.001;    // footprints must overlap by more than this for "on", m
constexpr int k_cylinder_segments = 24;   // a cylinder's rim as a polygon

double cross(const P2& o, const P2& a, const P2& b) { return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]); }

// Andrew's monotone chain: the convex hull, counter-clockwise, without collinear points.
std::vector<P2> convex_hull(std::vector<P2> pts) {
  std::sort(pts.begin(), pts.end());
  if (pts.size() < 3) return pts;
  std::vector<P2> h(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], pts[i]) <= 1e-15) --k;
    h[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], pts[i - 1]) <= 1e-15) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

// Smallest overlap of the two polygons' projections over the edge normals of both (negative:
// separated along some axis by that much).
double min_projection_overlap(const Footprint& a, const Footprint& b) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto* poly : {&a.polygon, &b.polygon}) {
    size_t n = poly->size();
    for (size_t i = 0; i < n; ++i) {
      const P2& p = (*poly)[i];
      const P2& q = (*poly)[(i + 1) % n];
      double nx = -(q[1] - p[1]), ny = q[0] - p[0];
      double len = std::hypot(nx, ny);
      if (len == 0) continue;
      nx /= len;
      ny /= len;
      auto project = [&](const std::vector<P2>& poly2, double& lo, double& hi) {
        lo = std::numeric_limits<double>::infinity();
        hi = -lo;
        for (const auto& v : poly2) {
          double d = v[0] * nx + v[1] * ny;
          lo = std::min(lo, d);
          hi = std::max(hi, d);
        }
      };
      double alo, ahi, blo, bhi;
      project(a.polygon, alo, ahi);
      project(b.polygon, blo, bhi);
      best = std::min(best, std::min(ahi, bhi) - std::max(alo, blo));
    }
  }
  return best;
}

double point_segment_distance(const P2& p, const P2& a, const P2& b) {
  double dx = b[0] - a[0], dy = b[1] - a[1];
  double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

bool is_zone(const format::SceneObject& o) { return o.type == "zone"; }

std::string noun_of(const format::SceneObject& o) {
  if (o.type != "block") return o.type;
  std::stringstream ss(o.id);
  std::string part;
  while (std::getline(ss, part, '_'))
    if (part == "cube" || part == "beam") return part;
  return "block";
}

std::string base_label(const format::SceneObject& o) {
  return o.color.empty() ? noun_of(o) : o.color + " " + noun_of(o);
}

const format::SceneObject* find_object(const format::Scene& scene, const std::string& id) {
  for (const auto& o : scene.objects)
    if (o.id == id) return &o;
  return nullptr;
}

}  // namespace

Footprint footprint_of(const format::SceneObject& o) {
  Quat q = normalized(Quat(o.quaternion));
  Vec3 p(o.position);
  std::vector<Vec3> pts;
  if (o.type == "cylinder") {
    double rx = o.size[0] / 2, ry = o.size[1] / 2, hz = o.size[2] / 2;
    for (int i = 0; i < k_cylinder_segments; ++i) {
      double a = 2 * k_pi * i / k_cylinder_segments;
      for (double z : {-hz, hz}) pts.push_back(p + rotate(q, {rx * std::cos(a), ry * std::sin(a), z}));
    }
  } else {
    double hx = o.size[0] / 2, hy = o.size[1] / 2, hz = o.size[2] / 2;
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0})
        for (double sz : {-1.0, 1.0}) pts.push_back(p + rotate(q, {sx * hx, sy * hy, sz * hz}));
  }
  Footprint f;
  f.bottom = std::numeric_limits<double>::infinity();
  f.top = -f.bottom;
  std::vector<P2> xy;
  for (const auto& v : pts) {
    f.bottom = std::min(f.bottom, v.z);
    f.top = std::max(f.top, v.z);
    xy.push_back({v.x, v.y});
  }
  f.polygon = convex_hull(std::move(xy));
  return f;
}

bool footprints_overlap(const Footprint& a, const Footprint& b, double depth) {
  return min_projection_overlap(a, b) > depth;
}

double footprint_gap(const Footprint& a, const Footprint& b) {
  if (min_projection_overlap(a, b) >= 0) return 0;  // no separating axis: they touch or overlap
  double best = std::numeric_limits<double>::infinity();
  for (int pass = 0; pass < 2; ++pass) {
    const auto& from = pass == 0 ? a.polygon : b.polygon;
    const auto& to = pass == 0 ? b.polygon : a.polygon;
    for (const auto& v : from)
      for (size_t i = 0; i < to.size(); ++i) best = std::min(best, point_segment_distance(v, to[i], to[(i + 1) % to.size()]));
  }
  return best;
}

bool footprint_contains(const Footprint& f, double x, double y) {
  size_t n = f.polygon.size();
  if (n < 3) return false;
  for (size_t i = 0; i < n; ++i)
    if (cross(f.polygon[i], f.polygon[(i + 1) % n], {x, y}) < -1e-12) return false;
  return true;
}

std::vector<Relation> relations_of(const format::Scene& scene) {
  const auto& objs = scene.objects;
  size_t n = objs.size();
  std::vector<Footprint> fp;
  fp.reserve(n);
  for (const auto& o : objs) fp.push_back(footprint_of(o));

  // on[i][j]: object i rests on object j.
  std::vector<std::vector<char>> on(n, std::vector<char>(n, 0));
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j) {
      if (i == j || is_zone(objs[i]) || is_zone(objs[j])) continue;
      on[i][j] = std::abs(fp[i].bottom - fp[j].top) <= k_rest_tolerance && objs[i].position[2] > objs[j].position[2] &&
                 footprints_overlap(fp[i], fp[j], k_on_overlap);
    }

  // in[i][z]: object i is in zone z. Lower objects first, so a stack is in a zone when its base is.
  std::vector<size_t> by_height(n);
  for (size_t i = 0; i < n; ++i) by_height[i] = i;
  std::stable_sort(by_height.begin(), by_height.end(), [&](size_t x, size_t y) { return fp[x].bottom < fp[y].bottom; });
  std::vector<std::vector<char>> in(n, std::vector<char>(n, 0));
  for (size_t z = 0; z < n; ++z) {
    if (!is_zone(objs[z])) continue;
    double support = std::max(k_table_z, fp[z].top) + k_rest_tolerance;
    for (size_t i : by_height) {
      if (is_zone(objs[i]) || !footprint_contains(fp[z], objs[i].position[0], objs[i].position[1])) continue;
      bool resting = fp[i].bottom <= support;
      for (size_t c = 0; c < n && !resting; ++c) resting = on[i][c] && in[c][z];
      in[i][z] = resting;
    }
  }

  std::vector<Relation> rels;
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j)
      if (on[i][j]) rels.push_back({"on", objs[i].id, objs[j].id, 0});
  for (size_t i = 0; i < n; ++i)
    for (size_t z = 0; z < n; ++z)
      if (in[i][z]) rels.push_back({"in", objs[i].id, objs[z].id, 0});
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      if (is_zone(objs[i]) || is_zone(objs[j]) || on[i][j] || on[j][i]) continue;
      if (std::abs(fp[i].bottom - fp[j].bottom) > k_rest_tolerance) continue;
      double gap = footprint_gap(fp[i], fp[j]);
      if (gap <= k_next_to_gap) rels.push_back({"next_to", objs[i].id, objs[j].id, gap});
    }
  return rels;
}

std::string object_label(const format::SceneObject& o, const format::Scene& scene) {
  std::string base = base_label(o);
  bool shared = false;
  for (const auto& other : scene.objects)
    if (&other != &o && other.id != o.id && base_label(other) == base) shared = true;
  if (o.color.empty() || shared) return base + " '" + o.id + "'";
  return base;
}

std::string describe(const Relation& r, const format::Scene& scene) {
  auto label = [&](const std::string& id) {
    const auto* o = find_object(scene, id);
    return o ? object_label(*o, scene) : "'" + id + "'";
  };
  std::string a = label(r.a), b = label(r.b);
  if (r.kind == "on") return a + " on " + b;
  if (r.kind == "in") return a + " in " + b;
  if (r.kind == "next_to") return a + " next to " + b + " (" + std::to_string(std::llround(r.distance * 1000)) + " mm)";
  return a + " " + r.kind + " " + b;
}

}  // namespace skl::sim
