// `_skl_sim`: the C++ side of runtime/python/utils/core_primitives.py, in the code process. The
// world is in the simulator process; each function is one call over the link
// (runtime/world_link.h). Poses cross as 7-tuples (x, y, z, qx, qy, qz, qw); objects by their
// index in the scene.
#include "runtime/bindings.h"

#include <pybind11/embed.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <stdexcept>
#include <tuple>

#include "repo_format/json_io.h"
#include "runtime/world_link.h"

namespace py = pybind11;

namespace skl::runtime {

namespace {

std::optional<link::Client> g_link;

// What the queries answer, as of the last call that could change the world (world_link.h,
// Reply::state). The world changes only inside such calls, so an answer from here is the
// simulator's answer; `g_cache` off asks the simulator every time (the tests compare both).
struct Cache {
  bool valid = false;
  std::vector<double> state;
  size_t objects = 0;
};
Cache g_state;
bool g_cache = true;

struct RobotFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

link::Reply call(link::Op op, int index = 0, bool flag = false, std::initializer_list<double> v = {}) {
  if (!g_link) throw RobotFailure("no rollout is running");
  link::Call c{};
  c.op = op;
  c.index = index;
  c.flag = flag ? 1 : 0;
  size_t i = 0;
  for (double x : v) c.v[i++] = x;
  link::Reply r = g_link->call(c);  // a LinkError ends the code: nothing can be simulated any more
  if (!r.state.empty()) {
    if (r.state.size() < link::k_state_head || (r.state.size() - link::k_state_head) % link::k_state_per_object)
      throw link::LinkError("the simulator sent a state of the wrong size");
    g_state.state = std::move(r.state);
    g_state.objects = (g_state.state.size() - link::k_state_head) / link::k_state_per_object;
    g_state.valid = true;
  }
  if (r.robot_error) throw RobotFailure(r.text);
  return r;
}

// The cached state, when queries may be answered from it (null: ask the simulator). The object's
// part of it, its index checked as the simulator checks it.
const double* cached_head() { return g_cache && g_state.valid ? g_state.state.data() : nullptr; }
const double* cached_object(int index) {
  if (!cached_head()) return nullptr;
  if (index < 0 || static_cast<size_t>(index) >= g_state.objects)
    throw RobotFailure("no object with index " + std::to_string(index));
  return g_state.state.data() + link::k_state_head + static_cast<size_t>(index) * link::k_state_per_object;
}

using Pose7 = std::tuple<double, double, double, double, double, double, double>;
Pose7 pose7_at(const double* v) { return {v[0], v[1], v[2], v[3], v[4], v[5], v[6]}; }
py::tuple tuple_at(const double* v, size_t n) {
  py::tuple t(n);
  for (size_t i = 0; i < n; ++i) t[i] = v[i];
  return t;
}

Pose7 pose7(const link::Reply& r) {
  if (r.values.size() != 7) throw link::LinkError("the simulator sent a pose of the wrong size");
  const auto& v = r.values;
  return {v[0], v[1], v[2], v[3], v[4], v[5], v[6]};
}

py::tuple values(const link::Reply& r) {
  py::tuple t(r.values.size());
  for (size_t i = 0; i < r.values.size(); ++i) t[i] = r.values[i];
  return t;
}

}  // namespace

void set_current_link(int fd, bool cache_queries) {
  g_state = Cache{};
  g_cache = cache_queries;
  if (fd < 0) g_link.reset();
  else g_link.emplace(fd);
}

}  // namespace skl::runtime

PYBIND11_EMBEDDED_MODULE(_skl_sim, m) {
  using namespace skl;
  using namespace skl::runtime;
  using link::Op;
  m.doc() = "skl's simulator (in another process), for utils.core_primitives";
  py::register_exception<RobotFailure>(m, "RobotError", PyExc_RuntimeError);
  m.def("objects", [] {
    link::Reply r = call(Op::objects);
    format::Json a = format::Json::parse(r.text);
    py::list out;
    for (const auto& o : a) {
      py::dict d;
      d["id"] = o.at("id").get<std::string>();
      d["type"] = o.at("type").get<std::string>();
      d["color"] = o.at("color").is_null() ? py::object(py::none()) : py::object(py::str(o.at("color").get<std::string>()));
      const auto& s = o.at("size");
      d["size"] = py::make_tuple(s.at(0).get<double>(), s.at(1).get<double>(), s.at(2).get<double>());
      d["category"] = o.at("category").get<std::string>();
      out.append(d);
    }
    return out;
  });
  m.def("object_pose", [](int i) {
    if (const double* s = cached_object(i)) return pose7_at(s);
    return pose7(call(Op::pose, i));
  });
  m.def("object_pose_full", [](int i) {
    if (const double* s = cached_object(i)) return pose7_at(s + 7);
    return pose7(call(Op::pose_full, i));
  });
  m.def("object_size", [](int i) { return values(call(Op::size, i)); });
  m.def("object_color", [](int i) -> py::object {
    link::Reply r = call(Op::color, i);
    return r.flag ? py::object(py::none()) : py::object(py::str(r.text));
  });
  m.def("object_bbox", [](int i) {
    if (const double* s = cached_object(i)) return tuple_at(s + 14, 6);
    return values(call(Op::bbox, i));
  });
  m.def("end_effector_pose", [] {
    if (const double* s = cached_head()) return pose7_at(s + 2);
    return pose7(call(Op::ee_pose));
  });
  m.def("put_first_on_second", [](const Pose7& pick, const Pose7& place) {
    auto [a, b, c, d, e, f, g] = pick;
    auto [h, i, j, k, l, n, o] = place;
    return call(Op::put, 0, false, {a, b, c, d, e, f, g, h, i, j, k, l, n, o}).flag;
  });
  m.def("move_end_effector_to", [](const Pose7& pose, bool straight) {
    auto [a, b, c, d, e, f, g] = pose;
    call(Op::move, 0, straight, {a, b, c, d, e, f, g});
  });
  m.def("pick", [](int i) { return call(Op::pick, i).flag; });
  m.def("activate_end_effector", [] { return call(Op::activate).flag; });
  m.def("release_end_effector", [] { call(Op::release); });
  m.def("check_grasp", [] {
    if (const double* s = cached_head()) return s[1] != 0;
    return call(Op::check_grasp).flag;
  });
  m.def("time", [] {
    if (const double* s = cached_head()) return s[0];
    link::Reply r = call(Op::time);
    return r.values.empty() ? 0.0 : r.values[0];
  });
}
