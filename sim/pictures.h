// Pictures of a world: a snapshot of a scene with the arm, and an animation of a rollout from its
// trajectory (animated GIF). Built on sim/render.h.
#pragma once

#include <string>

#include "repo_format/records.h"
#include "repo_format/result.h"
#include "sim/render.h"
#include "sim/world.h"

namespace skl::sim {

// The scene's objects plus the arm at joint angles q.
RenderFrame frame_with_arm(const format::Scene& scene, const Joints& q);
// One trajectory frame: object poses from the frame, shapes and colours from the scene.
RenderFrame frame_at(const format::Scene& scene, const TrajectoryFrame& f);

Status write_picture(const format::Scene& scene, const Joints& q, View view, const std::string& path, int width = 640,
                     int height = 480);

struct AnimationOptions {
  View view = View::perspective;
  double fps = 12.5;  // frames per second of the GIF; the rollout plays at real time
  int width = 480, height = 360;
  int max_frames = 400;  // longer rollouts play faster rather than grow without bound
};
// The frames an animation at `fps` shows (at most `max_frames` evenly spaced, then the last one),
// as indices into trajectory.frames; the GIF and the browser's playback (sim/playback.h) use it.
std::vector<size_t> resample(const Trajectory& trajectory, double fps, int max_frames);

// Every frame of the trajectory resampled at opts.fps (the last frame always included).
Status write_animation(const format::Scene& scene, const Trajectory& trajectory, const std::string& path,
                       const AnimationOptions& opts = {});

}  // namespace skl::sim
