#include "sim/pictures.h"

#include <algorithm>
#include <cmath>

namespace skl::sim {

RenderFrame frame_with_arm(const format::Scene& scene, const Joints& q) {
  RenderFrame f = frame_of(scene);
  for (const RenderCapsule& c : arm_capsules(q)) f.capsules.push_back(c);
  return f;
}

RenderFrame frame_at(const format::Scene& scene, const TrajectoryFrame& tf) {
  format::Scene s = scene;
  for (size_t i = 0; i < s.objects.size() && i < tf.objects.size(); ++i) {
    s.objects[i].position = tf.objects[i].p.array();
    s.objects[i].quaternion = tf.objects[i].q.array();
  }
  return frame_with_arm(s, tf.joints);
}

std::vector<size_t> resample(const Trajectory& traj, double fps, int max_frames) {
  std::vector<size_t> out;
  if (traj.frames.empty() || !(fps > 0) || max_frames < 1) return out;
  double t0 = traj.frames.front().t, t1 = traj.frames.back().t;
  double dt = 1.0 / fps;
  int count = static_cast<int>(std::floor((t1 - t0) / dt)) + 1;
  if (count > max_frames) dt = max_frames > 1 ? (t1 - t0) / (max_frames - 1) : dt, count = max_frames;
  size_t k = 0;
  for (int i = 0; i < count; ++i) {
    double t = t0 + i * dt;
    while (k + 1 < traj.frames.size() && traj.frames[k + 1].t <= t + 1e-9) ++k;
    out.push_back(k);
  }
  if (traj.frames.back().t > t0 + (count - 1) * dt + 1e-9) out.push_back(traj.frames.size() - 1);
  return out;
}

Status write_picture(const format::Scene& scene, const Joints& q, View view, const std::string& path, int width,
                     int height) {
  return write_png(render(frame_with_arm(scene, q), view, width, height), path);
}

Status write_animation(const format::Scene& scene, const Trajectory& traj, const std::string& path,
                       const AnimationOptions& opts) {
  if (traj.frames.empty()) return Error{ErrorKind::invalid, "the rollout recorded no frames", ""};
  if (!(opts.fps > 0) || opts.max_frames < 1) return Error{ErrorKind::invalid, "bad animation options", ""};
  std::vector<Image> images;
  for (size_t k : resample(traj, opts.fps, opts.max_frames))
    images.push_back(render(frame_at(scene, traj.frames[k]), opts.view, opts.width, opts.height));
  return write_gif(images, 1.0 / opts.fps, path);
}

}  // namespace skl::sim
