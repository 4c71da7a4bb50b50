// Contact model from SIMBODY-NOTES.md (measured on this machine): block-block contact is elastic
// foundation between triangle meshes; block-table contact is Simbody's brick/half-space penalty;
// cylinders touch the table through their mesh. Brick-brick and brick-mesh pairs have no tracker
// in Simbody 3.7 (silently ignored), and each block's mesh shares a clique with the table so the
// table is not counted twice for a block.
#include "sim/dynamics.h"

#include <Simbody.h>

namespace skl::sim {

namespace {
constexpr double k_mesh_stiffness = 3e4;      // Pa; / thickness = 3e7 Pa/m (notes: 1.5e7-5e7)
constexpr double k_mesh_thickness = 1e-3;     // m
constexpr double k_table_stiffness = 1.2e4;   // brick corner penalty, N/m (notes)
constexpr double k_dissipation = 20;          // s/m, Hunt-Crossley
constexpr double k_mesh_edge = 0.02;          // m: coarser meshes are faster and still stack
constexpr double k_transition_velocity = 1e-3;  // m/s: 1e-2 lets towers creep (notes)

SimTK::Transform to_simtk(const IslandBody& b) {
  return SimTK::Transform(SimTK::Rotation(SimTK::Quaternion(b.q[3], b.q[0], b.q[1], b.q[2])),
                          SimTK::Vec3(b.p[0], b.p[1], b.p[2]));
}
}  // namespace

struct Island::Impl {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::ContactTrackerSubsystem tracker{system};
  SimTK::CompliantContactSubsystem contact{system, tracker};
  std::vector<SimTK::MobilizedBody::Free> bodies;
  std::unique_ptr<SimTK::SemiExplicitEuler2Integrator> integ;
};

Island::Island(const std::vector<IslandBody>& in, const IslandSettings& settings) : m_impl(std::make_unique<Impl>()) {
  using namespace SimTK;
  Impl& m = *m_impl;
  Force::UniformGravity(m.forces, m.matter, Vec3(0, 0, -9.81));
  m.contact.setTransitionVelocity(k_transition_velocity);

  ContactSurface table(ContactGeometry::HalfSpace(),
                       ContactMaterial(k_table_stiffness, k_dissipation, settings.table_friction,
                                       settings.table_friction * 5 / 7));
  std::vector<ContactCliqueId> cliques;
  for (size_t i = 0; i < in.size(); ++i) {
    const IslandBody& b = in[i];
    Vec3 h(b.size[0] / 2, b.size[1] / 2, b.size[2] / 2);
    double mus = b.friction, mud = b.friction * 5 / 7;
    MassProperties mp = !b.cylinder
                            ? MassProperties(b.mass, Vec3(0), UnitInertia::brick(h))
                            : MassProperties(b.mass, Vec3(0), UnitInertia::cylinderAlongZ(h[0], h[2]));
    Body::Rigid body(mp);
    int resolution = std::max(1, static_cast<int>(std::max(h[0], std::max(h[1], h[2])) * 2 / k_mesh_edge + 0.5) - 1);
    ContactMaterial mesh_material(k_mesh_stiffness, k_dissipation, mus, mud);
    if (!b.cylinder) {
      body.addContactSurface(Transform(), ContactSurface(ContactGeometry::Brick(h),
                                                         ContactMaterial(k_table_stiffness, k_dissipation, mus, mud)));
      ContactCliqueId clique = ContactSurface::createNewContactClique();
      cliques.push_back(clique);
      ContactSurface mesh(ContactGeometry::TriangleMesh(PolygonalMesh::createBrickMesh(h, resolution)), mesh_material,
                          k_mesh_thickness);
      mesh.joinClique(clique);
      body.addContactSurface(Transform(), mesh);
    } else {
      int sides = std::max(12, static_cast<int>(2 * Pi * h[0] / k_mesh_edge));
      (void)sides;
      body.addContactSurface(Transform(), ContactSurface(ContactGeometry::TriangleMesh(PolygonalMesh::createCylinderMesh(
                                                             UnitVec3(ZAxis), h[0], h[2], resolution)),
                                                         mesh_material, k_mesh_thickness));
    }
    m.bodies.emplace_back(m.matter.Ground(), Transform(), body, Transform());
  }
  for (ContactCliqueId c : cliques) table.joinClique(c);
  // HalfSpace's interior is x > 0 of its frame: turn x to -z and put the surface at the table top.
  m.matter.Ground().updBody().addContactSurface(Transform(Rotation(Pi / 2, YAxis), Vec3(0, 0, settings.table_z)), table);

  State state = m.system.realizeTopology();
  for (size_t i = 0; i < in.size(); ++i) {
    m.bodies[i].setQToFitTransform(state, to_simtk(in[i]));
    const IslandBody& b = in[i];
    m.bodies[i].setUToFitVelocity(state, SpatialVec(Vec3(b.w[0], b.w[1], b.w[2]), Vec3(b.v[0], b.v[1], b.v[2])));
  }
  m.integ = std::make_unique<SemiExplicitEuler2Integrator>(m.system);
  m.integ->setAccuracy(1e-3);
  m.integ->setConstraintTolerance(1e-4);
  m.integ->setAllowInterpolation(false);
  m.integ->initialize(state);
}

Island::~Island() = default;

void Island::advance_to(double duration) {
  // stepTo returns at once right after initialize(); loop until the time is reached.
  while (m_impl->integ->getTime() < duration - 1e-12) m_impl->integ->stepTo(duration);
}

double Island::time() const { return m_impl->integ->getTime(); }

void Island::read(std::vector<IslandBody>& out) const {
  const SimTK::State& s = m_impl->integ->getState();
  m_impl->system.realize(s, SimTK::Stage::Velocity);
  for (size_t i = 0; i < out.size(); ++i) {
    const SimTK::Transform& X = m_impl->bodies[i].getBodyTransform(s);
    SimTK::Quaternion q = X.R().convertRotationToQuaternion();
    out[i].p = {X.p()[0], X.p()[1], X.p()[2]};
    out[i].q = {q[1], q[2], q[3], q[0]};
    const SimTK::SpatialVec& V = m_impl->bodies[i].getBodyVelocity(s);
    out[i].w = {V[0][0], V[0][1], V[0][2]};
    out[i].v = {V[1][0], V[1][1], V[1][2]};
  }
}

long Island::steps() const { return m_impl->integ->getNumStepsTaken(); }

}  // namespace skl::sim
