// One skl-runtime for the whole test binary (starting it imports numpy and scipy: ~0.3 s), and
// helpers to build scenes and run code in it.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "runtime/runtime.h"

namespace skl::testing {

// The options tests start their runtimes with: the runtime of this build.
inline runtime::RuntimeOptions test_runtime_options() {
  runtime::RuntimeOptions o;
  o.executable = SKL_RUNTIME_BINARY;
  return o;
}

inline runtime::Runtime& shared_runtime() {
  static auto rt = runtime::Runtime::start(test_runtime_options());
  if (!rt) {
    ADD_FAILURE() << "cannot start skl-runtime: " << rt.error().message;
    std::abort();
  }
  return *rt;
}

inline format::SceneObject scene_block(const std::string& id, const std::string& color, double x, double y,
                                       double size = 0.04, double yaw_deg = 0, const std::string& type = "block") {
  format::SceneObject o;
  o.id = id;
  o.type = type;
  o.color = color;
  o.size = {size, size, type == "zone" ? 0.001 : size};
  o.position = {x, y, type == "zone" ? -0.0005 : size / 2 - 0.001};
  if (type == "zone") o.category = "fixed";
  double h = yaw_deg * 3.14159265358979323846 / 360;
  o.quaternion = {0, 0, std::sin(h), std::cos(h)};
  return o;
}

// A red block at (0.40, -0.20) and a blue one at (0.60, 0.20), 4 cm cubes.
inline format::Scene two_blocks() {
  format::Scene s;
  s.objects = {scene_block("red_block", "red", 0.40, -0.20), scene_block("blue_block", "blue", 0.60, 0.20)};
  return s;
}

struct RunOptions {
  std::vector<runtime::Source> skills;
  double wall_sec = 20;
  std::uint64_t memory_mb = 2048;
  std::uint64_t output_bytes = 1 << 20;
  bool trajectory = false;
  bool cache_queries = true;
};

// Runs `code` as task.py; fails the test if the runtime itself fails.
inline runtime::RolloutResult run_code(const std::string& code, const format::Scene& scene = two_blocks(),
                                       const RunOptions& o = {}) {
  runtime::RolloutRequest rq;
  rq.scene = scene;
  rq.task = {"", "task.py", code};
  rq.skills = o.skills;
  rq.limits.wall_sec = o.wall_sec;
  rq.limits.memory_mb = o.memory_mb;
  rq.limits.output_bytes = o.output_bytes;
  rq.trajectory = o.trajectory;
  rq.cache_queries = o.cache_queries;
  auto r = shared_runtime().run(rq);
  if (!r) {
    ADD_FAILURE() << "the runtime failed: " << r.error().message;
    return {};
  }
  return std::move(*r);
}

inline runtime::Source skill(const std::string& name, const std::string& code) {
  return {name, "skills/" + name + ".py", code};
}

// The error's one-line summary, for assertion messages.
inline std::string describe(const runtime::RolloutResult& r) {
  if (!r.error) return "no error";
  return r.error->kind + " " + r.error->type + ": " + r.error->message + " at " + r.error->file + ":" +
         std::to_string(r.error->line);
}

}  // namespace skl::testing
