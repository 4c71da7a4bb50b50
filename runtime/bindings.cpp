// `_skl_sim`: the C++ side of runtime/python/utils/core_primitives.py. Poses cross as 7-tuples
// (x, y, z, qx, qy, qz, qw); objects by their index in the scene.
#include "runtime/bindings.h"

#include <pybind11/embed.h>
#include <pybind11/stl.h>

#include <cmath>
#include <stdexcept>
#include <tuple>

#include "sim/world.h"

namespace py = pybind11;

namespace skl::runtime {

namespace {

sim::World* g_world = nullptr;

struct RobotFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Pose7 = std::tuple<double, double, double, double, double, double, double>;

sim::World& world() {
  if (!g_world) throw RobotFailure("no rollout is running");
  return *g_world;
}

int index(int i) {
  if (i < 0 || i >= static_cast<int>(world().object_ids().size()))
    throw RobotFailure("no object with index " + std::to_string(i));
  return i;
}

Pose7 to_tuple(const sim::Pose& X) { return {X.p.x, X.p.y, X.p.z, X.q.x, X.q.y, X.q.z, X.q.w}; }

sim::Pose from_tuple(const Pose7& t, const char* what) {
  auto [x, y, z, qx, qy, qz, qw] = t;
  for (double v : {x, y, z, qx, qy, qz, qw})
    if (!std::isfinite(v)) throw RobotFailure(std::string(what) + " has a number that is not finite");
  double n = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (n < 1e-9) throw RobotFailure(std::string(what) + " has a zero rotation quaternion");
  return {{x, y, z}, sim::normalized(sim::Quat{qx, qy, qz, qw})};
}

template <class T>
T check(Result<T> r) {
  if (!r) throw RobotFailure(r.error().message);
  return std::move(*r);
}
void check(const Status& s) {
  if (!s) throw RobotFailure(s.error().message);
}

}  // namespace

void set_current_world(sim::World* w) { g_world = w; }

}  // namespace skl::runtime

PYBIND11_EMBEDDED_MODULE(_skl_sim, m) {
  using namespace skl;
  using namespace skl::runtime;
  m.doc() = "skl's simulator, for utils.core_primitives";
  py::register_exception<RobotFailure>(m, "RobotError", PyExc_RuntimeError);
  m.def("objects", [] {
    py::list out;
    sim::World& w = world();
    for (size_t i = 0; i < w.object_ids().size(); ++i) {
      const auto& o = w.object(static_cast<int>(i));
      py::dict d;
      d["id"] = o.id;
      d["type"] = o.type;
      d["color"] = o.color.empty() ? py::object(py::none()) : py::object(py::str(o.color));
      d["size"] = py::make_tuple(o.size[0], o.size[1], o.size[2]);
      d["category"] = o.category;
      out.append(d);
    }
    return out;
  });
  m.def("object_pose", [](int i) { return to_tuple(world().object_pose_yaw(index(i))); });
  m.def("object_pose_full", [](int i) { return to_tuple(world().object_pose(index(i))); });
  m.def("object_size", [](int i) {
    const auto& s = world().object(index(i)).size;
    return py::make_tuple(s[0], s[1], s[2]);
  });
  m.def("object_color", [](int i) -> py::object {
    const auto& c = world().object(index(i)).color;
    return c.empty() ? py::object(py::none()) : py::object(py::str(c));
  });
  m.def("object_bbox", [](int i) {
    sim::Aabb b = world().object_bbox(index(i));
    return py::make_tuple(b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z);
  });
  m.def("end_effector_pose", [] { return to_tuple(world().end_effector_pose()); });
  m.def("put_first_on_second", [](const Pose7& pick, const Pose7& place) {
    return check(world().put_first_on_second(from_tuple(pick, "pick_pose"), from_tuple(place, "place_pose")));
  });
  m.def("move_end_effector_to", [](const Pose7& pose, bool straight) {
    check(world().move_end_effector_to(from_tuple(pose, "pose"), straight));
  });
  m.def("pick", [](int i) { return check(world().pick(index(i))); });
  m.def("activate_end_effector", [] { return world().activate_end_effector().has_value(); });
  m.def("release_end_effector", [] { world().release_end_effector(); });
  m.def("check_grasp", [] { return world().check_grasp(); });
  m.def("time", [] { return world().time(); });
}
