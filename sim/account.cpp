#include "sim/account.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sim/math.h"

namespace skl::sim {

namespace {
constexpr double k_moved_m = 1e-3, k_turned_deg = 1.0;

bool same_relation(const Relation& a, const Relation& b) { return a.kind == b.kind && a.a == b.a && a.b == b.b; }
}  // namespace

std::optional<Move> move_of(const format::SceneObject& b, const format::SceneObject& a, bool collateral) {
  Vec3 p0(b.position), p1(a.position);
  double d = norm(p1 - p0);
  double dyaw = deg(wrap_angle(yaw_of(Quat(a.quaternion)) - yaw_of(Quat(b.quaternion))));
  Vec3 z0 = rotate(Quat(b.quaternion), {0, 0, 1}), z1 = rotate(Quat(a.quaternion), {0, 0, 1});
  double tilt = deg(std::acos(std::clamp(dot(normalized(z0), normalized(z1)), -1.0, 1.0)));
  if (!(d > k_moved_m || std::abs(dyaw) > k_turned_deg || tilt > k_turned_deg)) return std::nullopt;
  return Move{b.id, b.position, a.position, d, dyaw, tilt, collateral};
}

Account account_of(const format::Scene& before, const format::Scene& after, const std::vector<std::string>* grasped) {
  Account acc;
  for (const auto& b : before.objects) {
    auto it = std::find_if(after.objects.begin(), after.objects.end(), [&](const auto& o) { return o.id == b.id; });
    if (it == after.objects.end()) continue;
    bool collateral = grasped && b.type != "zone" && std::find(grasped->begin(), grasped->end(), b.id) == grasped->end();
    if (auto m = move_of(b, *it, collateral)) acc.moved.push_back(*m);
  }
  auto r0 = relations_of(before), r1 = relations_of(after);
  for (const auto& r : r1)
    if (std::none_of(r0.begin(), r0.end(), [&](const Relation& x) { return same_relation(x, r); })) acc.made.push_back(r);
  for (const auto& r : r0)
    if (std::none_of(r1.begin(), r1.end(), [&](const Relation& x) { return same_relation(x, r); })) acc.broken.push_back(r);
  return acc;
}

std::string collateral_text(const Move& m) {
  char buf[256];
  if (m.tilt_deg > 30)
    std::snprintf(buf, sizeof buf, "knocked over %s: moved %.0f mm, tilted %.0f°", m.id.c_str(), m.distance * 1000, m.tilt_deg);
  else
    std::snprintf(buf, sizeof buf, "pushed %s %.0f mm", m.id.c_str(), m.distance * 1000);
  return buf;
}

std::vector<std::string> account_lines(const Account& a, const format::Scene& before, const format::Scene& after) {
  std::vector<std::string> lines;
  for (const Move& m : a.moved) {
    if (m.collateral) {
      lines.push_back(collateral_text(m));
      continue;
    }
    auto it = std::find_if(after.objects.begin(), after.objects.end(), [&](const auto& o) { return o.id == m.id; });
    std::string label = it != after.objects.end() ? object_label(*it, after) : m.id;
    if (label.find(m.id) == std::string::npos) label += " (" + m.id + ")";
    char buf[256];
    std::snprintf(buf, sizeof buf, "moved %s from (%.3f, %.3f, %.3f) to (%.3f, %.3f, %.3f), %.0f mm", label.c_str(),
                  m.from[0], m.from[1], m.from[2], m.to[0], m.to[1], m.to[2], m.distance * 1000);
    std::string line = buf;
    if (std::abs(m.yaw_change_deg) > k_turned_deg) {
      std::snprintf(buf, sizeof buf, ", turned %+.0f°", m.yaw_change_deg);
      line += buf;
    }
    lines.push_back(line);
  }
  for (const auto& r : a.made) lines.push_back("made: " + describe(r, after));
  for (const auto& r : a.broken) lines.push_back("broke: " + describe(r, before));
  return lines;
}

}  // namespace skl::sim
