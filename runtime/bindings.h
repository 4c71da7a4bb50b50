// Internal to runtime/: the `_skl_sim` Python module (pybind11, in bindings.cpp) acts on the
// world of the current rollout, which lives in the simulator process: every call crosses the
// link to it (runtime/world_link.h).
#pragma once

namespace skl::runtime {
// The code process's end of the link to its simulator process (-1: none, calls raise).
// `cache_queries`: answer queries from the state the last world-changing call returned (the
// same answers, without a round trip each); off, every query asks the simulator.
void set_current_link(int fd, bool cache_queries = true);
}  // namespace skl::runtime
