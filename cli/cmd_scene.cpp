// skl scene new|show|render: make a scene from a compact spec, say what a scene holds, draw it.
// Works inside or outside a skl repository: scenes are plain files here.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/teach.h"
#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "sim/arm.h"
#include "sim/math.h"
#include "sim/relations.h"
#include "sim/render.h"
#include "sim/scene_spec.h"

namespace skl::cli {
namespace {

namespace fs = std::filesystem;

struct SceneOptions {
  std::string spec, file, out, name, view = "top";
  std::uint64_t seed = 0;
  int width = 640, height = 480;
  bool json = false, force = false;
};

std::string quoted(const std::string& path) { return "'" + path + "'"; }

// Temp file next to `path`, fsync, then link (refuses an existing file, atomically) or rename
// (--force), and fsync of the directory.
Status write_file_atomically(const std::string& path, const std::string& content, bool overwrite) {
  fs::path target(path);
  std::string dir = target.has_parent_path() ? target.parent_path().string() : ".";
  std::string tmp = dir + "/." + target.filename().string() + ".skl-tmp-XXXXXX";
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) return Error::environment("cannot write " + quoted(path) + ": " + std::strerror(errno));
  auto fail = [&](const char* what) {
    int err = errno;
    ::unlink(tmp.c_str());
    return Error::environment(std::string("cannot ") + what + " " + quoted(path) + ": " + std::strerror(err));
  };
  for (size_t off = 0; off < content.size();) {
    ssize_t n = ::write(fd, content.data() + off, content.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return fail("write");
    }
    off += static_cast<size_t>(n);
  }
  ::fchmod(fd, 0644);
  if (::fsync(fd) != 0) {
    ::close(fd);
    return fail("write");
  }
  ::close(fd);
  if (overwrite) {
    if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("write");
  } else {
    if (::link(tmp.c_str(), path.c_str()) != 0) {
      if (errno == EEXIST) {
        ::unlink(tmp.c_str());
        return Error::invalid(quoted(path) + " already exists", "use --force to overwrite it, or choose another --out");
      }
      return fail("write");
    }
    ::unlink(tmp.c_str());
  }
  if (int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return ok();
}

Result<format::Scene> read_scene(const std::string& path) {
  std::error_code ec;
  if (path != "-" && !fs::exists(path, ec))
    return Error::not_found("no scene file " + quoted(path), "make one with 'skl scene new \"3 red blocks\" --out " + path + "'");
  SKL_TRY(std::string text, read_input_file(path));
  std::string source = path == "-" ? "<stdin>" : path;
  SKL_TRY(format::Json j, format::parse_json(text, source));
  return format::scene_from_json(j, source);
}

// 0.0975 m → "9.75", 0.04 → "4", 0.001 → "0.1" (cm, at most two decimals).
std::string cm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", m * 100);
  std::string s = buf;
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}

std::string fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);  // no "-0.000"
  return s;
}

std::string pad(const std::string& s, size_t w) { return s.size() >= w ? s : s + std::string(w - s.size(), ' '); }

int run_scene_new(const SceneOptions& o) {
  if (!o.name.empty())
    if (auto st = format::check_scene_name(o.name); !st) return report(st.error());
  std::error_code ec;
  if (!o.out.empty() && !o.force && fs::exists(fs::symlink_status(o.out, ec)))
    return report(Error::invalid(quoted(o.out) + " already exists", "use --force to overwrite it, or choose another --out"));
  auto scene = sim::scene_from_spec(o.spec, o.seed);
  if (!scene) return report(scene.error());
  scene->name = o.name;
  std::string text = format::canonical(format::to_json(*scene));
  std::string summary = std::to_string(scene->objects.size()) + " object" + (scene->objects.size() == 1 ? "" : "s") +
                        " (seed " + std::to_string(o.seed) + ")";
  if (o.out.empty()) {
    out_data(text);  // the scene file's text, exactly
    note("made " + summary);
    return 0;
  }
  if (auto st = write_file_atomically(o.out, text, o.force); !st) return report(st.error());
  if (o.json)
    out_json({{"path", o.out}, {"objects", scene->objects.size()}, {"seed", o.seed},
              {"name", o.name.empty() ? format::Json(nullptr) : format::Json(o.name)}});
  note("wrote " + o.out + ": " + summary);
  return 0;
}

int run_scene_show(const SceneOptions& o) {
  auto scene = read_scene(o.file);
  if (!scene) return report(scene.error());
  auto rels = sim::relations_of(*scene);
  if (o.json) {
    format::Json arr = format::Json::array();
    for (const auto& r : rels) arr.push_back({{"kind", r.kind}, {"a", r.a}, {"b", r.b}, {"distance", r.distance}});
    format::Json j = format::to_json(*scene);
    out_json({{"name", scene->name.empty() ? format::Json(nullptr) : format::Json(scene->name)},
              {"objects", j.at("objects")},
              {"relations", arr}});
    return 0;
  }
  size_t n = scene->objects.size();
  std::string text = (scene->name.empty() ? std::string("scene") : "scene " + scene->name) + ": " + std::to_string(n) +
                     " object" + (n == 1 ? "" : "s") + "\n";
  if (n) {
    std::vector<std::vector<std::string>> rows = {{"ID", "TYPE", "COLOUR", "SIZE (cm)", "POSITION (m)", "YAW (deg)"}};
    for (const auto& ob : scene->objects) {
      double yaw = sim::deg(sim::yaw_of(sim::normalized(sim::Quat(ob.quaternion))));
      rows.push_back({ob.id, ob.type, ob.color.empty() ? "-" : ob.color,
                      cm(ob.size[0]) + " x " + cm(ob.size[1]) + " x " + cm(ob.size[2]),
                      fixed(ob.position[0], 3) + " " + fixed(ob.position[1], 3) + " " + fixed(ob.position[2], 3),
                      fixed(yaw, 1)});
    }
    std::vector<size_t> w(rows[0].size(), 0);
    for (const auto& r : rows)
      for (size_t c = 0; c < r.size(); ++c) w[c] = std::max(w[c], r[c].size());
    for (size_t i = 0; i < rows.size(); ++i) {
      std::string line;
      for (size_t c = 0; c < rows[i].size(); ++c) line += c + 1 < rows[i].size() ? pad(rows[i][c], w[c] + 2) : rows[i][c];
      text += (i == 0 ? colored(line, "\033[1m", globals().color_out) : line) + "\n";
    }
  }
  if (rels.empty()) {
    text += "relations: none\n";
  } else {
    text += "relations:\n";
    for (const auto& r : rels) text += "  " + sim::describe(r, *scene) + "\n";
  }
  out(text);
  return 0;
}

// skl scene save NAME: the open teaching session's current final scene, for later tasks.
int run_scene_save(const SceneOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto s = engine::load_session(*repo);
  if (!s) return report(s.error());
  if (s->turns.empty()) return report(Error::invalid("session " + s->id + " has no turn yet"));
  const engine::Turn& t = s->turns.back();
  auto c = engine::save_scene(*repo, o.name, t.current().rollout.final_scene);
  if (!c) return report(c.error());
  print_warnings(*repo);
  if (o.json) {
    out_json(format::Json{{"commit", c->commit}, {"subject", c->subject}, {"scene", o.name},
                          {"path", format::scene_path(o.name)}, {"session", s->id}, {"turn", t.number}});
    return 0;
  }
  out("[" + short_oid(c->commit, 7) + "] " + c->subject + "\n");
  note("the final scene of turn " + std::to_string(t.number) + " of session " + s->id + "; use it with --scene " + o.name);
  return 0;
}

int run_scene_render(const SceneOptions& o) {
  auto scene = read_scene(o.file);
  if (!scene) return report(scene.error());
  sim::View view = o.view == "perspective" ? sim::View::perspective : sim::View::top;
  sim::RenderFrame frame = sim::frame_of(*scene);
  auto arm = sim::arm_capsules(sim::home_joints());
  frame.capsules.insert(frame.capsules.end(), arm.begin(), arm.end());
  sim::Image image = sim::render(frame, view, o.width, o.height);
  if (auto st = sim::write_png(image, o.out); !st) return report(st.error());
  note("wrote " + o.out + " (" + std::to_string(o.width) + "x" + std::to_string(o.height) + ", " + o.view + " view)");
  return 0;
}

}  // namespace

void setup_scene(CLI::App& app) {
  auto* scene = app.add_subcommand("scene", "Make a scene from a compact spec, show what a scene holds, draw it");
  scene->require_subcommand(1);
  scene->footer(
      "Scenes are plain JSON files (as scenes/*.json); these commands need no repository.\n"
      "Examples:\n"
      "  skl scene new \"4 blue blocks, 1 red block, 1 zone\" --seed 3 --out table.json\n"
      "  skl scene show table.json\n"
      "  skl scene render table.json --out table.png --view perspective");

  auto no = std::make_shared<SceneOptions>();
  auto* nw = add_command(*scene, "new", "Make a scene from a spec such as \"4 blue blocks, 1 red block, 1 zone\"", no,
                         run_scene_new);
  nw->add_option("SPEC", no->spec, "What the scene holds (the words below)")->required()->check(utf8_text());
  nw->add_option("--seed", no->seed, "Where the objects go: the same spec and seed give the same scene (default: 0)")
      ->type_name("N")
      ->transform(CLI::Validator(
          [](std::string& v) -> std::string {
            const std::string max = "18446744073709551615";  // 2^64 - 1: no wrap-around, no saturation
            bool digits = !v.empty() && v.find_first_not_of("0123456789") == std::string::npos;
            std::string trimmed = digits ? v.substr(std::min(v.find_first_not_of('0'), v.size() - 1)) : v;
            if (digits && (trimmed.size() < max.size() || (trimmed.size() == max.size() && trimmed <= max))) {
              v = trimmed;  // "010" is ten, not CLI11's octal eight
              return {};
            }
            return "expected a number from 0 to " + max + ", got '" + v + "'";
          },
          ""));
  nw->add_option("-o,--out", no->out, "Write the scene to FILE instead of stdout (refuses an existing FILE)")->type_name("FILE");
  nw->add_option("--name", no->name, "The scene's name (letters, digits, '_', '-', '.'; default: none)")->type_name("NAME");
  nw->add_flag("-f,--force", no->force, "Overwrite an existing --out FILE");
  nw->add_flag("--json", no->json, "With --out, print the path, object count, seed and name as JSON");
  nw->footer(sim::spec_help() +
             "Examples:\n"
             "  skl scene new \"4 blue blocks, 1 red block, 2 small green cubes, 1 zone, 1 beam\"\n"
             "  skl scene new \"a red block and two blue cylinders\" --seed 7 --name pair --out pair.json");

  auto so = std::make_shared<SceneOptions>();
  auto* show = add_command(*scene, "show", "List a scene's objects and the relations between them", so, run_scene_show);
  show->add_option("FILE", so->file, "The scene file ('-' = stdin)")->required();
  show->add_flag("--json", so->json, "Print name, objects and relations (kind, a, b, distance in m) as JSON");
  show->footer(
      "Relations: 'on' (resting on, within 5 mm), 'in' (centre inside a zone, resting at table level or on\n"
      "something in it), 'next_to' (same level, footprints at most 2 cm apart).\n"
      "Example:\n"
      "  skl scene show table.json");

  auto ro = std::make_shared<SceneOptions>();
  auto* render = add_command(*scene, "render", "Draw a scene and the arm at its home pose to a PNG file", ro, run_scene_render);
  render->add_option("FILE", ro->file, "The scene file ('-' = stdin)")->required();
  render->add_option("-o,--out", ro->out, "The PNG file to write (replaced if it exists)")->type_name("PNG")->required();
  render->add_option("--view", ro->view, "top or perspective (default: top)")
      ->type_name("VIEW")
      ->check(CLI::IsMember({"top", "perspective"}));
  render->add_option("--width", ro->width, "Picture width in pixels, 16 to 4096 (default: 640)")
      ->type_name("W")
      ->check(CLI::Range(16, 4096));
  render->add_option("--height", ro->height, "Picture height in pixels, 16 to 4096 (default: 480)")
      ->type_name("H")
      ->check(CLI::Range(16, 4096));
  render->footer(
      "Example:\n"
      "  skl scene new \"3 red blocks, 1 zone\" | skl scene render - --out table.png --view perspective");

  auto sv = std::make_shared<SceneOptions>();
  auto* save = add_command(*scene, "save", "Save the teaching session's current final scene as scenes/NAME.json (one commit)", sv,
                           run_scene_save);
  save->add_option("NAME", sv->name, "The scene's name (letters, digits, '_', '-', '.')")->required();
  save->add_flag("--json", sv->json, "Print the commit and the path as JSON");
  save->footer("Example (during a session):\n  skl scene save lined_up && skl teach stack --task \"…\" --scene lined_up");
}

}  // namespace skl::cli
