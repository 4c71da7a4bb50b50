// skl's simulator on the bench/sim workload: the same scene (workload.h's make_scene), the same
// pick spots and place spot, the same command line and JSON lines as mujoco_bench and
// bullet_bench. What differs is how the task is driven: here it is skl's own product path,
// sim::World::put_first_on_second (the UR5-like arm's motions, cap_options' guarded descents and
// settling), not workload.h's tool-segment driver, so sim_s is skl's own rollout time.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench/sim/workload.h"
#include "sim/world.h"

namespace {

using namespace skl;

format::Scene to_scene(const skl_bench::Scene& s) {
  format::Scene out;
  for (size_t i = 0; i < s.objects.size(); ++i) {
    format::SceneObject o;
    o.id = "cube_" + std::to_string(i);
    o.type = "block";
    o.size = {2 * skl_bench::k_cube_half, 2 * skl_bench::k_cube_half, 2 * skl_bench::k_cube_half};
    o.position = {s.objects[i].x, s.objects[i].y, s.objects[i].z};
    o.mass = skl_bench::k_cube_mass;
    o.friction = skl_bench::k_friction;
    out.objects.push_back(o);
  }
  return out;
}

struct Run {
  bool ok = false;
  std::string error;
  double sim_s = 0, place_err_mm = 0, drift_mm = 0;
};

Run run_task(sim::World& w, skl_bench::Task task) {
  Run r;
  const int n_place = task == skl_bench::Task::pick ? 1 : 3;
  const sim::Pose place{{skl_bench::k_place_spot.x, skl_bench::k_place_spot.y, skl_bench::k_place_spot.z}, {}};
  for (int k = 0; k < n_place; ++k) {
    auto placed = w.put_first_on_second(w.object_pose_yaw(k), place);
    if (!placed || !*placed) {
      r.error = placed ? "cube " + std::to_string(k) + " was not grasped" : placed.error().message;
      r.sim_s = w.time();
      return r;
    }
  }
  auto dist_xy = [](sim::Vec3 a, skl_bench::Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y); };
  if (task == skl_bench::Task::tower) {
    sim::Vec3 before[3];
    for (int k = 0; k < 3; ++k) before[k] = w.object_pose(k).p;
    // The tower's cubes integrated for the whole hold (and anything they touch), none asleep.
    (void)w.simulate_for(skl_bench::k_tower_hold_s, {0, 1, 2});
    for (int k = 0; k < 3; ++k) {
      sim::Vec3 p = w.object_pose(k).p;
      r.drift_mm = std::max(r.drift_mm, 1000.0 * std::hypot(p.x - before[k].x, p.y - before[k].y));
      if (std::abs(p.z - (skl_bench::k_cube_rest_z + 2 * skl_bench::k_cube_half * k)) > 0.005 ||
          dist_xy(p, skl_bench::k_place_spot) > 0.01)
        r.error = "tower: cube " + std::to_string(k) + " is not in the stack";
    }
  }
  r.place_err_mm = 1000.0 * dist_xy(w.object_pose(n_place - 1).p, skl_bench::k_place_spot);
  if (r.error.empty() && r.place_err_mm > 10.0) r.error = "placed cube ended more than 10 mm from B";
  r.sim_s = w.time();
  r.ok = r.error.empty();
  return r;
}

}  // namespace

// skl only (no peer has this task yet): ten 4 cm cubes in a row, each put onto the one placed
// before as skill code stacks them (issue 14's target: at most 2 s wall for the build), then the
// stack stands 2 s awake; prints wall ms, the stack's worst x-y error from B and its drift.
int stack10(int repeats) {
  using Clock = std::chrono::steady_clock;
  int status = 0;
  for (int rep = 0; rep < repeats; ++rep) {
    format::Scene scene;
    for (int k = 0; k < 10; ++k) {
      format::SceneObject o;
      o.id = "cube_" + std::to_string(k);
      o.type = "block";
      o.size = {0.04, 0.04, 0.04};
      o.position = {0.30 + 0.045 * k, -0.35, skl_bench::k_cube_rest_z};
      scene.objects.push_back(o);
    }
    auto w = sim::World::create(scene);
    if (!w) return std::fprintf(stderr, "skl_bench: %s\n", w.error().message.c_str()), 1;
    const sim::Pose place{{skl_bench::k_place_spot.x, skl_bench::k_place_spot.y, skl_bench::k_place_spot.z}, {}};
    auto t0 = Clock::now();
    std::string error;
    for (int k = 0; k < 10 && error.empty(); ++k) {
      auto r = w->put_first_on_second(w->object_pose_yaw(k), k == 0 ? place : w->object_pose_yaw(k - 1));
      if (!r || !*r) error = r ? "cube " + std::to_string(k) + " not grasped" : r.error().message;
    }
    double build_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    double err = 0, drift = 0;
    std::vector<sim::Vec3> before;
    for (int k = 0; k < 10; ++k) before.push_back(w->object_pose(k).p);
    auto stood = w->simulate_for(2.0);
    if (!stood && error.empty()) error = stood.error().message;
    for (int k = 0; k < 10; ++k) {
      sim::Vec3 p = w->object_pose(k).p;
      err = std::max(err, std::hypot(p.x - place.p.x, p.y - place.p.y));
      drift = std::max(drift, std::hypot(p.x - before[k].x, p.y - before[k].y));
      if (std::abs(p.z - (skl_bench::k_cube_rest_z + 0.04 * k)) > 0.005 && error.empty()) error = "cube " + std::to_string(k) + " is not in the stack";
    }
    std::printf("{\"engine\": \"skl\", \"task\": \"stack10\", \"repeat\": %d, \"build_wall_ms\": %.1f, \"sim_s\": %.3f, "
                "\"place_err_mm\": %.3f, \"drift_mm\": %.4f, \"steps\": %ld, \"ok\": %s}\n",
                rep, build_ms, w->time(), 1000 * err, 1000 * drift, w->stats().steps, error.empty() ? "true" : "false");
    if (!error.empty()) std::fprintf(stderr, "skl_bench: stack10: %s\n", error.c_str()), status = 1;
  }
  return status;
}

int main(int argc, char** argv) {
  const char* program = argc > 0 ? argv[0] : "skl_bench";
  if (argc >= 2 && std::string(argv[1]) == "--stack10") return stack10(argc >= 3 ? std::atoi(argv[2]) : 1);
  skl_bench::Options o;
  bool stop = false;
  const int rc = skl_bench::parse_args(argc, argv, program, o, stop);
  if (stop) return rc;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  const format::Scene scene = to_scene(skl_bench::make_scene(o.objects));
  int status = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    const auto t_build = Clock::now();
    auto world = sim::World::create(scene);
    if (!world) {
      std::fprintf(stderr, "%s: %s\n", program, world.error().message.c_str());
      return 1;
    }
    const auto t_run = Clock::now();
    const Run r = run_task(*world, o.task);
    const auto t_end = Clock::now();
    const double wall_ms = ms(t_end - t_run);
    std::printf("{\"engine\": \"skl\", \"task\": \"%s\", \"objects\": %d, \"repeat\": %d, "
                "\"wall_ms\": %.3f, \"sim_s\": %.4f, \"rtf\": %.3f, \"place_err_mm\": %.4f, "
                "\"drift_mm\": %.4f, \"build_ms\": %.3f, \"ok\": %s, \"dynamic_s\": %.4f, \"steps\": %ld, "
                "\"islands\": %ld}\n",
                skl_bench::task_name(o.task), o.objects, rep, wall_ms, r.sim_s,
                wall_ms > 0 ? r.sim_s / (wall_ms / 1000.0) : 0.0, r.place_err_mm, r.drift_mm, ms(t_run - t_build),
                r.ok ? "true" : "false", world->stats().dynamic_time, world->stats().steps, world->stats().islands);
    std::fflush(stdout);
    if (o.verbose)
      for (const auto& m : world->warnings()) std::fprintf(stderr, "  warning: %s\n", m.c_str());
    if (!r.ok) {
      std::fprintf(stderr, "%s: repeat %d failed: %s\n", program, rep, r.error.c_str());
      status = 1;
    }
  }
  return status;
}
