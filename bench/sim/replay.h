// "Same treatment" (bench/sim/README.md): a rollout of skl's own product path — its UR5-like
// arm, position-controlled, whose seven links and held cube push the scene — recorded by
// skl_bench and replayed in another engine, so every engine moves the same arm the same way
// through the same cubes and is timed on that.
//
// A recording holds the cubes' initial centres, skl's final centres, the links as cylinders
// (radius, half length along the link's z axis: skl's contact model makes each link a 12-sided
// prism of that radius and length, sim/contact.h) and one frame per millisecond: the pose of
// every link and which cube the cup holds (-1: none). An engine implements ReplayWorld and calls
// replay_main; at each of its steps the links are where the frame at the end of the step puts
// them (as a motion planner's setpoints), a cube is welded to the cup link at the step where the
// recording first holds it and let go at the step where it stops holding it. The replay runs open
// loop: skl's guarded descents stopped where skl's contacts said, and the recording carries those
// stops. Plain C++, no engine headers.
//
// File format (version 1): a text line "skl-arm-replay 1", a text line
// "task T objects N placed P dt D links L frames F", then little-endian IEEE doubles: the N
// initial centres (x y z), the N final centres, L pairs (radius, half length), and F frames of
// (held, then L times x y z qw qx qy qz).
#pragma once

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "workload.h"

namespace skl_bench {

struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};
struct LinkPose {
  Vec3 p;  // centre of the link's cylinder, W
  Quat q;  // R_WL: the cylinder's axis is the link frame's z
};

struct Recording {
  std::string task;  // pick, tower, stack10
  int placed = 0;    // pick-and-places in the rollout (1, 3, 10)
  double dt = 1e-3;  // s between frames; frame k is at t = k dt
  std::vector<Vec3> initial, final;  // cube centres at t = 0 and at the end of skl's rollout
  std::vector<double> radius, half_length;  // per link
  struct Frame {
    int held = -1;
    std::vector<LinkPose> links;
  };
  std::vector<Frame> frames;

  int objects() const { return static_cast<int>(initial.size()); }
  int links() const { return static_cast<int>(radius.size()); }
  double duration() const { return frames.empty() ? 0.0 : dt * static_cast<double>(frames.size() - 1); }
};

inline constexpr const char* k_recording_magic = "skl-arm-replay 1";

// Writes `rec` to `path`; throws std::runtime_error with the path and the reason.
inline void write_recording(const std::string& path, const Recording& rec) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "wb"), std::fclose);
  if (!f) throw std::runtime_error(path + ": " + std::strerror(errno));
  std::fprintf(f.get(), "%s\ntask %s objects %d placed %d dt %.17g links %d frames %zu\n", k_recording_magic,
               rec.task.c_str(), rec.objects(), rec.placed, rec.dt, rec.links(), rec.frames.size());
  std::vector<double> out;
  for (const auto* v : {&rec.initial, &rec.final})
    for (const Vec3& p : *v) out.insert(out.end(), {p.x, p.y, p.z});
  for (int k = 0; k < rec.links(); ++k) out.insert(out.end(), {rec.radius[k], rec.half_length[k]});
  for (const auto& fr : rec.frames) {
    out.push_back(fr.held);
    for (const LinkPose& l : fr.links) out.insert(out.end(), {l.p.x, l.p.y, l.p.z, l.q.w, l.q.x, l.q.y, l.q.z});
  }
  if (std::fwrite(out.data(), sizeof(double), out.size(), f.get()) != out.size() || std::fflush(f.get()) != 0)
    throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
}

// Reads a recording; anything malformed (another magic, a header that is not exactly the one
// above, counts out of range, a file shorter or longer than its header says, non-finite numbers,
// positions beyond 10 m, links larger than 1 m, rotations that are not unit quaternions, a held
// index out of range) throws std::runtime_error naming the path. The file's size is checked
// against the header before anything is allocated.
inline Recording read_recording(const std::string& path) {
  static_assert(std::endian::native == std::endian::little, "recordings are little-endian doubles");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!f) throw std::runtime_error(path + ": " + std::strerror(errno));
  auto bad = [&](const std::string& why) { return std::runtime_error(path + ": not a bench/sim recording: " + why); };
  char line[256] = "";
  if (!std::fgets(line, sizeof line, f.get()) || std::string(line) != std::string(k_recording_magic) + "\n")
    throw bad("it does not start with '" + std::string(k_recording_magic) + "'");
  if (!std::fgets(line, sizeof line, f.get())) throw bad("no header line");
  // "task T objects N placed P dt D links L frames F\n", every number checked with strtol/strtod.
  Recording rec;
  long n = 0, links = 0, frames = 0, placed = 0;
  {
    std::string h(line);
    auto word = [&](size_t& at) {
      size_t b = h.find_first_not_of(' ', at), e = h.find_first_of(" \n", b == std::string::npos ? at : b);
      if (b == std::string::npos || e == std::string::npos) throw bad("a short header line");
      at = e;
      return h.substr(b, e - b);
    };
    auto integer = [&](const std::string& w, long lo, long hi) {
      char* end = nullptr;
      errno = 0;
      long v = std::strtol(w.c_str(), &end, 10);
      if (errno != 0 || end == w.c_str() || *end != '\0' || v < lo || v > hi) throw bad("'" + w + "' is out of range");
      return v;
    };
    size_t at = 0;
    auto expect = [&](const char* key) {
      if (word(at) != key) throw bad(std::string("the header has no '") + key + "'");
    };
    expect("task");
    rec.task = word(at);
    expect("objects");
    n = integer(word(at), 1, k_max_objects);
    expect("placed");
    placed = integer(word(at), 1, 10);
    expect("dt");
    {
      const std::string w = word(at);
      char* end = nullptr;
      rec.dt = std::strtod(w.c_str(), &end);
      if (end == w.c_str() || *end != '\0' || !(rec.dt >= 1e-4 && rec.dt <= 0.01)) throw bad("dt '" + w + "' is out of range");
    }
    expect("links");
    links = integer(word(at), 1, 16);
    expect("frames");
    frames = integer(word(at), 2, 2'000'000);
    if (h.substr(at) != "\n") throw bad("the header line goes on after 'frames'");
  }
  const Task task = rec.task == "pick" ? Task::pick : rec.task == "tower" ? Task::tower : Task::stack10;
  if (rec.task != task_name(task)) throw bad("task '" + rec.task + "' is not pick, tower or stack10");
  if (placed != task_placements(task) || n < placed) throw bad("'placed' does not fit the task");
  rec.placed = static_cast<int>(placed);
  const size_t count = static_cast<size_t>(6 * n + 2 * links) + static_cast<size_t>(frames) * (1 + 7 * static_cast<size_t>(links));
  {
    const long here = std::ftell(f.get());
    if (here < 0 || std::fseek(f.get(), 0, SEEK_END) != 0) throw bad("it cannot be read");
    const long end = std::ftell(f.get());
    if (end < 0 || std::fseek(f.get(), here, SEEK_SET) != 0) throw bad("it cannot be read");
    if (static_cast<unsigned long>(end - here) != count * sizeof(double))
      throw bad("it holds " + std::to_string(end - here) + " bytes after its header, not the " +
                std::to_string(count * sizeof(double)) + " its header says");
  }
  std::vector<double> in(count);
  if (std::fread(in.data(), sizeof(double), in.size(), f.get()) != in.size()) throw bad("it is shorter than its header says");
  for (double x : in)
    if (!std::isfinite(x)) throw bad("a number is not finite");
  size_t at = 0;
  auto vec = [&]() {
    Vec3 v{in[at], in[at + 1], in[at + 2]};
    at += 3;
    if (norm(v) > 10) throw bad("a position is more than 10 m from the origin");
    return v;
  };
  for (long i = 0; i < n; ++i) rec.initial.push_back(vec());
  for (long i = 0; i < n; ++i) rec.final.push_back(vec());
  for (long k = 0; k < links; ++k) {
    rec.radius.push_back(in[at++]);
    rec.half_length.push_back(in[at++]);
    if (!(rec.radius.back() > 0 && rec.half_length.back() > 0 && rec.radius.back() <= 1 && rec.half_length.back() <= 1))
      throw bad("a link's radius or half length is not in (0, 1] m");
  }
  rec.frames.resize(static_cast<size_t>(frames));
  for (auto& fr : rec.frames) {
    const double h = in[at++];
    if (h != std::floor(h) || h < -1 || h >= static_cast<double>(n)) throw bad("a held index is out of range");
    fr.held = static_cast<int>(h);
    for (long k = 0; k < links; ++k) {
      LinkPose l;
      l.p = vec();
      l.q = {in[at], in[at + 1], in[at + 2], in[at + 3]};
      at += 4;
      if (std::abs(l.q.w * l.q.w + l.q.x * l.q.x + l.q.y * l.q.y + l.q.z * l.q.z - 1) > 1e-6)
        throw bad("a link's rotation is not a unit quaternion");
      fr.links.push_back(l);
    }
  }
  return rec;
}

// One engine's simulation of a recording: the cubes dynamic at rec.initial, at rest; the links
// kinematic (position-driven) bodies at frame 0; the table's top at k_table_top_z.
class ReplayWorld {
 public:
  virtual ~ReplayWorld() = default;
  // The engine's fixed step, s: a whole number of recording frames.
  virtual double step() const = 0;
  // The links' poses at the end of the next step; then one step.
  virtual void step_to(const std::vector<LinkPose>& links) = 0;
  // Welds cube `obj` to the last link (the cup) at their current relative pose / removes it.
  virtual void grasp(int obj) = 0;
  virtual void release(int obj) = 0;
  virtual Vec3 object_position(int obj) const = 0;
  // Body-seconds integrated so far: over every step, the cubes the engine integrated (not
  // asleep) times the step.
  virtual double body_seconds() const = 0;
};

struct ReplayResult {
  double sim_s = 0;
  double place_err_mm = 0;  // x-y distance of the last placed cube (cube placed-1) from B
  double drift_mm = 0;      // tower, stack10: largest x-y move of the placed cubes in the last 2 s
  double final_dev_mm = 0;  // largest distance of a cube's final centre from skl's
  int worst = -1;           // the cube that is that far
  double placing_ms = -1;   // wall ms of the pick-and-places alone (tower, stack10: before the stand)
  double held_s = 0;        // s a cube was welded to the cup (the peers integrate it; skl does not)
};

// Runs the whole recording. Returns "" or why the engine could not follow it.
inline std::string replay(ReplayWorld& w, const Recording& rec, ReplayResult& r) {
  const auto t_start = std::chrono::steady_clock::now();
  const long per_step = std::lround(w.step() / rec.dt);
  if (per_step < 1 || std::abs(static_cast<double>(per_step) * rec.dt - w.step()) > 1e-12)
    return "the engine's step is not a whole number of recording frames";
  const long frames = static_cast<long>(rec.frames.size());
  const long hold_from = rec.task == "pick" ? frames : frames - 1 - std::lround(k_tower_hold_s / rec.dt);
  int held = -1;
  std::vector<Vec3> before;
  // SKL_REPLAY_TRACE=i logs cube i every 0.25 s to stderr.
  const char* trace_env = std::getenv("SKL_REPLAY_TRACE");
  int trace = -1;
  if (trace_env && !parse_int(trace_env, 0, rec.objects() - 1, trace))
    return "SKL_REPLAY_TRACE must be a cube index, 0.." + std::to_string(rec.objects() - 1);
  long k = 0;
  for (k = per_step; k < frames; k += per_step) {
    if (before.empty() && k - per_step >= hold_from) {
      r.placing_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
      for (int i = 0; i < rec.placed; ++i) before.push_back(w.object_position(i));
    }
    const int want = rec.frames[static_cast<size_t>(k)].held;
    if (want != held) {
      if (held >= 0) w.release(held);
      if (want >= 0) w.grasp(want);
      held = want;
    }
    w.step_to(rec.frames[static_cast<size_t>(k)].links);
    if (held >= 0) r.held_s += w.step();
    if (trace >= 0 && k % std::lround((std::getenv("SKL_REPLAY_TRACE_DT") ? std::atof(std::getenv("SKL_REPLAY_TRACE_DT")) : 0.25) / rec.dt) == 0) {
      const Vec3 p = w.object_position(trace);
      std::fprintf(stderr, "  t %7.3f s  held %2d  cube %d at (%.4f, %.4f, %.4f)\n", static_cast<double>(k) * rec.dt,
                   held, trace, p.x, p.y, p.z);
    }
  }
  r.sim_s = static_cast<double>(k - per_step) * rec.dt;
  for (int i = 0; i < rec.objects(); ++i) {
    const Vec3 p = w.object_position(i);
    if (!std::isfinite(p.x + p.y + p.z)) return "cube " + std::to_string(i) + " left the world";
    const double dev = 1000.0 * norm(p - rec.final[static_cast<size_t>(i)]);
    if (dev > r.final_dev_mm) r.final_dev_mm = dev, r.worst = i;
  }
  for (size_t i = 0; i < before.size(); ++i)
    r.drift_mm = std::max(r.drift_mm, 1000.0 * dist_xy(w.object_position(static_cast<int>(i)), before[i]));
  r.place_err_mm = 1000.0 * dist_xy(w.object_position(rec.placed - 1), k_place_spot);
  return "";
}

// A replay ends "ok" when the engine left every cube within this of where skl left it: the same
// physical outcome, so the same work.
inline constexpr double k_max_final_dev_mm = 5.0;

// One run of the arm workload as a JSON line (skl_bench prints the same for its own runs).
struct ArmLine {
  const char* engine = "";
  std::string task;
  int objects = 0, repeat = 0, placed = 1;
  bool awake = false;  // "treatment": "awake" (sleeping off) or "same" (each engine's sleeping)
  double wall_ms = 0, build_ms = 0, body_s = 0;
  ReplayResult r;
  bool ok = false;
  std::string extra;  // more ", \"key\": value" pairs, or ""
};
inline void print_arm_line(const ArmLine& l) {
  char per[32] = "null";  // no body integrated (an empty run): no cost per body-second
  if (l.body_s > 0) std::snprintf(per, sizeof per, "%.2f", 1000.0 * l.wall_ms / l.body_s);
  const std::string per_body = per;
  std::printf("{\"engine\": \"%s\", \"task\": \"%s\", \"objects\": %d, \"repeat\": %d, \"treatment\": \"%s\", "
              "\"wall_ms\": %.3f, \"ms_per_pick\": %.3f, \"sim_s\": %.4f, \"body_s\": %.3f, "
              "\"us_per_body_s\": %s, \"place_err_mm\": %.4f, \"drift_mm\": %.4f, \"final_dev_mm\": %.4f, "
              "\"placing_ms\": %.3f, \"build_ms\": %.3f, \"ok\": %s%s}\n",
              l.engine, l.task.c_str(), l.objects, l.repeat, l.awake ? "awake" : "same", l.wall_ms,
              l.wall_ms / l.placed, l.r.sim_s, l.body_s, per_body.c_str(),
              l.r.place_err_mm, l.r.drift_mm, l.r.final_dev_mm, l.r.placing_ms < 0 ? l.wall_ms : l.r.placing_ms, l.build_ms, l.ok ? "true" : "false", l.extra.c_str());
  std::fflush(stdout);
}

// The command line asks for a replay (replay_main) rather than the tool workload (bench_main).
inline bool wants_replay(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--replay") == 0) return true;
  return false;
}

// `ENGINE_bench --replay FILE [--awake] [--repeats R]`: builds the engine's world with
// make_world(const Recording&, bool awake) (awake: the engine's sleeping off), replays, and
// prints one JSON line per repeat. Exit 0; 1 if a repeat failed; 2 on bad arguments.
template <class MakeWorld>
int replay_main(int argc, char** argv, const char* engine, MakeWorld make_world) {
  const char* program = argc > 0 ? argv[0] : engine;
  std::string path;
  bool awake = false;
  int repeats = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--replay" && i + 1 < argc) path = argv[++i];
    else if (a == "--awake") awake = true;
    else if (a == "--repeats" && i + 1 < argc && parse_int(argv[i + 1], 1, 1000000, repeats)) ++i;
    else {
      std::fprintf(stderr, "usage: %s --replay RECORDING [--awake] [--repeats R]\n", program);
      return 2;
    }
  }
  if (path.empty()) {
    std::fprintf(stderr, "usage: %s --replay RECORDING [--awake] [--repeats R]\n", program);
    return 2;
  }
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  int status = 0;
  try {
    const Recording rec = read_recording(path);
    for (int rep = 0; rep < repeats; ++rep) {
      const auto t_build = Clock::now();
      auto world = make_world(rec, awake);
      const auto t_run = Clock::now();
      ReplayResult r;
      std::string error = replay(*world, rec, r);
      ArmLine line;
      line.engine = engine, line.task = rec.task, line.objects = rec.objects(), line.repeat = rep;
      line.placed = rec.placed, line.awake = awake, line.r = r;
      line.wall_ms = ms(Clock::now() - t_run), line.build_ms = ms(t_run - t_build);
      // The held cube is not counted: skl holds it kinematically (not integrated), the peers
      // integrate it welded; body_s is what both integrate, the cubes not in the cup.
      line.body_s = std::max(0.0, world->body_seconds() - r.held_s);
      if (error.empty() && r.final_dev_mm > k_max_final_dev_mm)
        error = "cube " + std::to_string(r.worst) + " ended " + std::to_string(r.final_dev_mm) +
                " mm from where skl left it (more than 5 mm)";
      line.ok = error.empty();
      print_arm_line(line);
      if (!error.empty()) {
        std::fprintf(stderr, "%s: repeat %d: %s\n", program, rep, error.c_str());
        status = 1;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 1;
  }
  return status;
}

}  // namespace skl_bench
