// Internal to runtime/: the `_skl_sim` Python module (pybind11, in bindings.cpp) acts on the
// world of the current rollout child.
#pragma once

namespace skl::sim {
class World;
}

namespace skl::runtime {
// The world the primitives act on (set once in a rollout child; null in skl-runtime itself).
void set_current_world(sim::World* world);
}  // namespace skl::runtime
