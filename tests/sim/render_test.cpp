#include "sim/render.h"

#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/temp_dir.h"

namespace skl::sim {
namespace {

constexpr Rgb k_red{255, 87, 89};     // color_rgb("red")
constexpr Rgb k_blue{78, 121, 167};   // color_rgb("blue")
constexpr Rgb k_green{89, 169, 79};   // color_rgb("green")
constexpr Rgb k_white{245, 245, 245};

RenderBox block(Vec3 centre, Rgb color, double side = 0.04) { return {{centre, {}}, {side, side, side}, color, false}; }

// A red block at (0.5, 0.1) and a blue one at (0.6, -0.2), both 4 cm cubes on the table.
RenderFrame two_blocks() {
  RenderFrame f;
  f.boxes.push_back(block({0.5, 0.1, 0.019}, k_red));
  f.boxes.push_back(block({0.6, -0.2, 0.019}, k_blue));
  return f;
}

Rgb pixel_at(const Image& image, View view, Vec3 p_W) {
  double px = 0, py = 0;
  EXPECT_TRUE(project(view, image.width, image.height, p_W, px, py));
  int x = static_cast<int>(std::floor(px)), y = static_cast<int>(std::floor(py));
  EXPECT_TRUE(x >= 0 && x < image.width && y >= 0 && y < image.height) << "(" << px << ", " << py << ")";
  if (x < 0 || x >= image.width || y < 0 || y >= image.height) return {};
  return image.at(x, y);
}

std::string str(Rgb c) { return "(" + std::to_string(c.r) + ", " + std::to_string(c.g) + ", " + std::to_string(c.b) + ")"; }
bool reddish(Rgb c) { return c.r > c.g + 60 && c.r > c.b + 60; }
bool bluish(Rgb c) { return c.b > c.r + 40 && c.b > c.g + 20; }
Rgb half_over(Rgb top, Rgb under) {
  return {static_cast<unsigned char>((top.r + under.r + 1) / 2), static_cast<unsigned char>((top.g + under.g + 1) / 2),
          static_cast<unsigned char>((top.b + under.b + 1) / 2)};
}

constexpr View k_views[] = {View::top, View::perspective};
const char* name(View v) { return v == View::top ? "top" : "perspective"; }

TEST(RenderImage, HasTheRequestedSize) {
  for (View v : k_views) {
    Image a = render(two_blocks(), v);
    EXPECT_EQ(a.width, 640);
    EXPECT_EQ(a.height, 480);
    EXPECT_EQ(a.rgb.size(), 640u * 480u * 3u);
    Image b = render(two_blocks(), v, 200, 100);
    EXPECT_EQ(b.width, 200);
    EXPECT_EQ(b.height, 100);
    EXPECT_EQ(b.rgb.size(), 200u * 100u * 3u);
    Image empty = render(two_blocks(), v, 0, 10);
    EXPECT_EQ(empty.width, 0);
    EXPECT_TRUE(empty.rgb.empty());
  }
}

TEST(RenderViews, BlocksAppearWhereProjectPutsThem) {
  for (View v : k_views) {
    SCOPED_TRACE(name(v));
    Image image = render(two_blocks(), v);
    Rgb red = pixel_at(image, v, {0.5, 0.1, 0.039});  // top face centres
    Rgb blue = pixel_at(image, v, {0.6, -0.2, 0.039});
    EXPECT_TRUE(reddish(red)) << str(red);
    EXPECT_TRUE(bluish(blue)) << str(blue);
    // Faces pointing straight up show their nominal colour, as does the table top.
    EXPECT_EQ(red, k_red) << str(red);
    EXPECT_EQ(pixel_at(image, v, {0.4, -0.35, -0.001}), k_workspace_rgb);
    EXPECT_EQ(pixel_at(image, v, {0.3, 0.3, -0.001}), k_workspace_rgb);
    EXPECT_EQ(pixel_at(image, v, {0.78, 0.52, -0.001}), k_table_rgb);
    EXPECT_EQ(pixel_at(image, v, {0.25, 0.0, -0.001}), k_outline_rgb);
    // The same frame without the blocks is table where they stood.
    Image bare = render({}, v);
    EXPECT_EQ(pixel_at(bare, v, {0.5, 0.1, 0.039}), k_workspace_rgb);
  }
}

TEST(RenderViews, OrientationIsTheViewersFacingTheRobot) {
  // Both views: +y to the right; top view: the robot side (x = 0.25) at the top.
  for (View v : k_views) {
    SCOPED_TRACE(name(v));
    double lx, ly, rx, ry, bx, by, fx, fy;
    ASSERT_TRUE(project(v, 640, 480, {0.5, -0.5, 0}, lx, ly));
    ASSERT_TRUE(project(v, 640, 480, {0.5, 0.5, 0}, rx, ry));
    ASSERT_TRUE(project(v, 640, 480, {0.25, 0, 0}, bx, by));
    ASSERT_TRUE(project(v, 640, 480, {0.75, 0, 0}, fx, fy));
    EXPECT_LT(lx, rx);
    EXPECT_LT(by, fy);  // the back edge is higher up the picture
    // The whole workspace is in the picture.
    for (double x : {0.25, 0.75})
      for (double y : {-0.5, 0.5}) {
        double px, py;
        ASSERT_TRUE(project(v, 640, 480, {x, y, 0}, px, py));
        EXPECT_TRUE(px > 0 && px < 640 && py > 0 && py < 480) << x << " " << y << " -> " << px << " " << py;
      }
  }
  double px, py;
  ASSERT_TRUE(project(View::top, 640, 480, {0.5, 0, 0}, px, py));
  EXPECT_NEAR(px, 320, 1e-9);
  // The perspective view shows the robot's base column at the origin, and the tool working
  // up to 40 cm above the workspace.
  for (Vec3 p : {Vec3{0, 0, 0.2}, Vec3{0.25, 0, 0.4}, Vec3{0.5, 0.4, 0.4}}) {
    ASSERT_TRUE(project(View::perspective, 640, 480, p, px, py));
    EXPECT_TRUE(px > 0 && px < 640 && py > 0 && py < 480) << px << " " << py;
  }
}

TEST(RenderPerspective, FacesOfABoxHaveDifferentBrightness) {
  RenderFrame f;
  f.boxes.push_back({{{0.5, 0.25, 0.05}, {}}, {0.1, 0.1, 0.1}, k_white, false});
  Image image = render(f, View::perspective);
  Rgb top = pixel_at(image, View::perspective, {0.5, 0.25, 0.1});
  Rgb front = pixel_at(image, View::perspective, {0.55, 0.25, 0.05});  // +x, facing the camera
  Rgb side = pixel_at(image, View::perspective, {0.5, 0.2, 0.05});     // -y, seen from y = 0
  EXPECT_EQ(top, k_white);
  EXPECT_GT(top.r, front.r + 20) << str(top) << " " << str(front);
  EXPECT_GT(std::abs(front.r - side.r), 10) << str(front) << " " << str(side);
  EXPECT_GT(side.r, 40);  // lit by the ambient light, not black
}

TEST(RenderPerspective, ZBufferHidesABoxBehindATallerOne) {
  RenderBox wall{{{0.62, 0, 0.15}, {}}, {0.06, 0.2, 0.3}, k_white, false};  // between camera and blue box
  RenderBox hidden = block({0.35, 0, 0.02}, k_blue);
  for (bool hidden_first : {true, false}) {
    SCOPED_TRACE(hidden_first ? "hidden box drawn first" : "hidden box drawn last");
    RenderFrame f;
    if (hidden_first) f.boxes = {hidden, wall};
    else f.boxes = {wall, hidden};
    Image image = render(f, View::perspective);
    Rgb seen = pixel_at(image, View::perspective, {0.35, 0, 0.04});
    EXPECT_FALSE(bluish(seen)) << str(seen);
    EXPECT_EQ(seen.r, seen.b) << str(seen);  // the white wall, shaded
    // Without the wall the blue box is right there.
    RenderFrame alone;
    alone.boxes = {hidden};
    EXPECT_TRUE(bluish(pixel_at(render(alone, View::perspective), View::perspective, {0.35, 0, 0.04})));
  }
}

TEST(RenderZone, IsHalfItsColourOverTheTableAndHidesNothing) {
  RenderFrame f;
  f.boxes.push_back({{{0.45, -0.3, 0.0005}, {}}, {0.12, 0.12, 0.001}, k_green, true});
  f.boxes.push_back(block({0.47, -0.3, 0.019}, k_red, 0.03));  // standing in the zone
  for (View v : k_views) {
    SCOPED_TRACE(name(v));
    Image image = render(f, v);
    Rgb zone = pixel_at(image, v, {0.42, -0.33, 0});
    EXPECT_EQ(zone, half_over(k_green, k_workspace_rgb)) << str(zone);
    EXPECT_EQ(pixel_at(image, v, {0.47, -0.3, 0.034}), k_red);
    EXPECT_EQ(pixel_at(image, v, {0.45, -0.45, 0}), k_workspace_rgb);  // outside the zone
  }
}

TEST(RenderShapes, CylindersCapsulesAndSceneFrames) {
  format::Scene scene;
  format::SceneObject cyl;
  cyl.id = "c";
  cyl.type = "cylinder";
  cyl.color = "blue";
  cyl.size = {0.06, 0.06, 0.08};
  cyl.position = {0.4, 0.2, 0.04};
  scene.objects.push_back(cyl);
  format::SceneObject b;
  b.id = "b";
  b.type = "block";
  b.color = "no-such-colour";
  b.size = {0.04, 0.04, 0.04};
  b.position = {0.6, 0.3, 0.02};
  b.quaternion = {0, 0, std::sin(0.3), std::cos(0.3)};
  scene.objects.push_back(b);
  format::SceneObject z;
  z.id = "z";
  z.type = "zone";
  z.color = "green";
  z.size = {0.1, 0.1, 0.001};
  z.position = {0.6, -0.3, 0};
  scene.objects.push_back(z);

  RenderFrame f = frame_of(scene);
  ASSERT_EQ(f.cylinders.size(), 1u);
  EXPECT_DOUBLE_EQ(f.cylinders[0].radius, 0.03);
  EXPECT_DOUBLE_EQ(f.cylinders[0].height, 0.08);
  EXPECT_EQ(f.cylinders[0].color, k_blue);
  ASSERT_EQ(f.boxes.size(), 2u);
  EXPECT_FALSE(f.boxes[0].zone);
  EXPECT_EQ(f.boxes[0].color, k_default_object_rgb);
  EXPECT_TRUE(f.boxes[1].zone);
  EXPECT_EQ(f.boxes[1].color, k_green);

  f.capsules.push_back({{0.3, -0.1, 0.15}, {0.45, -0.1, 0.15}, 0.02, k_red});
  for (View v : k_views) {
    SCOPED_TRACE(name(v));
    Image image = render(f, v);
    EXPECT_EQ(pixel_at(image, v, {0.4, 0.2, 0.08}), k_blue);  // the cylinder's top cap
    EXPECT_TRUE(bluish(pixel_at(image, v, {0.41, 0.21, 0.0})));  // inside its foot: covered
    EXPECT_EQ(pixel_at(image, v, {0.6, 0.3, 0.04}), k_default_object_rgb);
    EXPECT_EQ(pixel_at(image, v, {0.6, -0.3, 0}), half_over(k_green, k_workspace_rgb));
    EXPECT_TRUE(reddish(pixel_at(image, v, {0.38, -0.1, 0.17})));  // the capsule's upper side
    EXPECT_TRUE(reddish(pixel_at(image, v, {0.3, -0.1, 0.17})));   // its end sphere
  }
}

TEST(RenderProject, BehindThePerspectiveCameraIsFalse) {
  double px, py;
  EXPECT_FALSE(project(View::perspective, 640, 480, {3, 0, 0.9}, px, py));
  EXPECT_TRUE(project(View::perspective, 640, 480, {0.5, 0, 0.1}, px, py));
  EXPECT_NEAR(px, 320, 1e-9);  // the camera looks just above the workspace middle
  EXPECT_NEAR(py, 240, 1e-9);
  EXPECT_TRUE(project(View::top, 640, 480, {0.5, 0, 5}, px, py));
}

// ---- files -----------------------------------------------------------------------------------

Image read_png(const std::string& path) {
  png_image im{};
  im.version = PNG_IMAGE_VERSION;
  Image out;
  if (!png_image_begin_read_from_file(&im, path.c_str())) return out;
  im.format = PNG_FORMAT_RGB;
  std::vector<std::uint8_t> rgb(PNG_IMAGE_SIZE(im));
  if (!png_image_finish_read(&im, nullptr, rgb.data(), 0, nullptr)) return out;
  out.width = static_cast<int>(im.width);
  out.height = static_cast<int>(im.height);
  out.rgb = std::move(rgb);
  return out;
}

bool no_temp_files(const std::string& dir) {
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) return false;
  return true;
}

TEST(WritePng, ReadsBackWithTheSamePixels) {
  testing::TempDir tmp("skl-render");
  Image image = render(two_blocks(), View::perspective, 320, 240);
  std::string path = tmp / "frame.png";
  auto st = write_png(image, path);
  ASSERT_TRUE(st) << st.error().message;
  Image back = read_png(path);
  EXPECT_EQ(back.width, 320);
  EXPECT_EQ(back.height, 240);
  EXPECT_TRUE(back.rgb == image.rgb);
  EXPECT_TRUE(no_temp_files(tmp.path()));
  // Overwriting replaces the file.
  Image top = render(two_blocks(), View::top, 64, 48);
  ASSERT_TRUE(write_png(top, path));
  EXPECT_TRUE(read_png(path).rgb == top.rgb);
}

TEST(WritePng, ErrorsNameThePath) {
  testing::TempDir tmp("skl-render");
  std::string path = tmp / "missing-dir/frame.png";
  auto st = write_png(render({}, View::top, 32, 24), path);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().kind, ErrorKind::environment);
  EXPECT_NE(st.error().message.find(path), std::string::npos) << st.error().message;
  EXPECT_NE(st.error().message.find("No such file"), std::string::npos) << st.error().message;
  auto empty = write_png(Image{}, tmp / "empty.png");
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().kind, ErrorKind::invalid);
  EXPECT_FALSE(std::filesystem::exists(tmp / "empty.png"));
  EXPECT_TRUE(no_temp_files(tmp.path()));
}

std::vector<Image> moving_block(int n, int width, int height) {
  std::vector<Image> frames;
  for (int i = 0; i < n; ++i) {
    RenderFrame f = two_blocks();
    f.boxes[0].X_WB.p.y = -0.3 + 0.1 * i;
    f.capsules.push_back({{0.0, 0.0, 0.0}, {0.3, -0.1 + 0.05 * i, 0.25}, 0.03, {120, 120, 130}});
    frames.push_back(render(f, View::perspective, width, height));
  }
  return frames;
}

std::uint16_t u16_at(const std::string& s, size_t i) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(s[i]) | (static_cast<unsigned char>(s[i + 1]) << 8));
}

TEST(WriteGif, HeaderScreenSizeAndDeterminism) {
  testing::TempDir tmp("skl-render");
  auto frames = moving_block(3, 160, 120);
  std::string path = tmp / "a.gif";
  auto st = write_gif(frames, 0.1, path);
  ASSERT_TRUE(st) << st.error().message;
  std::string bytes = testing::read_file(path);
  ASSERT_GT(bytes.size(), 13u + 3u * 256u);
  EXPECT_EQ(bytes.substr(0, 6), "GIF89a");
  EXPECT_EQ(u16_at(bytes, 6), 160);
  EXPECT_EQ(u16_at(bytes, 8), 120);
  EXPECT_NE(bytes.find("NETSCAPE2.0"), std::string::npos);
  EXPECT_EQ(bytes.back(), '\x3b');
  // The first Graphic Control Extension carries the delay in 1/100 s.
  size_t gce = bytes.find("\x21\xf9\x04");
  ASSERT_NE(gce, std::string::npos);
  EXPECT_EQ(u16_at(bytes, gce + 4), 10);
  ASSERT_TRUE(write_gif(frames, 0.1, tmp / "b.gif"));
  EXPECT_EQ(testing::read_file(tmp / "b.gif"), bytes);
  EXPECT_TRUE(no_temp_files(tmp.path()));
}

TEST(WriteGif, Rejections) {
  testing::TempDir tmp("skl-render");
  auto frames = moving_block(2, 64, 48);
  frames.push_back(render({}, View::top, 32, 24));
  auto st = write_gif(frames, 0.1, tmp / "x.gif");
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().kind, ErrorKind::invalid);
  EXPECT_FALSE(write_gif({}, 0.1, tmp / "x.gif"));
  auto missing = write_gif(moving_block(1, 32, 24), 0.1, tmp / "nope/x.gif");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().kind, ErrorKind::environment);
  EXPECT_FALSE(std::filesystem::exists(tmp / "x.gif"));
}

bool pil_available() { return std::system("/usr/bin/python3 -c 'import PIL' >/dev/null 2>&1") == 0; }

struct Decoded {
  std::string error;  // empty when PIL decoded the file
  int frames = 0, width = 0, height = 0;
  std::string rgb;  // (frames x height x width x 3)
};

// Decodes a GIF with Debian's PIL, an independent decoder.
Decoded decode_with_pil(const testing::TempDir& tmp, const std::string& gif) {
  testing::write_file(tmp / "decode.py",
                      "import sys\n"
                      "from PIL import Image\n"
                      "im = Image.open(sys.argv[1])\n"
                      "out = open(sys.argv[2], 'wb')\n"
                      "for i in range(im.n_frames):\n"
                      "    im.seek(i)\n"
                      "    out.write(im.convert('RGB').tobytes())\n"
                      "print(im.n_frames, im.size[0], im.size[1])\n");
  auto r = testing::run_command("/usr/bin/python3 " + testing::shell_quote(tmp / "decode.py") + " " +
                                testing::shell_quote(gif) + " " + testing::shell_quote(tmp / "rgb.bin") + " 2>&1");
  Decoded d;
  if (r.exit_code != 0) {
    d.error = r.output;
    return d;
  }
  std::istringstream(r.output) >> d.frames >> d.width >> d.height;
  d.rgb = testing::read_file(tmp / "rgb.bin");
  return d;
}

TEST(WriteGif, PilDecodesEveryFrameExactly) {
  testing::TempDir tmp("skl-render");
  auto frames = moving_block(4, 200, 150);
  std::string gif = tmp / "anim.gif";
  ASSERT_TRUE(write_gif(frames, 0.05, gif));
  if (!pil_available()) GTEST_SKIP() << "needs /usr/bin/python3 with PIL (apt-get install python3-pil)";
  Decoded d = decode_with_pil(tmp, gif);
  ASSERT_EQ(d.error, "");
  EXPECT_EQ(d.frames, 4);
  EXPECT_EQ(d.width, 200);
  EXPECT_EQ(d.height, 150);
  const std::string& rgb = d.rgb;
  // Flat-shaded frames have few colours: the palette holds them all and nothing changes.
  std::string expected;
  for (const auto& f : frames) expected.append(f.rgb.begin(), f.rgb.end());
  ASSERT_EQ(rgb.size(), expected.size());
  EXPECT_TRUE(rgb == expected);
}

TEST(WriteGif, PilDecodesNoiseExactly) {
  // Noise barely compresses: many LZW clears, every code width, and each palette size's
  // minimum code size (2 colours -> 2 bits, 17 -> 5, 256 -> 8).
  constexpr unsigned k_seed = 20240611;
  std::mt19937 rng(k_seed);
  testing::TempDir tmp("skl-render");
  if (!pil_available()) GTEST_SKIP() << "needs /usr/bin/python3 with PIL (apt-get install python3-pil)";
  for (int n_colors : {2, 17, 256}) {
    SCOPED_TRACE(std::to_string(n_colors) + " colours, seed " + std::to_string(k_seed));
    std::vector<Image> frames(2);
    for (Image& f : frames) {
      f.width = 123;
      f.height = 77;
      f.rgb.resize(123 * 77 * 3);
      for (size_t i = 0; i < f.rgb.size(); i += 3) {
        unsigned c = rng() % n_colors;
        f.rgb[i] = static_cast<std::uint8_t>(c), f.rgb[i + 1] = static_cast<std::uint8_t>(255 - c), f.rgb[i + 2] = 7;
      }
    }
    std::string gif = tmp / ("noise" + std::to_string(n_colors) + ".gif");
    ASSERT_TRUE(write_gif(frames, 0.1, gif));
    Decoded d = decode_with_pil(tmp, gif);
    ASSERT_EQ(d.error, "");
    EXPECT_EQ(d.frames, 2);
    EXPECT_TRUE(d.rgb == std::string(frames[0].rgb.begin(), frames[0].rgb.end()) +
                             std::string(frames[1].rgb.begin(), frames[1].rgb.end()));
  }
}

TEST(WriteGif, PilDecodesAQuantisedPictureClosely) {
  // 65536 colours (two gradients and a noise-like pattern) force the median cut and, with
  // little repetition, many LZW clears and every code size up to 12 bits.
  Image a;
  a.width = 256;
  a.height = 256;
  a.rgb.resize(256 * 256 * 3);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) {
      auto* p = &a.rgb[(static_cast<size_t>(y) * 256 + x) * 3];
      p[0] = static_cast<std::uint8_t>(x);
      p[1] = static_cast<std::uint8_t>(y);
      p[2] = static_cast<std::uint8_t>((x * 7 + y * 13) & 0xff);
    }
  Image b = a;
  for (int i = 0; i < 64; ++i) b.rgb[(static_cast<size_t>(100) * 256 + 50 + i) * 3] = 0;  // a short line changes
  testing::TempDir tmp("skl-render");
  std::string gif = tmp / "q.gif";
  ASSERT_TRUE(write_gif({a, b}, 0.2, gif));
  if (!pil_available()) GTEST_SKIP() << "needs /usr/bin/python3 with PIL (apt-get install python3-pil)";
  Decoded d = decode_with_pil(tmp, gif);
  ASSERT_EQ(d.error, "");
  EXPECT_EQ(d.frames, 2);
  EXPECT_EQ(d.width, 256);
  EXPECT_EQ(d.height, 256);
  const std::string& rgb = d.rgb;
  ASSERT_EQ(rgb.size(), 2 * a.rgb.size());
  double sum_error = 0;
  int max_error = 0;
  for (int f = 0; f < 2; ++f) {
    const Image& src = f == 0 ? a : b;
    for (size_t i = 0; i < src.rgb.size(); ++i) {
      int e = std::abs(static_cast<unsigned char>(rgb[f * src.rgb.size() + i]) - src.rgb[i]);
      sum_error += e;
      max_error = std::max(max_error, e);
    }
  }
  EXPECT_LT(sum_error / (2.0 * a.rgb.size()), 12.0);  // mean error per channel
  EXPECT_LT(max_error, 48);
}

}  // namespace
}  // namespace skl::sim
