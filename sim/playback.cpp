#include "sim/playback.h"

#include <cmath>
#include <cstdio>

#include "sim/arm.h"

namespace skl::sim {

namespace {

std::string hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}
// Millimetre-and-better rounding keeps the file small without moving anything visibly.
double r6(double v) { return std::round(v * 1e6) / 1e6; }
format::Json pose(const Pose& X) { return {r6(X.p.x), r6(X.p.y), r6(X.p.z), r6(X.q.x), r6(X.q.y), r6(X.q.z), r6(X.q.w)}; }

}  // namespace

format::Json playback_json(const format::Scene& scene, const Trajectory& traj, double fps, int max_frames) {
  using format::Json;
  Json shapes = Json::array(), frames = Json::array();
  // Shapes in the order frame_at() lists them: boxes and zones, cylinders, then the links. The ids
  // follow the same split of the scene's objects.
  std::vector<std::string> box_ids, cyl_ids;
  for (const auto& o : scene.objects) (o.type == "cylinder" ? cyl_ids : box_ids).push_back(o.id);
  std::vector<size_t> picks = resample(traj, fps, max_frames);
  double duration = traj.frames.empty() ? 0 : traj.frames.back().t - traj.frames.front().t;
  for (size_t n = 0; n < picks.size(); ++n) {
    const TrajectoryFrame& tf = traj.frames[picks[n]];
    RenderFrame f = frame_at(scene, tf);
    if (n == 0) {
      for (size_t i = 0; i < f.boxes.size(); ++i)
        shapes.push_back({{"kind", f.boxes[i].zone ? "zone" : "box"},
                          {"size", {f.boxes[i].size.x, f.boxes[i].size.y, f.boxes[i].size.z}},
                          {"color", hex(f.boxes[i].color)},
                          {"id", i < box_ids.size() ? box_ids[i] : ""}});
      for (size_t i = 0; i < f.cylinders.size(); ++i)
        shapes.push_back({{"kind", "cylinder"},
                          {"radius", f.cylinders[i].radius},
                          {"height", f.cylinders[i].height},
                          {"color", hex(f.cylinders[i].color)},
                          {"id", i < cyl_ids.size() ? cyl_ids[i] : ""}});
      for (const auto& c : f.capsules)
        shapes.push_back({{"kind", "link"}, {"radius", c.radius}, {"color", hex(c.color)}, {"id", ""}});
    }
    Json poses = Json::array(), links = Json::array();
    for (const auto& b : f.boxes) poses.push_back(pose(b.X_WB));
    for (const auto& c : f.cylinders) poses.push_back(pose(c.X_WC));
    for (const auto& c : f.capsules) links.push_back({r6(c.a.x), r6(c.a.y), r6(c.a.z), r6(c.b.x), r6(c.b.y), r6(c.b.z)});
    std::string held = tf.held >= 0 && static_cast<size_t>(tf.held) < traj.ids.size() ? traj.ids[static_cast<size_t>(tf.held)] : "";
    frames.push_back({{"t", r6(tf.t - traj.frames.front().t)}, {"poses", poses}, {"links", links}, {"held", held}, {"suction", tf.suction}});
  }
  return {{"format", "skl-playback"}, {"version", 1}, {"fps", fps}, {"duration", duration}, {"shapes", shapes}, {"frames", frames}};
}

}  // namespace skl::sim
