// The software rasteriser behind sim/render.h: one camera description shared by render() and
// project(), shapes cut into triangles on the fly (no meshes are stored), and a z-buffered
// triangle filler with a fixed-point top-left rule so that triangles sharing an edge never
// cover a pixel twice (a half-transparent zone would otherwise show its diagonal).
#include "sim/render.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

namespace skl::sim {

namespace {

// ---- scenery, in W (m) -----------------------------------------------------------------------

constexpr double k_ws_x0 = 0.25, k_ws_x1 = 0.75, k_ws_y0 = -0.5, k_ws_y1 = 0.5;
constexpr double k_table_top_z = -0.001;
// The table reaches behind the robot's base and well beyond the workspace, so the top view sees
// only table and the perspective view sees its front edge.
constexpr double k_table_x0 = -0.25, k_table_x1 = 1.0, k_table_y0 = -0.8, k_table_y1 = 0.8;
constexpr double k_table_thickness = 0.04;
constexpr double k_outline_width = 0.004;

// ---- light -----------------------------------------------------------------------------------

// Towards the light: above, a little from the front (+x) and the left (-y), so the top, front
// and side faces of a box all differ.
const Vec3 k_to_light = normalized(Vec3{0.35, -0.25, 0.9});
constexpr double k_ambient = 0.4;
// Calibrated so a face pointing straight up is lit at exactly 1: the top view shows the
// palette's colours as they are (and the table's nominal colours in render.h are what you see).
const double k_diffuse = (1 - k_ambient) / k_to_light.z;

Rgb shade(Rgb c, Vec3 n_W) {
  double i = std::min(1.0, k_ambient + k_diffuse * std::max(0.0, dot(n_W, k_to_light)));
  auto s = [i](unsigned char v) { return static_cast<unsigned char>(std::lround(v * i)); };
  return {s(c.r), s(c.g), s(c.b)};
}

// ---- camera ----------------------------------------------------------------------------------

// Camera frame C: x right, y down, z forward (into the picture), as OpenCV's.
struct Camera {
  bool perspective = false;
  Vec3 eye;                    // p_WoCo_W
  Vec3 right, down, forward;   // C's axes, in W
  double f = 1;                // px per m (top) or focal length in px (perspective)
  double cx = 0, cy = 0;       // px, where the optical axis meets the picture
};

constexpr Vec3 k_perspective_target{0.5, 0, 0.1};  // in W, at the centre of the picture

// Perspective only: geometry closer than this to the camera plane is clipped away.
constexpr double k_near = 0.02;  // m

Vec3 to_camera(const Camera& c, Vec3 p_W) {
  Vec3 d = p_W - c.eye;
  return {dot(d, c.right), dot(d, c.down), dot(d, c.forward)};
}

void to_pixel(const Camera& c, Vec3 p_C, double& px, double& py) {
  if (c.perspective) {
    px = c.cx + c.f * p_C.x / p_C.z;
    py = c.cy + c.f * p_C.y / p_C.z;
  } else {
    px = c.cx + c.f * p_C.x;
    py = c.cy + c.f * p_C.y;
  }
}

Camera make_camera(View view, int width, int height) {
  Camera c;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  if (view == View::top) {
    constexpr double margin = 0.05;  // m around the workspace
    c.f = std::min(width / (k_ws_y1 - k_ws_y0 + 2 * margin), height / (k_ws_x1 - k_ws_x0 + 2 * margin));
    // Keep the front edge near the bottom and spend spare height behind the workspace, where
    // the robot's base stands; a very tall picture centres between the base and the front.
    double visible_x = height / c.f;
    double centre_x = std::clamp(k_ws_x1 + margin - visible_x / 2, 0.35, 0.5);
    c.eye = {centre_x, 0, 2.0};
    c.right = {0, 1, 0};
    c.down = {1, 0, 0};
    c.forward = {0, 0, -1};
    return c;
  }
  c.perspective = true;
  c.eye = {1.5, 0, 0.9};
  // Aimed 10 cm above the workspace's middle rather than at it: the workspace still fills the
  // picture's width, and the arm working above it (and the base column) stays in view instead
  // of a strip of the table's front edge.
  c.forward = normalized(k_perspective_target - c.eye);
  c.right = normalized(cross(c.forward, {0, 0, 1}));
  c.down = cross(c.forward, c.right);
  // Focal length: the largest that keeps the workspace's corners and the top of the robot's
  // base column inside 92% of the picture.
  const std::array<Vec3, 5> fit = {Vec3{k_ws_x0, k_ws_y0, 0}, Vec3{k_ws_x0, k_ws_y1, 0}, Vec3{k_ws_x1, k_ws_y0, 0},
                                   Vec3{k_ws_x1, k_ws_y1, 0}, Vec3{0, 0, 0.25}};
  double max_u = 1e-9, max_v = 1e-9;
  for (Vec3 p : fit) {
    Vec3 q = to_camera(c, p);
    max_u = std::max(max_u, std::abs(q.x / q.z));
    max_v = std::max(max_v, std::abs(q.y / q.z));
  }
  constexpr double fill = 0.92;
  c.f = std::min(fill * c.cx / max_u, fill * c.cy / max_v);
  return c;
}

// ---- triangle filler -------------------------------------------------------------------------

enum class Fill {
  depth,  // z-buffered, opaque
  decal,  // on the table top: colour only, no depth test (drawn before any object)
  blend,  // as decal, 50% over what is there
};

struct ScreenVertex {
  double x, y;  // px
  double key;   // depth key, larger is closer: 1/z_C (perspective) or -z_C (top), affine in x, y
};

class Raster {
 public:
  explicit Raster(Image& image) : m_image(image), m_depth(static_cast<size_t>(image.width) * image.height, -std::numeric_limits<float>::infinity()) {}

  template <Fill mode>
  void fill(const ScreenVertex& v0, const ScreenVertex& v1_in, const ScreenVertex& v2_in, Rgb color) {
    // Beyond this the fixed-point products below could overflow; no shape of a tabletop
    // scene gets there once the near plane has cut what is too close to the camera.
    constexpr double guard = 1e6;  // px
    for (const ScreenVertex* v : {&v0, &v1_in, &v2_in})
      if (!(std::abs(v->x) < guard && std::abs(v->y) < guard)) return;
    constexpr int sub_bits = 8;  // fixed point: 1/256 px
    constexpr double sub = 1 << sub_bits;
    auto fx = [](double v) { return static_cast<std::int64_t>(std::llround(v * sub)); };
    const ScreenVertex* v1 = &v1_in;
    const ScreenVertex* v2 = &v2_in;
    std::int64_t x0 = fx(v0.x), y0 = fx(v0.y), x1 = fx(v1->x), y1 = fx(v1->y), x2 = fx(v2->x), y2 = fx(v2->y);
    std::int64_t area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    if (area == 0) return;
    if (area < 0) {  // make the winding positive so every edge function is >= 0 inside
      std::swap(v1, v2);
      std::swap(x1, x2);
      std::swap(y1, y2);
      area = -area;
    }
    const int w = m_image.width, h = m_image.height;
    auto floor_px = [](std::int64_t v) { return static_cast<int>(v >> sub_bits); };  // arithmetic shift
    int min_x = std::max(0, floor_px(std::min({x0, x1, x2})));
    int max_x = std::min(w - 1, floor_px(std::max({x0, x1, x2})));
    int min_y = std::max(0, floor_px(std::min({y0, y1, y2})));
    int max_y = std::min(h - 1, floor_px(std::max({y0, y1, y2})));
    if (min_x > max_x || min_y > max_y) return;

    // Edge function of a->b at p; positive on the side of the third vertex. Pixels exactly on
    // an edge belong to the triangle only if that edge is a top or a left edge.
    struct Edge {
      std::int64_t value, step_x, step_y;
    };
    const std::int64_t px0 = (static_cast<std::int64_t>(min_x) << sub_bits) + (1 << (sub_bits - 1));
    const std::int64_t py0 = (static_cast<std::int64_t>(min_y) << sub_bits) + (1 << (sub_bits - 1));
    auto edge = [&](std::int64_t ax, std::int64_t ay, std::int64_t bx, std::int64_t by) {
      std::int64_t dx = bx - ax, dy = by - ay;
      bool top_left = dy < 0 || (dy == 0 && dx > 0);
      return Edge{dx * (py0 - ay) - dy * (px0 - ax) - (top_left ? 0 : 1), -dy << sub_bits, dx << sub_bits};
    };
    Edge e0 = edge(x1, y1, x2, y2);  // weight of v0
    Edge e1 = edge(x2, y2, x0, y0);  // weight of v1
    Edge e2 = edge(x0, y0, x1, y1);  // weight of v2

    // Depth key as a plane over the picture: key = k0 + kx * x + ky * y (x, y in px).
    double kx = 0, ky = 0, k_start = 0;
    if constexpr (mode == Fill::depth) {
      double ax = x0 / sub, ay = y0 / sub, bx = x1 / sub, by = y1 / sub, cx = x2 / sub, cy = y2 / sub;
      double det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
      double dkb = v1->key - v0.key, dkc = v2->key - v0.key;
      kx = (dkb * (cy - ay) - dkc * (by - ay)) / det;
      ky = (dkc * (bx - ax) - dkb * (cx - ax)) / det;
      k_start = v0.key + kx * (min_x + 0.5 - ax) + ky * (min_y + 0.5 - ay);
    }

    std::uint8_t* rgb = m_image.rgb.data();
    for (int y = min_y; y <= max_y; ++y) {
      std::int64_t w0 = e0.value, w1 = e1.value, w2 = e2.value;
      double key = k_start;
      size_t i = static_cast<size_t>(y) * w + min_x;
      for (int x = min_x; x <= max_x; ++x, ++i) {
        if ((w0 | w1 | w2) >= 0) {
          std::uint8_t* p = rgb + i * 3;
          if constexpr (mode == Fill::depth) {
            float k = static_cast<float>(key);
            if (k > m_depth[i]) {
              m_depth[i] = k;
              p[0] = color.r, p[1] = color.g, p[2] = color.b;
            }
          } else if constexpr (mode == Fill::decal) {
            p[0] = color.r, p[1] = color.g, p[2] = color.b;
          } else {
            p[0] = static_cast<std::uint8_t>((p[0] + color.r + 1) / 2);
            p[1] = static_cast<std::uint8_t>((p[1] + color.g + 1) / 2);
            p[2] = static_cast<std::uint8_t>((p[2] + color.b + 1) / 2);
          }
        }
        w0 += e0.step_x, w1 += e1.step_x, w2 += e2.step_x;
        if constexpr (mode == Fill::depth) key += kx;
      }
      e0.value += e0.step_y, e1.value += e1.step_y, e2.value += e2.step_y;
      if constexpr (mode == Fill::depth) k_start += ky;
    }
  }

 private:
  Image& m_image;
  std::vector<float> m_depth;  // (height x width), depth keys
};

// ---- shapes ----------------------------------------------------------------------------------

constexpr int k_cylinder_segments = 32;
constexpr int k_capsule_segments = 24;
constexpr int k_sphere_rings = 8, k_sphere_segments = 16;

// Unit circle, k_cylinder_segments points (+ the first again), so shapes need no trigonometry.
template <int n>
const std::array<std::array<double, 2>, n + 1>& unit_circle() {
  static const auto table = [] {
    std::array<std::array<double, 2>, n + 1> t{};
    for (int i = 0; i <= n; ++i) t[i] = {std::cos(2 * k_pi * i / n), std::sin(2 * k_pi * i / n)};
    return t;
  }();
  return table;
}

// Unit sphere, rings from +z (ring 0) to -z (ring k_sphere_rings), each k_sphere_segments + 1 points.
const std::array<std::array<Vec3, k_sphere_segments + 1>, k_sphere_rings + 1>& unit_sphere() {
  static const auto table = [] {
    std::array<std::array<Vec3, k_sphere_segments + 1>, k_sphere_rings + 1> t{};
    const auto& circle = unit_circle<k_sphere_segments>();
    for (int i = 0; i <= k_sphere_rings; ++i) {
      double theta = k_pi * i / k_sphere_rings;
      // Poles exactly on the axis, so the triangles that collapse there are exactly degenerate.
      double s = (i == 0 || i == k_sphere_rings) ? 0.0 : std::sin(theta);
      double c = i == 0 ? 1.0 : i == k_sphere_rings ? -1.0 : std::cos(theta);
      for (int j = 0; j <= k_sphere_segments; ++j) t[i][j] = {s * circle[j][0], s * circle[j][1], c};
    }
    return t;
  }();
  return table;
}

class Painter {
 public:
  Painter(const Camera& camera, Raster& raster) : m_camera(camera), m_raster(raster) {}

  // `outward` only says which side is out (any winding is accepted); the facet's true normal
  // decides culling and shading. Decals are not culled or shaded: they lie on the table top,
  // which both views see from above and which is lit at exactly 1.
  template <Fill mode>
  void triangle(Vec3 a, Vec3 b, Vec3 c, Vec3 outward, Rgb color) {
    Rgb lit = color;
    if constexpr (mode == Fill::depth) {
      Vec3 n = cross(b - a, c - a);
      double len = norm(n);
      if (len == 0) return;
      n = n / len;
      if (dot(n, outward) < 0) n = -n;
      Vec3 to_eye = m_camera.perspective ? m_camera.eye - a : -m_camera.forward;
      if (dot(n, to_eye) <= 0) return;  // back face: a closed shape's front faces cover it
      lit = shade(color, n);
    }
    std::array<Vec3, 4> p_C;
    int n = 3;
    std::array<Vec3, 3> in = {to_camera(m_camera, a), to_camera(m_camera, b), to_camera(m_camera, c)};
    if (m_camera.perspective) {
      n = 0;
      for (int i = 0; i < 3; ++i) {  // Sutherland-Hodgman against z_C = k_near
        Vec3 p = in[i], q = in[(i + 1) % 3];
        bool p_in = p.z >= k_near, q_in = q.z >= k_near;
        if (p_in) p_C[n++] = p;
        if (p_in != q_in) p_C[n++] = p + ((k_near - p.z) / (q.z - p.z)) * (q - p);
      }
      if (n < 3) return;
    } else {
      std::copy(in.begin(), in.end(), p_C.begin());
    }
    std::array<ScreenVertex, 4> s;
    for (int i = 0; i < n; ++i) {
      to_pixel(m_camera, p_C[i], s[i].x, s[i].y);
      s[i].key = m_camera.perspective ? 1.0 / p_C[i].z : -p_C[i].z;
    }
    for (int i = 1; i + 1 < n; ++i) m_raster.fill<mode>(s[0], s[i], s[i + 1], lit);
  }

  // a b c d in order around a planar convex quad.
  template <Fill mode>
  void quad(Vec3 a, Vec3 b, Vec3 c, Vec3 d, Vec3 outward, Rgb color) {
    triangle<mode>(a, b, c, outward, color);
    triangle<mode>(a, c, d, outward, color);
  }

  void box(const Pose& X_WB, Vec3 size, Rgb color) {
    std::array<Vec3, 8> p_W;  // corner i: bit 0 x, bit 1 y, bit 2 z (0 = minus side)
    for (int i = 0; i < 8; ++i)
      p_W[i] = X_WB * Vec3{(i & 1 ? 0.5 : -0.5) * size.x, (i & 2 ? 0.5 : -0.5) * size.y, (i & 4 ? 0.5 : -0.5) * size.z};
    Vec3 ax = rotate(X_WB.q, {1, 0, 0}), ay = rotate(X_WB.q, {0, 1, 0}), az = rotate(X_WB.q, {0, 0, 1});
    quad<Fill::depth>(p_W[0], p_W[2], p_W[6], p_W[4], -ax, color);
    quad<Fill::depth>(p_W[1], p_W[3], p_W[7], p_W[5], ax, color);
    quad<Fill::depth>(p_W[0], p_W[1], p_W[5], p_W[4], -ay, color);
    quad<Fill::depth>(p_W[2], p_W[3], p_W[7], p_W[6], ay, color);
    quad<Fill::depth>(p_W[0], p_W[1], p_W[3], p_W[2], -az, color);
    quad<Fill::depth>(p_W[4], p_W[5], p_W[7], p_W[6], az, color);
  }

  // A zone: its footprint (the top face, flattened onto the table top), blended.
  void zone(const Pose& X_WB, Vec3 size, Rgb color) {
    std::array<Vec3, 4> p_W;
    constexpr std::array<std::array<double, 2>, 4> corners = {{{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}}};
    for (int i = 0; i < 4; ++i) {
      p_W[i] = X_WB * Vec3{corners[i][0] * size.x, corners[i][1] * size.y, 0.5 * size.z};
      p_W[i].z = k_table_top_z;
    }
    quad<Fill::blend>(p_W[0], p_W[1], p_W[2], p_W[3], {0, 0, 1}, color);
  }

  // Centre c, unit axis w with unit u, v completing a right-handed frame; caps at both ends.
  template <int segments>
  void cylinder(Vec3 c, Vec3 u, Vec3 v, Vec3 w, double radius, double height, Rgb color) {
    const auto& circle = unit_circle<segments>();
    Vec3 bottom = c - (height / 2) * w, top = c + (height / 2) * w;
    for (int i = 0; i < segments; ++i) {
      Vec3 r0 = radius * (circle[i][0] * u + circle[i][1] * v);
      Vec3 r1 = radius * (circle[i + 1][0] * u + circle[i + 1][1] * v);
      quad<Fill::depth>(bottom + r0, bottom + r1, top + r1, top + r0, r0 + r1, color);
      triangle<Fill::depth>(top, top + r0, top + r1, w, color);
      triangle<Fill::depth>(bottom, bottom + r1, bottom + r0, -w, color);
    }
  }

  void sphere(Vec3 c, double radius, Rgb color) {
    const auto& s = unit_sphere();
    for (int i = 0; i < k_sphere_rings; ++i)
      for (int j = 0; j < k_sphere_segments; ++j) {
        Vec3 a = c + radius * s[i][j], b = c + radius * s[i][j + 1];
        Vec3 d = c + radius * s[i + 1][j + 1], e = c + radius * s[i + 1][j];
        Vec3 out = s[i][j] + s[i + 1][j + 1];
        triangle<Fill::depth>(a, b, d, out, color);  // degenerate at the poles, and skipped
        triangle<Fill::depth>(a, d, e, out, color);
      }
  }

  void capsule(const RenderCapsule& k) {
    Vec3 axis = k.b - k.a;
    double length = norm(axis);
    if (length > 0) {
      Vec3 w = axis / length;
      Vec3 u = normalized(cross(w, std::abs(w.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0}));
      Vec3 v = cross(w, u);
      cylinder<k_capsule_segments>((k.a + k.b) / 2, u, v, w, k.radius, length, k.color);
      sphere(k.b, k.radius, k.color);
    }
    sphere(k.a, k.radius, k.color);
  }

  void table() {
    Pose X_WT{{(k_table_x0 + k_table_x1) / 2, (k_table_y0 + k_table_y1) / 2, k_table_top_z - k_table_thickness / 2}, {}};
    box(X_WT, {k_table_x1 - k_table_x0, k_table_y1 - k_table_y0, k_table_thickness}, k_table_rgb);
    rect(k_ws_x0, k_ws_y0, k_ws_x1, k_ws_y1, k_workspace_rgb);
    constexpr double h = k_outline_width / 2;
    rect(k_ws_x0 - h, k_ws_y0 - h, k_ws_x0 + h, k_ws_y1 + h, k_outline_rgb);
    rect(k_ws_x1 - h, k_ws_y0 - h, k_ws_x1 + h, k_ws_y1 + h, k_outline_rgb);
    rect(k_ws_x0 - h, k_ws_y0 - h, k_ws_x1 + h, k_ws_y0 + h, k_outline_rgb);
    rect(k_ws_x0 - h, k_ws_y1 - h, k_ws_x1 + h, k_ws_y1 + h, k_outline_rgb);
  }

 private:
  void rect(double x0, double y0, double x1, double y1, Rgb color) {  // on the table top
    constexpr double z = k_table_top_z;
    quad<Fill::decal>({x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}, {0, 0, 1}, color);
  }

  const Camera& m_camera;
  Raster& m_raster;
};

// ---- files -----------------------------------------------------------------------------------

Status write_atomically(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  auto fail = [&](int fd) -> Status {
    int e = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    return Error::environment("cannot write '" + path + "': " + std::strerror(e));
  };
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(-1);
  size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(fd);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) return fail(fd);
  if (::close(fd) != 0) return fail(-1);
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail(-1);
  return ok();
}

}  // namespace

RenderFrame frame_of(const format::Scene& scene) {
  RenderFrame frame;
  for (const auto& o : scene.objects) {
    Pose X_WO{Vec3(o.position), normalized(Quat(o.quaternion))};
    Rgb color = color_rgb(o.color).value_or(k_default_object_rgb);
    if (o.type == "cylinder") {
      frame.cylinders.push_back({X_WO, o.size[0] / 2, o.size[2], color});
    } else {
      // Records are validated, so anything else is a block or a zone; an unknown type is drawn
      // as a block rather than vanishing from the picture.
      frame.boxes.push_back({X_WO, Vec3(o.size), color, o.type == "zone"});
    }
  }
  return frame;
}

Image render(const RenderFrame& frame, View view, int width, int height) {
  Image image;
  if (width <= 0 || height <= 0) return image;
  image.width = width;
  image.height = height;
  image.rgb.resize(static_cast<size_t>(width) * height * 3);
  for (size_t i = 0; i < image.rgb.size(); i += 3) {
    image.rgb[i] = k_background_rgb.r;
    image.rgb[i + 1] = k_background_rgb.g;
    image.rgb[i + 2] = k_background_rgb.b;
  }
  Camera camera = make_camera(view, width, height);
  Raster raster(image);
  Painter painter(camera, raster);
  // Order matters only for the decals: table markings and zones are painted onto the table
  // before any object, so whatever stands on them covers them.
  painter.table();
  for (const auto& b : frame.boxes)
    if (b.zone) painter.zone(b.X_WB, b.size, b.color);
  for (const auto& b : frame.boxes)
    if (!b.zone) painter.box(b.X_WB, b.size, b.color);
  for (const auto& c : frame.cylinders)
    painter.cylinder<k_cylinder_segments>(c.X_WC.p, rotate(c.X_WC.q, {1, 0, 0}), rotate(c.X_WC.q, {0, 1, 0}),
                                          rotate(c.X_WC.q, {0, 0, 1}), c.radius, c.height, c.color);
  for (const auto& k : frame.capsules) painter.capsule(k);
  return image;
}

bool project(View view, int width, int height, Vec3 p_W, double& px, double& py) {
  Camera camera = make_camera(view, width, height);
  Vec3 p_C = to_camera(camera, p_W);
  if (camera.perspective && p_C.z < k_near) return false;
  to_pixel(camera, p_C, px, py);
  return true;
}

Status write_png(const Image& image, const std::string& path) {
  auto bytes = encode_png(image);
  if (!bytes) return Error{bytes.error().kind, "cannot write '" + path + "': " + bytes.error().message, bytes.error().hint};
  return write_atomically(path, bytes.value());
}

Status write_gif(const std::vector<Image>& frames, double frame_delay_sec, const std::string& path) {
  auto bytes = encode_gif(frames, frame_delay_sec);
  if (!bytes) return Error{bytes.error().kind, "cannot write '" + path + "': " + bytes.error().message, bytes.error().hint};
  return write_atomically(path, bytes.value());
}

}  // namespace skl::sim
