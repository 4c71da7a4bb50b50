// skl's simulator doing the peers' work (bench/sim/README.md, "Full dynamics, the peers'
// workload"): workload.h's tool-segment driver, the same 3 x 3 x 2 cm box tool, every cube
// integrated at every step from t = 0 (no sleeping, as MuJoCo 2.2.2), by skl's own contact model
// (sim/contact.h) and Simbody (sim/dynamics.h) at skl's fixed 0.2 ms step. The one difference
// left: the held cube is a kinematic body attached to the tool (as skl holds it), where the peers
// integrate it welded to the tool.
#include <memory>
#include <stdexcept>

#include "bench/sim/workload.h"
#include "sim/contact.h"
#include "sim/dynamics.h"

namespace {

using namespace skl;
namespace wl = skl_bench;

constexpr double k_step = 2e-4;  // s, as sim/world.cpp

sim::Vec3 to_sim(const wl::Vec3& v) { return {v.x, v.y, v.z}; }
wl::Vec3 to_wl(const sim::Vec3& v) { return {v.x, v.y, v.z}; }

class SklToolWorld final : public wl::World {
 public:
  explicit SklToolWorld(const wl::Scene& scene)
      : m_model(sim::ContactParams{wl::k_table_top_z, wl::k_friction}), m_n(static_cast<int>(scene.objects.size())) {
    std::vector<sim::ContactBody> bodies;
    for (const auto& o : scene.objects) {
      sim::ContactBody b;
      b.shape = {sim::ShapeKind::box, {2 * wl::k_cube_half, 2 * wl::k_cube_half, 2 * wl::k_cube_half}};
      b.X = {to_sim(o), {}};
      b.mass = wl::k_cube_mass, b.friction = wl::k_friction;
      bodies.push_back(b);
    }
    sim::ContactBody tool;
    tool.shape = {sim::ShapeKind::box, 2.0 * to_sim(wl::k_tip_half)};
    tool.kinematic = true, tool.friction = wl::k_friction;
    bodies.push_back(tool);
    m_model.set_bodies(std::move(bodies));
    m_seg = wl::ToolSegment::hold(0, wl::k_tool_start);
    place_tool(0, m_model.bodies());
    m_model.set_kinematic_motion([this](double t, std::vector<sim::ContactBody>& bs) { place_tool(m_t0 + t, bs); });
    rebuild();
  }

  double time() const override { return m_t0 + m_island->time(); }
  double control_period() const override { return wl::k_guard_period; }
  void set_tool_motion(const wl::ToolSegment& seg) override { m_seg = seg; }
  void advance_to(double t) override {
    m_island->advance_to(t - m_t0);
    m_island->read(m_state);
    for (size_t k = 0; k < m_dynamic.size(); ++k) {
      sim::ContactBody& b = m_model.bodies()[m_dynamic[k]];
      b.X = {sim::Vec3(m_state[k].p), normalized(sim::Quat(m_state[k].q))};
      b.v = sim::Vec3(m_state[k].v), b.w = sim::Vec3(m_state[k].w);
    }
    place_tool(time(), m_model.bodies());
  }
  bool tool_touches(int obj) const override {
    for (const auto& p : m_model.pairs())
      if ((p.a == obj && p.b == m_n) || (p.a == m_n && p.b == obj)) return true;
    return false;
  }
  bool object_touches_other(int obj) const override {
    for (const auto& p : m_model.pairs()) {
      if (p.a != obj && p.b != obj) continue;
      int other = p.a == obj ? p.b : p.a;
      if (other != m_n) return true;
    }
    return false;
  }
  void grasp(int obj) override {
    sim::Pose X_WT = tool_pose(time());
    m_X_TH = inverse(X_WT) * m_model.bodies()[obj].X;
    m_held = obj;
    m_model.bodies()[obj].kinematic = true;
    rebuild();
  }
  void release(int obj) override {
    m_model.bodies()[obj].kinematic = false;
    m_held = -1;
    rebuild();
  }
  wl::Vec3 object_position(int obj) const override { return to_wl(m_model.bodies()[obj].X.p); }
  double max_object_speed() const override {
    double v = 0;
    for (int i = 0; i < m_n; ++i) v = std::max(v, norm(m_model.bodies()[i].v));
    return v;
  }

 private:
  sim::Pose tool_pose(double t) const {
    return {to_sim(m_seg.position(t)) + sim::Vec3{0, 0, wl::k_tip_half.z}, {}};
  }
  // The tool (and what it holds) where the segment has it at time t.
  void place_tool(double t, std::vector<sim::ContactBody>& bs) const {
    sim::ContactBody& tool = bs[m_n];
    tool.X = tool_pose(t);
    tool.v = to_sim(m_seg.velocity(t)), tool.w = {};
    if (m_held >= 0) {
      bs[m_held].X = tool.X * m_X_TH;
      bs[m_held].v = tool.v, bs[m_held].w = {};
    }
  }
  // A new Simbody system of every cube not held, from the current states.
  void rebuild() {
    double now = m_island ? time() : 0;
    m_dynamic.clear();
    m_state.clear();
    for (int i = 0; i < m_n; ++i) {
      if (i == m_held) continue;
      const sim::ContactBody& b = m_model.bodies()[i];
      m_dynamic.push_back(i);
      m_state.push_back({false, b.shape.size.array(), b.mass, b.friction, b.X.p.array(), b.X.q.array(), b.v.array(), b.w.array()});
    }
    m_model.set_dynamic(m_dynamic);
    m_island.reset();
    m_t0 = now;
    m_island = std::make_unique<sim::Island>(m_state, m_model, k_step);
  }

  sim::ContactModel m_model;
  int m_n;
  wl::ToolSegment m_seg;
  int m_held = -1;
  sim::Pose m_X_TH;
  std::vector<int> m_dynamic;
  std::vector<sim::IslandBody> m_state;
  std::unique_ptr<sim::Island> m_island;
  double m_t0 = 0;
};

}  // namespace

int main(int argc, char** argv) {
  return wl::bench_main(argc, argv, "skl_tool", [](const wl::Scene& scene) { return std::make_unique<SklToolWorld>(scene); });
}
