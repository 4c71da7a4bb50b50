#include "sim/contact.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace skl::sim {

namespace {

constexpr double k_inf = std::numeric_limits<double>::infinity();
// A face of the other hull is taken as the reference only when it is this much better than the
// first hull's: the choice must not flip between steps of a resting contact (its stick points
// would be lost).
constexpr double k_face_hysteresis = 1e-5;  // m
constexpr double k_edge_hysteresis = 1e-5;  // m

// Sorts a face's vertex indices counter-clockwise around its outward normal.
std::vector<int> loop_of(const std::vector<Vec3>& vs, std::vector<int> idx, Vec3 n) {
  Vec3 c{};
  for (int i : idx) c += vs[i];
  c = c / static_cast<double>(idx.size());
  Vec3 u = normalized(vs[idx[0]] - c), v = cross(n, u);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return std::atan2(dot(vs[a] - c, v), dot(vs[a] - c, u)) < std::atan2(dot(vs[b] - c, v), dot(vs[b] - c, u));
  });
  return idx;
}

// Faces from outward normals and offsets (body frame), edges from the loops.
Hull finish(std::vector<Vec3> vs, const std::vector<std::pair<Vec3, double>>& planes) {
  Hull h;
  h.vertices = std::move(vs);
  for (const auto& [n, off] : planes) {
    std::vector<int> on;
    for (int i = 0; i < static_cast<int>(h.vertices.size()); ++i)
      if (std::abs(dot(n, h.vertices[i]) - off) < 1e-9 + 1e-9 * std::abs(off)) on.push_back(i);
    if (on.size() < 3) continue;
    h.faces.push_back({n, off, loop_of(h.vertices, on, n)});
  }
  for (const Hull::Face& f : h.faces)
    for (size_t k = 0; k < f.loop.size(); ++k) {
      int a = f.loop[k], b = f.loop[(k + 1) % f.loop.size()];
      if (a > b) continue;  // each edge once (its other face lists it b -> a)
      Vec3 d = normalized(h.vertices[b] - h.vertices[a]);
      int dir = -1;
      for (size_t j = 0; j < h.edge_dirs.size() && dir < 0; ++j)
        if (std::abs(std::abs(dot(d, h.edge_dirs[j])) - 1) < 1e-9) dir = static_cast<int>(j);
      if (dir < 0) dir = static_cast<int>(h.edge_dirs.size()), h.edge_dirs.push_back(d);
      h.edges.push_back({a, b, dir});
    }
  return h;
}

Hull local_prism(double r_mean, double half_h, int sides) {
  // r_mean: the mean of the inscribed and circumscribed radii; vertices lie on the circumscribed.
  double r = r_mean / (0.5 * (1 + std::cos(k_pi / sides)));
  std::vector<Vec3> vs;
  for (int k = 0; k < sides; ++k) {
    double a = 2 * k_pi * k / sides;
    for (int sz : {-1, 1}) vs.push_back({r * std::cos(a), r * std::sin(a), sz * half_h});
  }
  std::vector<std::pair<Vec3, double>> planes{{{0, 0, 1}, half_h}, {{0, 0, -1}, half_h}};
  double apothem = r * std::cos(k_pi / sides);
  for (int k = 0; k < sides; ++k) {
    double a = 2 * k_pi * (k + 0.5) / sides;
    planes.push_back({{std::cos(a), std::sin(a), 0}, apothem});
  }
  return finish(std::move(vs), planes);
}

Hull local_hull(const Shape& s, int sides) {
  Vec3 h = 0.5 * s.size;
  if (s.kind == ShapeKind::cylinder) return local_prism(h.x, h.z, sides);
  std::vector<Vec3> vs;
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      for (int sz : {-1, 1}) vs.push_back({sx * h.x, sy * h.y, sz * h.z});
  return finish(std::move(vs), {{{1, 0, 0}, h.x}, {{-1, 0, 0}, h.x}, {{0, 1, 0}, h.y},
                                {{0, -1, 0}, h.y}, {{0, 0, 1}, h.z}, {{0, 0, -1}, h.z}});
}

// `out` = `local` placed at X; reuses out's storage (hulls are rebuilt at every step).
void transform_into(const Hull& local, const Pose& X, Hull& out) {
  out.vertices.resize(local.vertices.size());
  for (size_t i = 0; i < local.vertices.size(); ++i) out.vertices[i] = X * local.vertices[i];
  out.faces.resize(local.faces.size());
  for (size_t i = 0; i < local.faces.size(); ++i) {
    Hull::Face& f = out.faces[i];
    f.normal = rotate(X.q, local.faces[i].normal);
    f.offset = local.faces[i].offset + dot(f.normal, X.p);
    f.loop = local.faces[i].loop;
  }
  out.edges = local.edges;
  out.edge_dirs.resize(local.edge_dirs.size());
  for (size_t i = 0; i < local.edge_dirs.size(); ++i) out.edge_dirs[i] = rotate(X.q, local.edge_dirs[i]);
  out.centre = X.p;
}

Hull transformed(const Hull& local, const Pose& X) {
  Hull h;
  transform_into(local, X, h);
  return h;
}

// The quaternion taking z to d.
Quat quat_z_to(Vec3 d) {
  Vec3 z{0, 0, 1};
  double c = dot(z, d);
  if (c < -1 + 1e-12) return {1, 0, 0, 0};
  Vec3 ax = cross(z, d);
  return normalized(Quat{ax.x, ax.y, ax.z, 1 + c});
}

// Greatest separation of b from a along a's face normals: max over faces of
// (min over b's vertices of dot(n, v)) - offset. Negative: they overlap along every one.
double face_separation(const Hull& a, const Hull& b, int& best) {
  double sep = -k_inf;
  best = -1;
  for (size_t f = 0; f < a.faces.size(); ++f) {
    const Hull::Face& face = a.faces[f];
    double lo = k_inf;
    for (const Vec3& v : b.vertices) lo = std::min(lo, dot(face.normal, v));
    double s = lo - face.offset;
    if (s > sep) sep = s, best = static_cast<int>(f);
  }
  return sep;
}

double edge_separation(const Hull& a, const Hull& b, Vec3& axis, int& da, int& db) {
  double sep = -k_inf;
  for (size_t i = 0; i < a.edge_dirs.size(); ++i)
    for (size_t j = 0; j < b.edge_dirs.size(); ++j) {
      Vec3 n = cross(a.edge_dirs[i], b.edge_dirs[j]);
      double len = norm(n);
      if (len < 1e-6) continue;
      n = n / len;
      if (dot(n, b.centre - a.centre) < 0) n = -n;
      double ahi = -k_inf, blo = k_inf;
      for (const Vec3& v : a.vertices) ahi = std::max(ahi, dot(n, v));
      for (const Vec3& v : b.vertices) blo = std::min(blo, dot(n, v));
      double s = blo - ahi;
      if (s > sep) sep = s, axis = n, da = static_cast<int>(i), db = static_cast<int>(j);
    }
  return sep;
}

// Labels for clipped points: an incident vertex, an incident edge cut by a side plane, or a
// corner of the reference face (two side planes).
std::uint32_t label(std::uint32_t kind, std::uint32_t a, std::uint32_t b) { return kind << 20 | (a & 1023) << 10 | (b & 1023); }

struct Clipped {
  Vec3 p;
  std::uint32_t point;  // label
  std::uint32_t seg;    // what the segment from this point to the next lies on: kind 0 incident edge k, 1 plane m
};

std::vector<ContactPoint> face_contact(const Hull& ref, int rf, const Hull& inc, bool ref_is_a, double skin) {
  const Hull::Face& F = ref.faces[rf];
  Vec3 n = F.normal;
  int inc_face = 0;
  double most = k_inf;
  for (size_t f = 0; f < inc.faces.size(); ++f) {
    double d = dot(inc.faces[f].normal, n);
    if (d < most) most = d, inc_face = static_cast<int>(f);
  }
  const auto& loop = inc.faces[inc_face].loop;
  std::vector<Clipped> poly;
  for (size_t k = 0; k < loop.size(); ++k)
    poly.push_back({inc.vertices[loop[k]], label(0, static_cast<std::uint32_t>(loop[k]), 0), static_cast<std::uint32_t>(k)});
  for (size_t m = 0; m < F.loop.size() && !poly.empty(); ++m) {
    Vec3 v0 = ref.vertices[F.loop[m]], v1 = ref.vertices[F.loop[(m + 1) % F.loop.size()]];
    Vec3 side = normalized(cross(v1 - v0, n));  // outward of the face's edge m
    double off = dot(side, v0);
    std::vector<Clipped> out;
    for (size_t k = 0; k < poly.size(); ++k) {
      const Clipped& P = poly[k];
      const Clipped& Q = poly[(k + 1) % poly.size()];
      double dp = dot(side, P.p) - off, dq = dot(side, Q.p) - off;
      if (dp <= 0) out.push_back(P);
      if ((dp <= 0) != (dq <= 0)) {
        double s = dp / (dp - dq);
        std::uint32_t kind = (P.seg >> 20) == 0 ? 1 : 2;
        std::uint32_t lab = kind == 1 ? label(1, P.seg & 1023, static_cast<std::uint32_t>(m))
                                      : label(2, std::min<std::uint32_t>(P.seg & 1023, static_cast<std::uint32_t>(m)),
                                              std::max<std::uint32_t>(P.seg & 1023, static_cast<std::uint32_t>(m)));
        // Entering: the new point continues P's segment; leaving: the segment runs along plane m.
        if (dp <= 0) out.push_back({P.p + s * (Q.p - P.p), lab, label(1, 0, static_cast<std::uint32_t>(m))});
        else out.push_back({P.p + s * (Q.p - P.p), lab, P.seg});
      }
    }
    poly.swap(out);
  }
  std::vector<ContactPoint> pts;
  for (const Clipped& c : poly) {
    double depth = F.offset - dot(n, c.p) + skin;
    if (depth <= 0) continue;
    std::uint64_t feature = static_cast<std::uint64_t>(ref_is_a ? 1 : 2) << 60 | static_cast<std::uint64_t>(rf & 255) << 48 |
                            static_cast<std::uint64_t>(inc_face & 255) << 40 | c.point;
    pts.push_back({c.p + 0.5 * (depth - skin) * n, ref_is_a ? n : -n, depth, feature});
  }
  return pts;
}

// Closest points of segments p1-q1 and p2-q2.
void closest_points(Vec3 p1, Vec3 q1, Vec3 p2, Vec3 q2, Vec3& c1, Vec3& c2) {
  Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r), c = dot(d1, r), b = dot(d1, d2);
  double denom = a * e - b * b, s = 0, t = 0;
  if (denom > 1e-18) s = std::clamp((b * f - c * e) / denom, 0.0, 1.0);
  t = e > 1e-18 ? (b * s + f) / e : 0;
  if (t < 0) t = 0, s = a > 1e-18 ? std::clamp(-c / a, 0.0, 1.0) : 0;
  else if (t > 1) t = 1, s = a > 1e-18 ? std::clamp((b - c) / a, 0.0, 1.0) : 0;
  c1 = p1 + s * d1, c2 = p2 + t * d2;
}

}  // namespace

Hull hull_of(const Shape& shape, const Pose& X_WB, int sides) { return transformed(local_hull(shape, sides), X_WB); }

Pose capsule_pose(Vec3 a, Vec3 b) {
  Vec3 d = b - a;
  double len = norm(d);
  return Pose{0.5 * (a + b), quat_z_to(len > 1e-12 ? d / len : Vec3{0, 0, 1})};
}

Hull hull_of_capsule(Vec3 a, Vec3 b, double r) {
  return transformed(local_prism(r, 0.5 * norm(b - a) + r, 12), capsule_pose(a, b));
}

std::vector<ContactPoint> manifold(const Hull& a, const Hull& b, double skin) {
  int fa = -1, fb = -1;
  double sa = face_separation(a, b, fa);
  if (sa > skin) return {};
  double sb = face_separation(b, a, fb);
  if (sb > skin) return {};
  Vec3 axis;
  int da = -1, db = -1;
  double se = edge_separation(a, b, axis, da, db);
  if (se > skin) return {};
  double face_best = std::max(sa, sb);
  if (se > face_best + k_edge_hysteresis && da >= 0) {
    // Edge against edge: the supporting edges along the axis, one point between them.
    int ea = -1, eb = -1;
    double best_a = -k_inf, best_b = k_inf;
    for (size_t k = 0; k < a.edges.size(); ++k) {
      if (a.edges[k].dir != da) continue;
      double s = dot(axis, a.vertices[a.edges[k].a] + a.vertices[a.edges[k].b]);
      if (s > best_a) best_a = s, ea = static_cast<int>(k);
    }
    for (size_t k = 0; k < b.edges.size(); ++k) {
      if (b.edges[k].dir != db) continue;
      double s = dot(axis, b.vertices[b.edges[k].a] + b.vertices[b.edges[k].b]);
      if (s < best_b) best_b = s, eb = static_cast<int>(k);
    }
    if (ea >= 0 && eb >= 0) {
      Vec3 ca, cb;
      closest_points(a.vertices[a.edges[ea].a], a.vertices[a.edges[ea].b], b.vertices[b.edges[eb].a],
                     b.vertices[b.edges[eb].b], ca, cb);
      std::uint64_t feature = std::uint64_t{3} << 60 | static_cast<std::uint64_t>(ea) << 20 | static_cast<std::uint64_t>(eb);
      return {{0.5 * (ca + cb), axis, skin - se, feature}};
    }
  }
  if (sb > sa + k_face_hysteresis) return face_contact(b, fb, a, false, skin);
  return face_contact(a, fa, b, true, skin);
}

std::vector<ContactPoint> manifold_table(const Hull& b, double z0, double skin) {
  std::vector<ContactPoint> pts;
  for (size_t i = 0; i < b.vertices.size(); ++i) {
    double depth = z0 - b.vertices[i].z + skin;
    if (depth > 0) pts.push_back({b.vertices[i] + Vec3{0, 0, 0.5 * (depth - skin)}, {0, 0, 1}, depth, i});
  }
  return pts;
}

double combined_friction(double a, double b) { return a + b > 0 ? 2 * a * b / (a + b) : 0; }

void ContactModel::set_bodies(std::vector<ContactBody> bodies, std::vector<int> dynamic) {
  m_bodies = std::move(bodies);
  m_dynamic = std::move(dynamic);
  m_local.clear();
  m_capsule_size.assign(m_bodies.size(), {-1, -1});
  for (const ContactBody& b : m_bodies) {
    if (b.capsule) m_local.emplace_back();
    else m_local.push_back(local_hull(b.shape, 24));
  }
  m_force.assign(m_bodies.size(), {});
  m_torque.assign(m_bodies.size(), {});
}

void ContactModel::compute() {
  const int n = static_cast<int>(m_bodies.size());
  m_hulls.resize(n);
  m_boxes.resize(n);
  m_built.assign(n, false);
  for (int i = 0; i < n; ++i) {
    const ContactBody& b = m_bodies[i];
    if (!b.active) continue;
    Aabb& box = m_boxes[i];
    if (b.capsule) {
      // A link's box from its segment; its hull is built only when something is near it.
      for (int k = 0; k < 3; ++k) box.lo[k] = std::min(b.a[k], b.b[k]) - 1.01 * b.r, box.hi[k] = std::max(b.a[k], b.b[k]) + 1.01 * b.r;
      continue;
    }
    transform_into(m_local[i], b.X, m_hulls[i]);
    m_built[i] = true;
    box = {{k_inf, k_inf, k_inf}, {-k_inf, -k_inf, -k_inf}};
    for (const Vec3& v : m_hulls[i].vertices)
      for (int k = 0; k < 3; ++k) box.lo[k] = std::min(box.lo[k], v[k]), box.hi[k] = std::max(box.hi[k], v[k]);
  }
  auto hull = [&](int i) -> const Hull& {
    if (!m_built[i]) {
      const ContactBody& b = m_bodies[i];
      double len = norm(b.b - b.a);
      if (m_capsule_size[i].first != b.r || m_capsule_size[i].second != len) {
        m_local[i] = local_prism(b.r, 0.5 * len + b.r, 12);
        m_capsule_size[i] = {b.r, len};
      }
      transform_into(m_local[i], capsule_pose(b.a, b.b), m_hulls[i]);
      m_built[i] = true;
    }
    return m_hulls[i];
  };
  const std::vector<Aabb>& boxes = m_boxes;
  std::fill(m_force.begin(), m_force.end(), Vec3{});
  std::fill(m_torque.begin(), m_torque.end(), Vec3{});
  m_pairs.clear();
  m_next.clear();
  // Asleep bodies keep their stick points: they wake where they slept, with the same contacts.
  for (const auto& e : m_anchors) {
    long ia = static_cast<long>(e.first.first >> 32) - 1, ib = static_cast<long>(e.first.first & 0xffffffffu) - 1;
    if ((ia >= 0 && !m_bodies[ia].active) || (ib >= 0 && !m_bodies[ib].active)) m_next.push_back(e);
  }
  const double omega = 2 * k_pi * m_params.frequency_hz;
  const double skin = rest_depth();
  auto pair_forces = [&](int ia, int ib, const std::vector<ContactPoint>& pts) {
    if (pts.empty()) return;
    const ContactBody* A = ia >= 0 ? &m_bodies[ia] : nullptr;
    const ContactBody& B = m_bodies[ib];
    double m_ref = k_inf;
    if (A && !A->kinematic) m_ref = std::min(m_ref, A->mass);
    if (!B.kinematic) m_ref = std::min(m_ref, B.mass);
    if (m_ref == k_inf) m_ref = 1.0;  // the arm pressing the table: a stiff nominal contact
    double share = m_ref / std::max<double>(4, static_cast<double>(pts.size()));
    double k = share * omega * omega, c = 2 * m_params.damping_ratio * share * omega;
    double mu_s = combined_friction(A ? A->friction : m_params.table_friction, B.friction), mu_d = mu_s * 5 / 7;
    Pose XA = A ? A->X : Pose{};
    std::uint64_t pair_key = static_cast<std::uint64_t>(ia + 1) << 32 | static_cast<std::uint64_t>(ib + 1);
    PairContact pc{ia, ib, {}, {}, 0, 0};
    for (const ContactPoint& cp : pts) {
      Vec3 ra = A ? cp.p - A->X.p : Vec3{}, rb = cp.p - B.X.p;
      Vec3 va = A ? A->v + cross(A->w, ra) : Vec3{}, vb = B.v + cross(B.w, rb);
      Vec3 vrel = vb - va;
      double vn = dot(vrel, cp.n);
      double fn = std::max(0.0, k * std::min(cp.depth, m_params.max_depth) - c * vn);
      pc.elastic += k * cp.depth;
      Vec3 vt = vrel - vn * cp.n;
      Key key{pair_key, cp.feature};
      Anchor anchor;
      Vec3 dt{};
      auto it = std::lower_bound(m_anchors.begin(), m_anchors.end(), key,
                                 [](const std::pair<Key, Anchor>& e, const Key& k) { return e.first < k; });
      if (it != m_anchors.end() && it->first == key) {
        anchor = it->second;
        Vec3 d = B.X * anchor.on_b - XA * anchor.on_a;
        dt = d - dot(d, cp.n) * cp.n;
      } else {
        anchor = {inverse(XA) * cp.p, inverse(B.X) * cp.p};
      }
      Vec3 ft = -k * dt - c * vt;
      double vts = norm(vt);
      double mu = vts > 1e-2 ? mu_d : mu_s;  // sliding clearly: dynamic friction
      double cap = mu * fn, ftn = norm(ft);
      if (ftn > cap) {
        ft = (ftn > 0 ? cap / ftn : 0) * ft;
        // Sliding: the anchor follows so the spring holds no more than friction can bear.
        double dtn = norm(dt);
        if (dtn * k > cap && dtn > 0) {
          Vec3 keep = (cap / (k * dtn)) * dt;
          anchor.on_a = inverse(XA) * (B.X * anchor.on_b - keep);
        }
      }
      m_next.emplace_back(key, anchor);
      Vec3 F = fn * cp.n + ft;
      m_force[ib] += F;
      m_torque[ib] += cross(rb, F);
      if (A) m_force[ia] -= F, m_torque[ia] -= cross(ra, F);
      pc.force_on_b += F;
      pc.at += cp.p;
      pc.depth = std::max(pc.depth, cp.depth - skin);
    }
    pc.at = pc.at / static_cast<double>(pts.size());
    m_pairs.push_back(pc);
  };
  for (int i = 0; i < n; ++i) {
    if (!m_bodies[i].active) continue;
    if (boxes[i].lo.z < m_params.table_z + skin && !m_bodies[i].no_table)
      pair_forces(-1, i, manifold_table(hull(i), m_params.table_z, skin));
    for (int j = i + 1; j < n; ++j) {
      if (!m_bodies[j].active || (m_bodies[i].kinematic && m_bodies[j].kinematic)) continue;
      if (!overlaps(boxes[i], boxes[j], skin)) continue;
      pair_forces(i, j, manifold(hull(i), hull(j), skin));
    }
  }
  m_evaluated = true;
  if (m_observer) m_observer(m_pairs);
}

void ContactModel::forces(double t, const std::vector<IslandBody>& island, std::vector<std::array<double, 6>>& out) {
  for (size_t k = 0; k < island.size(); ++k) {
    ContactBody& b = m_bodies[m_dynamic[k]];
    b.X = {Vec3(island[k].p), Quat(island[k].q)};
    b.v = Vec3(island[k].v), b.w = Vec3(island[k].w);
  }
  if (m_move) m_move(t, m_bodies);
  compute();
  for (size_t k = 0; k < island.size(); ++k) {
    Vec3 f = m_force[m_dynamic[k]], tq = m_torque[m_dynamic[k]];
    out[k] = {tq.x, tq.y, tq.z, f.x, f.y, f.z};
  }
}

void ContactModel::keep_anchors() {
  std::sort(m_next.begin(), m_next.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  m_anchors.swap(m_next);
  m_next.clear();
  m_evaluated = false;
}

void ContactModel::after_step(double, const std::vector<IslandBody>&) {
  if (m_evaluated) keep_anchors();
}

void ContactModel::evaluate() {
  compute();
  keep_anchors();
}

}  // namespace skl::sim
