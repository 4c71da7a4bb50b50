// Per-rollout overhead of the Python runtime and the cost of one primitive call, beside the cost
// of a bare `python3 -c pass` measured in the same run (bench/runtime/README.md). Not a test.
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "runtime/runtime.h"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

double spawn_ms(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  auto t = Clock::now();
  pid_t pid;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int st;
  waitpid(pid, &st, 0);
  return ms_since(t);
}

skl::format::Scene five_blocks() {
  skl::format::Scene s;
  for (int i = 0; i < 5; ++i) {
    skl::format::SceneObject o;
    o.id = "block_" + std::to_string(i);
    o.type = "block";
    o.color = "red";
    o.size = {0.04, 0.04, 0.04};
    o.position = {0.3 + 0.1 * i, -0.2 + 0.08 * i, 0.019};
    s.objects.push_back(o);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = argc > 1 ? std::atoi(argv[1]) : 30;
  if (repeats < 3) repeats = 3;
  std::vector<double> bare, numpy, rollout, child, calls_ms;
  std::map<std::string, std::vector<double>> phases;
  auto t_start = Clock::now();
  auto rt = skl::runtime::Runtime::start();
  double start_ms = ms_since(t_start);
  if (!rt) {
    std::fprintf(stderr, "runtime_bench: %s\n", rt.error().message.c_str());
    return 1;
  }
  skl::runtime::RolloutRequest empty;
  empty.scene = five_blocks();
  empty.task = {"", "task.py", "pass\n"};
  const int k_calls = 20000;
  skl::runtime::RolloutRequest queries = empty;
  queries.task.code = "o = get_objects()[0]\nfor _ in range(" + std::to_string(k_calls) + "):\n    get_object_pose(o)\n";
  for (int i = 0; i < repeats; ++i) {
    // Interleaved, so load on the machine falls on all alike.
    bare.push_back(spawn_ms({"/usr/bin/python3", "-c", "pass"}));
    if (i < 5) numpy.push_back(spawn_ms({"/usr/bin/python3", "-c", "import numpy, scipy.spatial.transform"}));
    auto t = Clock::now();
    auto r = rt->run(empty);
    rollout.push_back(ms_since(t));
    if (!r || r->error) {
      std::fprintf(stderr, "runtime_bench: the empty rollout failed\n");
      return 1;
    }
    child.push_back(r->wall_ms);
    for (const auto& [k, v] : r->phases_ms) phases[k].push_back(v);
    auto q = rt->run(queries);
    if (!q || q->error) {
      std::fprintf(stderr, "runtime_bench: the query rollout failed\n");
      return 1;
    }
    calls_ms.push_back(q->wall_ms - r->wall_ms);
  }
  double per_call_us = median(calls_ms) * 1000 / k_calls;
  std::printf("bench/runtime: %d repeats, medians\n", repeats);
  std::printf("  skl-runtime start (interpreter, numpy, scipy, PIL; once per command)  %8.1f ms\n", start_ms);
  std::printf("  rollout of an empty task on 5 blocks, submit to validated result      %8.1f ms\n", median(rollout));
  std::printf("    of which the child process (fork to exit)                           %8.1f ms\n", median(child));
  for (const char* k : {"warm_up", "waited", "request", "confine", "world", "runner", "exit"})
    std::printf("      %-8s                                                           %8.2f ms\n", k, median(phases[k]));
  std::printf("  bare `python3 -c pass`                                                %8.1f ms\n", median(bare));
  std::printf("  `python3 -c \"import numpy, scipy.spatial.transform\"`                  %8.1f ms\n", median(numpy));
  std::printf("  get_object_pose round trip (Python -> C++ -> Pose)                    %8.2f us\n", per_call_us);
  std::printf("ratios: rollout / bare python3 %.2f; rollout / python3 with numpy+scipy %.3f\n",
              median(rollout) / median(bare), median(rollout) / median(numpy));
  std::printf("targets: overhead per rollout <= 20 ms: %s (%.1f); pose query <= 20 us: %s (%.2f)\n",
              median(rollout) <= 20 ? "met" : "NOT met", median(rollout), per_call_us <= 20 ? "met" : "NOT met", per_call_us);
  return 0;
}
