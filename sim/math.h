// Small plain-data geometry for sim/'s public headers (no Simbody, no Eigen here, so every file
// that includes a sim header stays cheap to compile). Frames and units: sim/NOTATION.md.
#pragma once

#include <array>
#include <cmath>

namespace skl::sim {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  explicit constexpr Vec3(const std::array<double, 3>& a) : x(a[0]), y(a[1]), z(a[2]) {}
  constexpr std::array<double, 3> array() const { return {x, y, z}; }
  constexpr double operator[](int i) const { return i == 0 ? x : i == 1 ? y : z; }
  constexpr double& operator[](int i) { return i == 0 ? x : i == 1 ? y : z; }
  friend constexpr Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend constexpr Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend constexpr Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
  friend constexpr Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
  friend constexpr Vec3 operator*(Vec3 a, double s) { return s * a; }
  friend constexpr Vec3 operator/(Vec3 a, double s) { return {a.x / s, a.y / s, a.z / s}; }
  Vec3& operator+=(Vec3 b) { return *this = *this + b; }
  Vec3& operator-=(Vec3 b) { return *this = *this - b; }
  friend constexpr bool operator==(Vec3, Vec3) = default;
};

constexpr double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalized(Vec3 a) { double n = norm(a); return n > 0 ? a / n : Vec3{}; }

// Unit quaternion in scipy's (x, y, z, w) order, as in scenes/*.json.
struct Quat {
  double x = 0, y = 0, z = 0, w = 1;
  constexpr Quat() = default;
  constexpr Quat(double x_, double y_, double z_, double w_) : x(x_), y(y_), z(z_), w(w_) {}
  explicit constexpr Quat(const std::array<double, 4>& a) : x(a[0]), y(a[1]), z(a[2]), w(a[3]) {}
  constexpr std::array<double, 4> array() const { return {x, y, z, w}; }
  friend constexpr bool operator==(Quat, Quat) = default;
};

// a*b applies b first (as scipy's Rotation).
constexpr Quat operator*(Quat a, Quat b) {
  return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}
constexpr Quat conjugate(Quat q) { return {-q.x, -q.y, -q.z, q.w}; }
inline Quat normalized(Quat q) {
  double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (n == 0) return {};
  q = {q.x / n, q.y / n, q.z / n, q.w / n};
  return q.w < 0 ? Quat{-q.x, -q.y, -q.z, -q.w} : q;  // canonical sign: w >= 0
}
constexpr Vec3 rotate(Quat q, Vec3 v) {
  Vec3 u{q.x, q.y, q.z};
  Vec3 t = 2.0 * cross(u, v);
  return v + q.w * t + cross(u, t);
}
inline Quat quat_from_axis_angle(Vec3 axis, double angle) {
  Vec3 a = normalized(axis);
  double s = std::sin(angle / 2);
  return {a.x * s, a.y * s, a.z * s, std::cos(angle / 2)};
}
inline Quat quat_from_yaw(double yaw) { return {0, 0, std::sin(yaw / 2), std::cos(yaw / 2)}; }
// Yaw of the rotation's x axis projected on the table plane (rad, in (-pi, pi]).
inline double yaw_of(Quat q) {
  Vec3 x = rotate(q, {1, 0, 0});
  return std::atan2(x.y, x.x);
}
// Angle of the rotation taking a to b (rad, in [0, pi]).
inline double quat_angle(Quat a, Quat b) {
  Quat e = normalized(b * conjugate(a));
  return 2 * std::atan2(std::sqrt(e.x * e.x + e.y * e.y + e.z * e.z), std::abs(e.w));
}
// 3x3 rotation matrix, row-major.
inline std::array<double, 9> matrix_of(Quat q) {
  Vec3 c0 = rotate(q, {1, 0, 0}), c1 = rotate(q, {0, 1, 0}), c2 = rotate(q, {0, 0, 1});
  return {c0.x, c1.x, c2.x, c0.y, c1.y, c2.y, c0.z, c1.z, c2.z};
}
Quat quat_from_matrix(const std::array<double, 9>& m);  // row-major, orthonormal

// X_AB: pose of frame B in frame A (position p_AoBo_A and rotation R_AB).
struct Pose {
  Vec3 p;
  Quat q;
  friend constexpr bool operator==(const Pose&, const Pose&) = default;
};
constexpr Pose operator*(const Pose& X_AB, const Pose& X_BC) { return {X_AB.p + rotate(X_AB.q, X_BC.p), X_AB.q * X_BC.q}; }
constexpr Vec3 operator*(const Pose& X_AB, Vec3 p_BoQ_B) { return X_AB.p + rotate(X_AB.q, p_BoQ_B); }
constexpr Pose inverse(const Pose& X_AB) {
  Quat qi = conjugate(X_AB.q);
  return {rotate(qi, -X_AB.p), qi};
}

constexpr double k_pi = 3.14159265358979323846;
constexpr double deg(double rad) { return rad * 180.0 / k_pi; }
constexpr double rad(double degrees) { return degrees * k_pi / 180.0; }
// Angle wrapped to (-pi, pi].
inline double wrap_angle(double a) {
  a = std::fmod(a + k_pi, 2 * k_pi);
  if (a <= 0) a += 2 * k_pi;
  return a - k_pi;
}

}  // namespace skl::sim
