// skl's simulator on the bench/sim workload through its product path: the same scene
// (workload.h's make_task_scene), pick spots and place spot as the peers, driven by
// sim::World::put_first_on_second (the UR5-like arm's motions, cap_options' guarded descents and
// settling, every contact of the arm's links and the held cube simulated, sleeping), as a rollout
// of user code does. `--record FILE` writes the rollout for the peers to replay (replay.h: the
// "same treatment"); `--awake` turns skl's sleeping off ("full dynamics").
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench/sim/replay.h"
#include "bench/sim/workload.h"
#include "sim/world.h"

namespace {

using namespace skl;
namespace wl = skl_bench;

format::Scene to_scene(const wl::Scene& s) {
  format::Scene out;
  for (size_t i = 0; i < s.objects.size(); ++i) {
    format::SceneObject o;
    o.id = "cube_" + std::to_string(i);
    o.type = "block";
    o.size = {2 * wl::k_cube_half, 2 * wl::k_cube_half, 2 * wl::k_cube_half};
    o.position = {s.objects[i].x, s.objects[i].y, s.objects[i].z};
    o.mass = wl::k_cube_mass;
    o.friction = wl::k_friction;
    out.objects.push_back(o);
  }
  return out;
}

wl::Vec3 to_wl(const sim::Vec3& v) { return {v.x, v.y, v.z}; }

// The task through skl's primitives: cube k onto B (pick, tower; put_first_on_second lowers until
// contact, so each lands on the one before) or onto cube k-1 (stack10: a 10-cube stack rises
// above the 0.32 m approach height over B, so skill code stacks onto the cube below, and so does
// this). Then tower and stack10 stand 2 s with the stack awake.
std::string run_task(sim::World& w, wl::Task task, wl::ReplayResult& r) {
  const auto t_start = std::chrono::steady_clock::now();
  const int n_place = wl::task_placements(task);
  const sim::Pose B{{wl::k_place_spot.x, wl::k_place_spot.y, wl::k_place_spot.z}, {}};
  std::string error;
  for (int k = 0; k < n_place && error.empty(); ++k) {
    const sim::Pose place = task == wl::Task::stack10 && k > 0 ? w.object_pose_yaw(k - 1) : B;
    auto placed = w.put_first_on_second(w.object_pose_yaw(k), place);
    if (!placed || !*placed) error = placed ? "cube " + std::to_string(k) + " was not grasped" : placed.error().message;
  }
  if (error.empty() && task != wl::Task::pick) {
    r.placing_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
    std::vector<sim::Vec3> before;
    std::vector<int> stack;
    for (int k = 0; k < n_place; ++k) before.push_back(w.object_pose(k).p), stack.push_back(k);
    auto stood = w.simulate_for(wl::k_tower_hold_s, stack);
    if (!stood) error = stood.error().message;
    for (int k = 0; k < n_place; ++k) {
      const sim::Vec3 p = w.object_pose(k).p;
      r.drift_mm = std::max(r.drift_mm, 1000.0 * std::hypot(p.x - before[k].x, p.y - before[k].y));
      if ((std::abs(p.z - (wl::k_cube_rest_z + 2 * wl::k_cube_half * k)) > 0.005 ||
           wl::dist_xy(to_wl(p), wl::k_place_spot) > 0.01) && error.empty())
        error = "cube " + std::to_string(k) + " is not in the stack";
    }
  }
  r.place_err_mm = 1000.0 * wl::dist_xy(to_wl(w.object_pose(n_place - 1).p), wl::k_place_spot);
  if (error.empty() && r.place_err_mm > 10.0) error = "placed cube ended more than 10 mm from B";
  r.sim_s = w.time();
  return error;
}

// The rollout as a recording (replay.h): the trajectory's frames (Settings::record_hz apart) with
// the joints interpolated linearly to 1 ms, each link as the contact model sees it
// (sim::arm_contact_capsules), a cylinder centred between its ends with its z axis along it.
wl::Recording record(const sim::World& w, wl::Task task, const std::vector<wl::Vec3>& initial) {
  wl::Recording rec;
  rec.task = wl::task_name(task);
  rec.placed = wl::task_placements(task);
  rec.dt = 1e-3;
  rec.initial = initial;
  for (int i = 0; i < static_cast<int>(initial.size()); ++i) rec.final.push_back(to_wl(w.object_pose(i).p));
  const auto& frames = w.trajectory().frames;
  auto links_at = [&](const sim::Joints& q, bool sizes) {
    std::vector<wl::LinkPose> out;
    for (const sim::RenderCapsule& c : sim::arm_contact_capsules(q)) {
      const sim::Vec3 d = c.b - c.a;
      const double len = sim::norm(d);
      if (sizes) rec.radius.push_back(c.radius), rec.half_length.push_back(0.5 * len + c.radius);
      // The shortest rotation taking z to the link's axis u: q = (1 + u.z, z x u), normalised.
      const sim::Vec3 u = d / len;
      // (sim::Quat is x, y, z, w.)
      sim::Quat q_WL = u.z < -1 + 1e-12 ? sim::Quat{1, 0, 0, 0} : sim::normalized(sim::Quat{-u.y, u.x, 0, 1 + u.z});
      const sim::Vec3 m = 0.5 * (c.a + c.b);
      out.push_back({to_wl(m), {q_WL.w, q_WL.x, q_WL.y, q_WL.z}});
    }
    return out;
  };
  const long n = std::lround(w.time() / rec.dt) + 1;
  size_t f = 0;
  for (long k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * rec.dt;
    while (f + 1 < frames.size() && frames[f + 1].t <= t + 1e-12) ++f;
    const sim::TrajectoryFrame& a = frames[f];
    const sim::TrajectoryFrame& b = f + 1 < frames.size() ? frames[f + 1] : a;
    const double s = b.t > a.t ? std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
    sim::Joints q;
    for (int j = 0; j < 6; ++j) q[j] = a.joints[j] + s * (b.joints[j] - a.joints[j]);
    // Between two frames the grasp state is the later frame's: suction switches between them.
    rec.frames.push_back({t > a.t + 1e-12 ? b.held : a.held, links_at(q, k == 0)});
  }
  return rec;
}

}  // namespace

int main(int argc, char** argv) {
  const char* program = argc > 0 ? argv[0] : "skl_bench";
  // skl_bench's own flags, then the common command line (workload.h).
  std::string record_path;
  bool awake = false;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--record" && i + 1 < argc) record_path = argv[++i];
    else if (a == "--awake") awake = true;
    else rest.push_back(argv[i]);
  }
  wl::Options o;
  bool stop = false;
  const int rc = wl::parse_args(static_cast<int>(rest.size()), rest.data(), program, o, stop);
  if (stop) {
    if (rc == 0) std::printf("  skl_bench also takes --record FILE (the last repeat, for --replay) and --awake.\n");
    return rc;
  }
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  const wl::Scene layout = wl::make_task_scene(o.task, o.objects);
  const format::Scene scene = to_scene(layout);
  sim::Settings settings;
  settings.sleeping = !awake;
  int status = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    const auto t_build = Clock::now();
    auto world = sim::World::create(scene, settings);
    if (!world) {
      std::fprintf(stderr, "%s: %s\n", program, world.error().message.c_str());
      return 1;
    }
    const auto t_run = Clock::now();
    wl::ArmLine line;
    const std::string error = run_task(*world, o.task, line.r);
    line.wall_ms = ms(Clock::now() - t_run), line.build_ms = ms(t_run - t_build);
    line.engine = "skl", line.task = wl::task_name(o.task), line.objects = o.objects, line.repeat = rep;
    line.placed = wl::task_placements(o.task), line.awake = awake, line.ok = error.empty();
    const sim::SimStats& st = world->stats();
    line.body_s = st.body_time;
    char extra[160];
    std::snprintf(extra, sizeof extra, ", \"dynamic_s\": %.4f, \"steps\": %ld, \"islands\": %ld", st.dynamic_time,
                  st.steps, st.islands);
    line.extra = extra;
    wl::print_arm_line(line);
    if (o.verbose)
      for (const auto& m : world->warnings()) std::fprintf(stderr, "  warning: %s\n", m.c_str());
    if (!error.empty()) {
      std::fprintf(stderr, "%s: repeat %d failed: %s\n", program, rep, error.c_str());
      status = 1;
    }
    if (rep + 1 == o.repeats && !record_path.empty()) {
      try {
        wl::write_recording(record_path, record(*world, o.task, layout.objects));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: %s\n", program, e.what());
        status = 1;
      }
    }
  }
  return status;
}
