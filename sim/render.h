// Pictures without a GPU or a display: a small software rasteriser (z-buffer, flat Lambert
// shading) that draws a frame of shapes from above or in perspective, writes PNG (libpng) and
// animated GIF. Plain data in, files out; knows nothing of Simbody.
//
// How the pictures are oriented (both views agree): the viewer stands in front of the table,
// beyond the workspace's front edge (x = 0.75), facing the robot at the origin. So W's +y runs to
// the right of every picture, and the robot side of the workspace (x = 0.25) is at the top of
// the top view and the far side of the perspective view.
//   View::top          orthographic, straight down: +x points DOWN the picture, +y RIGHT; the
//                      workspace fits with a small margin and the robot's base is near the top.
//   View::perspective  pinhole camera at (1.5, 0, 0.9) m looking at (0.5, 0, 0.1), 10 cm above
//                      the workspace's middle (the picture's centre): +y right, +x towards the
//                      viewer (down the picture on the table); the focal length is fitted so the
//                      workspace fills most of the picture's width, with the base column at the
//                      origin and the arm working above the workspace in view.
// Pixel coordinates (project()): px right, py down, in pixels; pixel (i, j) covers
// [i, i + 1) x [j, j + 1), so its centre is (i + 0.5, j + 0.5).
// The light comes from above, slightly from the front-left, calibrated so that a surface facing
// straight up shows its nominal colour (a top view shows the palette's exact colours).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "repo_format/records.h"
#include "repo_format/result.h"
#include "sim/colors.h"
#include "sim/math.h"

namespace skl::sim {

struct RenderBox {  // a block, or a zone (drawn flat on the table, blended with it)
  Pose X_WB;        // centre and orientation, in W
  Vec3 size;        // m, full extents in the body frame
  Rgb color;
  bool zone = false;
};
struct RenderCylinder {
  Pose X_WC;  // centre; the axis is the body frame's z
  double radius = 0, height = 0;
  Rgb color;
};
struct RenderCapsule {  // an arm link: segment a-b with a radius
  Vec3 a, b;            // in W
  double radius = 0;
  Rgb color;
};

struct RenderFrame {
  std::vector<RenderBox> boxes;
  std::vector<RenderCylinder> cylinders;
  std::vector<RenderCapsule> capsules;
};

enum class View { top, perspective };

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // (height x width x 3), row 0 at the top
  Rgb at(int x, int y) const { auto* p = &rgb[(static_cast<size_t>(y) * width + x) * 3]; return {p[0], p[1], p[2]}; }
};

// Nominal colours of the scenery (as seen from straight above).
constexpr Rgb k_table_rgb{214, 208, 196};      // the table outside the workspace
constexpr Rgb k_workspace_rgb{230, 226, 216};  // the workspace x [0.25, 0.75], y [-0.5, 0.5]
constexpr Rgb k_outline_rgb{128, 124, 116};    // the workspace's outline, 4 mm wide
constexpr Rgb k_background_rgb{196, 210, 224};  // beyond the table

// Shapes of a scene's objects (colours from color_rgb, k_default_object_rgb when unknown).
RenderFrame frame_of(const format::Scene& scene);

// Draws the table (the workspace outlined on a larger table), then the frame: zones flat on the
// table at 50% over its colour (so they never hide anything), then boxes, cylinders and
// capsules, z-buffered. Views as described at the top of this file. A picture with width or
// height <= 0 is empty.
Image render(const RenderFrame& frame, View view, int width = 640, int height = 480);

// Pixel of a world point in a picture made by render() with the same view and size (for tests
// and overlays); the same camera math as render(). Returns false when the point is behind the
// camera (View::perspective only).
bool project(View view, int width, int height, Vec3 p_W, double& px, double& py);

// The files' bytes in memory (for write_png/write_gif, and for callers that serve pictures
// rather than store them). An empty picture, a pixel buffer of the wrong size, or GIF frames of
// different sizes are ErrorKind::invalid.
Result<std::vector<std::uint8_t>> encode_png(const Image& image);
// GIF89a, looping forever; one global palette for all frames (the exact colours when there are
// at most 256, otherwise a deterministic median cut); each frame after the first stores only
// the rectangle that changed. Same frames in, same bytes out.
Result<std::vector<std::uint8_t>> encode_gif(const std::vector<Image>& frames, double frame_delay_sec);

// Atomic writes (temp file, fsync, rename). Errors are ErrorKind::environment with the path.
Status write_png(const Image& image, const std::string& path);
// Animated GIF (looping), one palette for all frames; frame_delay_sec rounded to 1/100 s.
Status write_gif(const std::vector<Image>& frames, double frame_delay_sec, const std::string& path);

}  // namespace skl::sim
