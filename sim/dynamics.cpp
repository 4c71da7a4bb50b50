// The only file that includes Simbody: free bodies under gravity and a ForceField, integrated by
// SemiExplicitEulerIntegrator at a fixed step (contact forces are stiff and switch on and off; a
// fixed step keeps the cost per simulated second known and the result independent of error
// estimates). The contact model and its measurements: sim/NOTATION.md, docs/ARCHITECTURE.md.
#include "sim/dynamics.h"

#include <Simbody.h>

namespace skl::sim {

namespace {

SimTK::Transform to_simtk(const IslandBody& b) {
  return SimTK::Transform(SimTK::Rotation(SimTK::Quaternion(b.q[3], b.q[0], b.q[1], b.q[2])),
                          SimTK::Vec3(b.p[0], b.p[1], b.p[2]));
}

void read_bodies(const SimTK::State& s, const std::vector<SimTK::MobilizedBody::Free>& mobods,
                 std::vector<IslandBody>& out) {
  for (size_t i = 0; i < out.size(); ++i) {
    const SimTK::Transform& X = mobods[i].getBodyTransform(s);
    SimTK::Quaternion q = X.R().convertRotationToQuaternion();
    out[i].p = {X.p()[0], X.p()[1], X.p()[2]};
    out[i].q = {q[1], q[2], q[3], q[0]};
    const SimTK::SpatialVec& V = mobods[i].getBodyVelocity(s);
    out[i].w = {V[0][0], V[0][1], V[0][2]};
    out[i].v = {V[1][0], V[1][1], V[1][2]};
  }
}

// Simbody's side of the ForceField: reads the bodies from the state, asks the field, applies.
class FieldForce : public SimTK::Force::Custom::Implementation {
 public:
  FieldForce(ForceField& field, const std::vector<SimTK::MobilizedBody::Free>& mobods, std::vector<IslandBody>& scratch)
      : m_field(field), m_mobods(mobods), m_scratch(scratch) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces, SimTK::Vector_<SimTK::Vec3>&,
                 SimTK::Vector&) const override {
    read_bodies(s, m_mobods, m_scratch);
    m_out.assign(m_scratch.size(), {});
    m_field.forces(s.getTime(), m_scratch, m_out);
    for (size_t i = 0; i < m_mobods.size(); ++i) {
      const auto& f = m_out[i];
      body_forces[m_mobods[i].getMobilizedBodyIndex()] +=
          SimTK::SpatialVec(SimTK::Vec3(f[0], f[1], f[2]), SimTK::Vec3(f[3], f[4], f[5]));
    }
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  ForceField& m_field;
  const std::vector<SimTK::MobilizedBody::Free>& m_mobods;
  std::vector<IslandBody>& m_scratch;
  mutable std::vector<std::array<double, 6>> m_out;
};

}  // namespace

struct Island::Impl {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  std::vector<SimTK::MobilizedBody::Free> bodies;
  std::vector<IslandBody> scratch, after;
  ForceField* field = nullptr;
  double step = 0;
  std::unique_ptr<SimTK::SemiExplicitEulerIntegrator> integ;
};

Island::Island(const std::vector<IslandBody>& in, ForceField& field, double step) : m_impl(std::make_unique<Impl>()) {
  using namespace SimTK;
  Impl& m = *m_impl;
  m.field = &field;
  m.step = step;
  m.scratch = in;
  m.after = in;
  Force::UniformGravity(m.forces, m.matter, Vec3(0, 0, -9.81));
  for (const IslandBody& b : in) {
    Vec3 h(b.size[0] / 2, b.size[1] / 2, b.size[2] / 2);
    MassProperties mp = b.inertia[0] > 0 ? MassProperties(b.mass, Vec3(0), Inertia(Vec3(b.inertia[0], b.inertia[1], b.inertia[2])))
                        : !b.cylinder    ? MassProperties(b.mass, Vec3(0), UnitInertia::brick(h))
                                         : MassProperties(b.mass, Vec3(0), UnitInertia::cylinderAlongZ(h[0], h[2]));
    m.bodies.emplace_back(m.matter.Ground(), Transform(), Body::Rigid(mp), Transform());
  }
  Force::Custom(m.forces, new FieldForce(field, m.bodies, m.scratch));
  State state = m.system.realizeTopology();
  for (size_t i = 0; i < in.size(); ++i) {
    m.bodies[i].setQToFitTransform(state, to_simtk(in[i]));
    const IslandBody& b = in[i];
    m.bodies[i].setUToFitVelocity(state, SpatialVec(Vec3(b.w[0], b.w[1], b.w[2]), Vec3(b.v[0], b.v[1], b.v[2])));
  }
  m.integ = std::make_unique<SemiExplicitEulerIntegrator>(m.system, step);
  m.integ->setAllowInterpolation(false);
  m.integ->initialize(state);
}

Island::~Island() = default;

void Island::advance_to(double duration) {
  Impl& m = *m_impl;
  while (m.integ->getTime() < duration - 1e-12) {
    m.integ->stepTo(m.integ->getTime() + m.step);
    const SimTK::State& s = m.integ->getState();
    m.system.realize(s, SimTK::Stage::Velocity);
    read_bodies(s, m.bodies, m.after);
    m.field->after_step(s.getTime(), m.after);
  }
}

double Island::time() const { return m_impl->integ->getTime(); }

void Island::read(std::vector<IslandBody>& out) const {
  const SimTK::State& s = m_impl->integ->getState();
  m_impl->system.realize(s, SimTK::Stage::Velocity);
  read_bodies(s, m_impl->bodies, out);
}

long Island::steps() const { return m_impl->integ->getNumStepsTaken(); }

}  // namespace skl::sim
