#include "sim/arm.h"

#include <algorithm>
#include <cstdio>
#include <limits>

namespace skl::sim {

namespace {

// The UR5's published DH parameters (Universal Robots, "DH parameters for calculations of
// kinematics and dynamics"), scaled: at the UR5's own size the cup reaches only 0.66 m from the
// base at cap_options' approach height (0.32 m above a block), while the workspace corners are
// 0.90 m away. ×1.45 is the UR10's size, which covers the whole workspace (sim/NOTATION.md).
constexpr double k_scale = 1.45;

ArmParams make_params() {
  ArmParams p;
  p.d = {0.089159 * k_scale, 0, 0, 0.10915 * k_scale, 0.09465 * k_scale, 0.0823 * k_scale};
  p.a = {0, -0.425 * k_scale, -0.39225 * k_scale, 0, 0, 0};
  p.alpha = {k_pi / 2, 0, 0, k_pi / 2, -k_pi / 2, 0};
  p.tool_length = 0.06;
  // The shoulder lift keeps the upper arm above the base plane; the others as the UR5's ±360°,
  // narrowed for the elbow (±180°, it would hit the upper arm beyond).
  p.lower = {-2 * k_pi, -k_pi, -k_pi, -2 * k_pi, -2 * k_pi, -2 * k_pi};
  p.upper = {2 * k_pi, 0, k_pi, 2 * k_pi, 2 * k_pi, 2 * k_pi};
  p.max_joint_speed = 1.5;
  p.max_tool_speed = 0.5;
  p.link_radius = 0.04;
  return p;
}

// Frame i+1 in frame i for joint angle theta (standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha)).
Pose dh(double theta, double d, double a, double alpha) {
  Quat rz = quat_from_axis_angle({0, 0, 1}, theta), rx = quat_from_axis_angle({1, 0, 0}, alpha);
  return {rotate(rz, Vec3{a, 0, 0}) + Vec3{0, 0, d}, rz * rx};
}

// X_W0 .. X_W6 (frame 0 = base, frame 6 = flange).
std::array<Pose, 7> joint_frames(const Joints& q) {
  const ArmParams& p = arm_params();
  std::array<Pose, 7> X;
  X[0] = Pose{};
  for (int i = 0; i < 6; ++i) X[i + 1] = X[i] * dh(q[i], p.d[i], p.a[i], p.alpha[i]);
  return X;
}

// The cup tip in the flange frame: out along the flange's z, rotated so that the flange pointing
// down gives G the identity rotation.
Pose X_6G() { return {{0, 0, arm_params().tool_length}, quat_from_axis_angle({1, 0, 0}, k_pi)}; }

// Rotation error as a rotation vector (axis * angle) taking `from` to `to`, in W.
Vec3 rotation_error(Quat from, Quat to) {
  Quat e = normalized(to * conjugate(from));
  Vec3 v{e.x, e.y, e.z};
  double s = norm(v);
  if (s < 1e-12) return {};
  double angle = 2 * std::atan2(s, e.w);
  return (angle / s) * v;
}

// Solves the 6x6 system A x = b in place (Gaussian elimination, partial pivoting).
bool solve6(std::array<std::array<double, 6>, 6> A, std::array<double, 6>& b) {
  for (int c = 0; c < 6; ++c) {
    int piv = c;
    for (int r = c + 1; r < 6; ++r)
      if (std::abs(A[r][c]) > std::abs(A[piv][c])) piv = r;
    if (std::abs(A[piv][c]) < 1e-14) return false;
    std::swap(A[c], A[piv]);
    std::swap(b[c], b[piv]);
    for (int r = c + 1; r < 6; ++r) {
      double f = A[r][c] / A[c][c];
      for (int k = c; k < 6; ++k) A[r][k] -= f * A[c][k];
      b[r] -= f * b[c];
    }
  }
  for (int c = 5; c >= 0; --c) {
    for (int k = c + 1; k < 6; ++k) b[c] -= A[c][k] * b[k];
    b[c] /= A[c][c];
  }
  return true;
}

// Damped least squares from `start`; true when the pose error is below 1e-7 m / 1e-6 rad.
bool dls(const Pose& target, Joints& q) {
  for (int it = 0; it < 300; ++it) {
    auto X = joint_frames(q);
    Pose G = X[6] * X_6G();
    Vec3 ep = target.p - G.p, eo = rotation_error(G.q, target.q);
    if (norm(ep) < 1e-7 && norm(eo) < 1e-6) return true;
    // Geometric Jacobian: joint i turns about z of frame i, through its origin.
    std::array<std::array<double, 6>, 6> J{};
    for (int i = 0; i < 6; ++i) {
      Vec3 z = rotate(X[i].q, {0, 0, 1});
      Vec3 v = cross(z, G.p - X[i].p);
      for (int r = 0; r < 3; ++r) {
        J[r][i] = v[r];
        J[r + 3][i] = z[r];
      }
    }
    // Limit the step so the linearisation holds.
    double scale = std::min(1.0, 0.2 / std::max(norm(ep), 1e-12));
    scale = std::min(scale, 0.5 / std::max(norm(eo), 1e-12));
    std::array<double, 6> e{ep.x * scale, ep.y * scale, ep.z * scale, eo.x * scale, eo.y * scale, eo.z * scale};
    const double lambda2 = 1e-4;
    std::array<std::array<double, 6>, 6> A{};
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) {
        double s = 0;
        for (int k = 0; k < 6; ++k) s += J[r][k] * J[c][k];
        A[r][c] = s + (r == c ? lambda2 : 0);
      }
    if (!solve6(A, e)) return false;
    for (int i = 0; i < 6; ++i) {
      double dq = 0;
      for (int r = 0; r < 6; ++r) dq += J[r][i] * e[r];
      q[i] += dq;
    }
  }
  return false;
}

// Brings each joint into its limits by whole turns, choosing the turn nearest the seed.
bool fit_limits(Joints& q, const Joints& seed) {
  const ArmParams& p = arm_params();
  for (int i = 0; i < 6; ++i) {
    double best = std::numeric_limits<double>::infinity(), value = q[i];
    double base = q[i] - 2 * k_pi * std::round((q[i] - seed[i]) / (2 * k_pi));
    for (int k = -2; k <= 2; ++k) {
      double v = base + 2 * k_pi * k;
      if (v < p.lower[i] - 1e-9 || v > p.upper[i] + 1e-9) continue;
      if (std::abs(v - seed[i]) < best) best = std::abs(v - seed[i]), value = v;
    }
    if (!std::isfinite(best)) return false;
    q[i] = value;
  }
  return true;
}

std::string fmt_point(Vec3 p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f)", p.x, p.y, p.z);
  return buf;
}

}  // namespace

const ArmParams& arm_params() {
  static const ArmParams p = make_params();
  return p;
}

Joints home_joints() {
  // Cup pointing down 0.35 m above the workspace middle (found once by IK from a bent pose).
  static const Joints home = [] {
    Joints seed{0, -k_pi / 2, k_pi / 2, -k_pi / 2, -k_pi / 2, 0};
    auto q = inverse_kinematics({{0.5, 0, 0.35}, {}}, seed);
    return q ? *q : seed;
  }();
  return home;
}

Pose forward_kinematics(const Joints& q) { return joint_frames(q)[6] * X_6G(); }

Result<Joints> inverse_kinematics(const Pose& X_WG, const Joints& seed) {
  const ArmParams& p = arm_params();
  // Reach: the wrist centre (joint 5's axis point) must be within the upper arm + forearm of the
  // shoulder; checked first so the message can say how far off the target is.
  Vec3 approach = rotate(X_WG.q, {0, 0, 1});  // G's z: up the tool, from tip to flange
  Vec3 wrist = X_WG.p + (p.tool_length + p.d[5]) * approach;
  Vec3 shoulder{0, 0, p.d[0]};
  double reach = std::abs(p.a[1]) + std::abs(p.a[2]);
  Vec3 r = wrist - shoulder;
  double radial = std::max(0.0, std::hypot(r.x, r.y) - 0.0);
  double dist = std::sqrt(std::max(0.0, radial * radial - p.d[3] * p.d[3]) + r.z * r.z);
  double from_shoulder = norm(r);
  if (dist > reach + p.d[4] + 1e-6 || std::hypot(r.x, r.y) < p.d[3] - 1e-9) {
    char buf[160];
    std::snprintf(buf, sizeof buf, " is out of reach (%.2f m from the shoulder, reach %.2f m)", from_shoulder,
                  reach + p.d[4]);
    return Error{ErrorKind::failed, "target " + fmt_point(X_WG.p) + buf,
                 "the arm reaches targets within about " + std::to_string(reach).substr(0, 4) +
                     " m of its shoulder; keep targets inside the workspace"};
  }
  // Several deterministic starts: the seed first, then standard elbow-up configurations facing
  // the target. The solution nearest the seed within the limits wins.
  double pan = std::atan2(X_WG.p.y, X_WG.p.x);
  std::vector<Joints> starts = {seed,
                                {pan, -k_pi / 2, k_pi / 2, -k_pi / 2, -k_pi / 2, 0},
                                {pan, -k_pi / 3, k_pi / 3, -k_pi / 2, -k_pi / 2, 0},
                                {pan, -2 * k_pi / 3, 2 * k_pi / 3, -k_pi / 2, -k_pi / 2, 0},
                                {pan, -k_pi / 4, k_pi / 2, -3 * k_pi / 4, -k_pi / 2, 0}};
  bool any = false, any_converged = false;
  Joints best{};
  double best_dist = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < starts.size(); ++k) {
    Joints q = starts[k];
    if (!dls(X_WG, q)) continue;
    any_converged = true;
    if (!fit_limits(q, seed)) continue;
    // Converging from the seed itself without a large change is the continuous solution (the
    // common case along a path): take it without trying the others.
    if (k == 0) {
      double change = 0;
      for (int i = 0; i < 6; ++i) change = std::max(change, std::abs(q[i] - seed[i]));
      if (change < 0.5) return q;
    }
    // Elbow up: the elbow joint (frame 3's origin) above the shoulder-wrist line keeps the forearm
    // off the table.
    double d = 0;
    for (int i = 0; i < 6; ++i) d += (q[i] - seed[i]) * (q[i] - seed[i]);
    if (d < best_dist) best_dist = d, best = q, any = true;
  }
  if (any) return best;
  if (any_converged)
    return Error{ErrorKind::failed, "target " + fmt_point(X_WG.p) + " cannot be reached within the joint limits",
                 "choose a target nearer the workspace middle, or another tool rotation"};
  return Error{ErrorKind::failed, "target " + fmt_point(X_WG.p) + " is out of reach (no joint solution)",
               "keep targets inside the workspace and the cup pointing down"};
}

std::vector<RenderCapsule> arm_capsules(const Joints& q) {
  const ArmParams& p = arm_params();
  auto X = joint_frames(q);
  Rgb link{95, 105, 120}, joint{60, 66, 78}, cup{30, 30, 30};
  std::vector<RenderCapsule> c;
  double r = p.link_radius;
  // The base column, from the table to the shoulder.
  c.push_back({{0, 0, -0.001}, X[1].p, r * 1.3, joint});
  c.push_back({X[1].p, X[2].p, r, link});        // upper arm
  c.push_back({X[2].p, X[3].p, r * 0.85, link});  // forearm
  c.push_back({X[3].p, X[4].p, r * 0.75, joint});  // wrist 1 (the UR's sideways offset d4)
  c.push_back({X[4].p, X[5].p, r * 0.7, joint});   // wrist 2
  c.push_back({X[5].p, X[6].p, r * 0.7, joint});   // wrist 3 to the flange
  Pose G = forward_kinematics(q);
  c.push_back({X[6].p, G.p, 0.012, cup});  // the suction cup
  return c;
}

std::vector<RenderCapsule> arm_contact_capsules(const Joints& q) {
  std::vector<RenderCapsule> caps = arm_capsules(q);
  RenderCapsule& cup = caps.back();
  Vec3 axis = normalized(cup.a - cup.b);
  cup.b = cup.b + cup.radius * axis + 1e-3 * axis;
  return caps;
}

}  // namespace skl::sim
