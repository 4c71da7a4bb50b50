// Bullet 3.24 (double precision) running the bench/sim workload (workload.h, README.md).
//
// A btDiscreteDynamicsWorld with the sequential-impulse solver, dt 1 ms, 10 iterations, Bullet's
// default sleeping and a sweep-and-prune broadphase (see make_broadphase). The tool is a kinematic box driven through its motion state; the suction
// weld is a btFixedConstraint added at grasp and removed at release, and the held cube is kept
// awake (DISABLE_DEACTIVATION) while held: welded to a kinematic body it would fall asleep in
// mid-air after 2 s.
//
// `--replay RECORDING` (replay.h) moves skl's recorded arm instead: each link a kinematic
// cylinder, the cup's weld the same kind of fixed constraint; `--awake` keeps every cube out of
// Bullet's sleeping.
#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <memory>
#include <vector>

#include "replay.h"
#include "workload.h"

namespace {

using skl_bench::Vec3;

constexpr double k_dt = 0.001;  // s
constexpr int k_solver_iterations = 10;
// Bullet multiplies the two bodies' coefficients; sqrt gives k_friction for every pair.
const double k_body_friction = std::sqrt(skl_bench::k_friction);
// Boxes are rounded by their collision margin, which Bullet's 0.04 default would make larger
// than these cubes; btBoxShape keeps the outer extents and shrinks the core.
constexpr double k_margin = 0.001;  // m

btVector3 bt(const Vec3& v) { return {v.x, v.y, v.z}; }

// Bullet puts to sleep whole simulation islands, and it unites two bodies into one island when
// their broadphase proxies overlap. btDbvtBroadphase fattens a moving proxy by 5 cm a side (a
// compile-time margin sized for metre-scale bodies), so 4 cm cubes 6 cm apart all land in one
// island and none sleeps while anything moves: 2.3x slower at N=30 (README.md). Sweep-and-prune
// uses the true bounds (plus the 2 cm contact threshold), so idle cubes sleep on their own.
std::unique_ptr<btBroadphaseInterface> make_broadphase() {
  const btVector3 lo(-0.5, -1.0, -0.5), hi(1.5, 1.0, 1.0);  // m, around the table, in W
  return std::make_unique<btAxisSweep3>(lo, hi);
}

// Adds a rigid body (mass 0: static, or kinematic with a motion state) at X_WB to `world`, owned
// by `bodies`, with every body's friction and no restitution.
btRigidBody* add_rigid_body(btDiscreteDynamicsWorld& world, std::vector<std::unique_ptr<btRigidBody>>& bodies,
                            btCollisionShape* shape, double mass, const btTransform& X, btMotionState* motion) {
  btVector3 inertia(0, 0, 0);
  if (mass > 0) shape->calculateLocalInertia(mass, inertia);
  btRigidBody::btRigidBodyConstructionInfo info(mass, motion, shape, inertia);
  info.m_startWorldTransform = X;
  info.m_friction = k_body_friction;
  info.m_restitution = 0;
  bodies.push_back(std::make_unique<btRigidBody>(info));
  world.addRigidBody(bodies.back().get());
  return bodies.back().get();
}

class BulletWorld final : public skl_bench::World {
 public:
  explicit BulletWorld(const skl_bench::Scene& scene) {
    using namespace skl_bench;
    m_config = std::make_unique<btDefaultCollisionConfiguration>();
    m_dispatcher = std::make_unique<btCollisionDispatcher>(m_config.get());
    m_broadphase = make_broadphase();
    m_solver = std::make_unique<btSequentialImpulseConstraintSolver>();
    m_world = std::make_unique<btDiscreteDynamicsWorld>(m_dispatcher.get(), m_broadphase.get(),
                                                        m_solver.get(), m_config.get());
    m_world->setGravity({0, 0, -k_gravity});
    m_world->getSolverInfo().m_numIterations = k_solver_iterations;

    // Table: a static box whose top face is at k_table_top_z.
    m_table_shape = box_shape(k_table_half);
    add_body(m_table_shape.get(), 0.0, k_table_centre, nullptr);

    // Tool: a kinematic tip box, its centre k_tip_half.z above E.
    m_tip_shape = box_shape(k_tip_half);
    btTransform X_WT(btQuaternion::getIdentity(), bt(tip_centre(k_tool_start)));
    m_tool_motion = std::make_unique<btDefaultMotionState>(X_WT);
    m_tool = add_body(m_tip_shape.get(), 0.0, tip_centre(k_tool_start), m_tool_motion.get());
    m_tool->setCollisionFlags(m_tool->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    m_tool->setActivationState(DISABLE_DEACTIVATION);

    m_cube_shape = box_shape({k_cube_half, k_cube_half, k_cube_half});
    for (const Vec3& p : scene.objects) m_cubes.push_back(add_body(m_cube_shape.get(), k_cube_mass, p, nullptr));
    m_welds.resize(m_cubes.size());
    m_segment = ToolSegment::hold(0, k_tool_start);
  }

  ~BulletWorld() override {
    for (auto& w : m_welds)
      if (w) m_world->removeConstraint(w.get());
    for (auto& b : m_bodies) m_world->removeRigidBody(b.get());
  }

  double time() const override { return m_steps * k_dt; }
  double control_period() const override { return std::max(skl_bench::k_guard_period, k_dt); }
  void set_tool_motion(const skl_bench::ToolSegment& seg) override { m_segment = seg; }

  void advance_to(double t) override {
    while (time() < t - 1e-9) {
      // Where the tool is at the end of the step; Bullet derives its velocity from the change.
      const btTransform X_WT(btQuaternion::getIdentity(), bt(tip_centre(m_segment.position(time() + k_dt))));
      m_tool_motion->setWorldTransform(X_WT);
      m_world->stepSimulation(k_dt, 0);  // maxSubSteps 0: exactly one step of k_dt
      ++m_steps;
    }
  }

  bool tool_touches(int obj) const override { return touching(obj, true); }
  bool object_touches_other(int obj) const override { return touching(obj, false); }

  void grasp(int obj) override {
    btRigidBody* cube = m_cubes[obj];
    const btTransform X_TB = m_tool->getWorldTransform().inverse() * cube->getWorldTransform();
    m_welds[obj] = std::make_unique<btFixedConstraint>(*m_tool, *cube, X_TB, btTransform::getIdentity());
    m_world->addConstraint(m_welds[obj].get(), /*disableCollisionsBetweenLinkedBodies=*/true);
    cube->setActivationState(DISABLE_DEACTIVATION);
  }
  void release(int obj) override {
    if (!m_welds[obj]) return;
    m_world->removeConstraint(m_welds[obj].get());
    m_welds[obj].reset();
    m_cubes[obj]->forceActivationState(ACTIVE_TAG);
    m_cubes[obj]->activate(true);
  }

  Vec3 object_position(int obj) const override {
    const btVector3& p = m_cubes[obj]->getCenterOfMassPosition();
    return {p.x(), p.y(), p.z()};
  }
  double max_object_speed() const override {
    double v2 = 0;
    for (const btRigidBody* b : m_cubes) v2 = std::max(v2, double(b->getLinearVelocity().length2()));
    return std::sqrt(v2);
  }

 private:
  static Vec3 tip_centre(const Vec3& p_WE) { return p_WE + Vec3{0, 0, skl_bench::k_tip_half.z}; }

  static std::unique_ptr<btBoxShape> box_shape(const Vec3& half) {
    auto s = std::make_unique<btBoxShape>(bt(half));
    s->setMargin(k_margin);
    return s;
  }

  btRigidBody* add_body(btCollisionShape* shape, double mass, const Vec3& p, btMotionState* motion) {
    return add_rigid_body(*m_world, m_bodies, shape, mass, btTransform(btQuaternion::getIdentity(), bt(p)), motion);
  }

  // Contact points of the last step between cube `obj` and the tool (with_tool) or anything but
  // the tool, at zero or negative distance.
  bool touching(int obj, bool with_tool) const {
    const btCollisionObject* cube = m_cubes[obj];
    const int n = m_dispatcher->getNumManifolds();
    for (int i = 0; i < n; ++i) {
      const btPersistentManifold* m = m_dispatcher->getManifoldByIndexInternal(i);
      const btCollisionObject* a = m->getBody0();
      const btCollisionObject* b = m->getBody1();
      if (a != cube && b != cube) continue;
      const btCollisionObject* other = a == cube ? b : a;
      if ((other == m_tool) != with_tool) continue;
      for (int k = 0; k < m->getNumContacts(); ++k)
        if (m->getContactPoint(k).getDistance() <= 0) return true;
    }
    return false;
  }

  std::unique_ptr<btDefaultCollisionConfiguration> m_config;
  std::unique_ptr<btCollisionDispatcher> m_dispatcher;
  std::unique_ptr<btBroadphaseInterface> m_broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> m_solver;
  std::unique_ptr<btDiscreteDynamicsWorld> m_world;
  std::unique_ptr<btBoxShape> m_table_shape, m_tip_shape, m_cube_shape;
  std::unique_ptr<btDefaultMotionState> m_tool_motion;
  std::vector<std::unique_ptr<btRigidBody>> m_bodies;  // table, tool, cubes
  btRigidBody* m_tool = nullptr;
  std::vector<btRigidBody*> m_cubes;
  std::vector<std::unique_ptr<btFixedConstraint>> m_welds;  // per cube, set while held
  long m_steps = 0;
  skl_bench::ToolSegment m_segment;
};


// skl's recorded arm (replay.h) in Bullet: the same world settings as BulletWorld; each link a
// kinematic btCylinderShapeZ (radius, half length; 1 mm margin) moved through its motion state
// to the recording's frame at the end of each step; the suction a btFixedConstraint from the cup
// (the last link) to the cube. Cubes start asleep (they rest on the table, as skl's do) and sleep
// as Bullet's defaults say, or are never asleep (awake).
class BulletReplay final : public skl_bench::ReplayWorld {
 public:
  BulletReplay(const skl_bench::Recording& rec, bool awake) : m_awake(awake) {
    using namespace skl_bench;
    m_config = std::make_unique<btDefaultCollisionConfiguration>();
    m_dispatcher = std::make_unique<btCollisionDispatcher>(m_config.get());
    m_broadphase = make_broadphase();
    m_solver = std::make_unique<btSequentialImpulseConstraintSolver>();
    m_world = std::make_unique<btDiscreteDynamicsWorld>(m_dispatcher.get(), m_broadphase.get(), m_solver.get(),
                                                        m_config.get());
    m_world->setGravity({0, 0, -k_gravity});
    m_world->getSolverInfo().m_numIterations = k_solver_iterations;
    m_shapes.push_back(std::make_unique<btBoxShape>(bt(k_table_half)));
    m_shapes.back()->setMargin(k_margin);
    add_body(m_shapes.back().get(), 0.0, btTransform(btQuaternion::getIdentity(), bt(k_table_centre)), nullptr);
    for (int k = 0; k < rec.links(); ++k) {
      const double r = rec.radius[static_cast<size_t>(k)], h = rec.half_length[static_cast<size_t>(k)];
      m_shapes.push_back(std::make_unique<btCylinderShapeZ>(btVector3(r, r, h)));
      m_shapes.back()->setMargin(k_margin);
      const btTransform X = transform(rec.frames[0].links[static_cast<size_t>(k)]);
      m_motions.push_back(std::make_unique<btDefaultMotionState>(X));
      btRigidBody* link = add_body(m_shapes.back().get(), 0.0, X, m_motions.back().get());
      link->setCollisionFlags(link->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
      link->setActivationState(DISABLE_DEACTIVATION);
      m_links.push_back(link);
    }
    m_shapes.push_back(std::make_unique<btBoxShape>(btVector3(k_cube_half, k_cube_half, k_cube_half)));
    m_shapes.back()->setMargin(k_margin);
    for (const Vec3& p : rec.initial) {
      btRigidBody* cube =
          add_body(m_shapes.back().get(), k_cube_mass, btTransform(btQuaternion::getIdentity(), bt(p)), nullptr);
      // At rest on the table: asleep from the start, as skl's cubes are (what touches it wakes it);
      // awake: never asleep.
      cube->setActivationState(awake ? DISABLE_DEACTIVATION : ISLAND_SLEEPING);
      m_cubes.push_back(cube);
    }
    m_welds.resize(m_cubes.size());
  }
  ~BulletReplay() override {
    for (auto& w : m_welds)
      if (w) m_world->removeConstraint(w.get());
    for (auto& b : m_bodies) m_world->removeRigidBody(b.get());
  }

  double step() const override { return k_dt; }
  void step_to(const std::vector<skl_bench::LinkPose>& links) override {
    for (size_t k = 0; k < links.size(); ++k) m_motions[k]->setWorldTransform(transform(links[k]));
    m_world->stepSimulation(k_dt, 0);  // exactly one step of k_dt
    for (const btRigidBody* c : m_cubes)
      if (c->isActive()) m_body_s += k_dt;
  }
  void grasp(int obj) override {
    btRigidBody* cup = m_links.back();
    btRigidBody* cube = m_cubes[obj];
    const btTransform X_CB = cup->getWorldTransform().inverse() * cube->getWorldTransform();
    m_welds[obj] = std::make_unique<btFixedConstraint>(*cup, *cube, X_CB, btTransform::getIdentity());
    m_world->addConstraint(m_welds[obj].get(), /*disableCollisionsBetweenLinkedBodies=*/true);
    // The held cube touches no link, as in skl (kinematic pairs have no contact there).
    for (btRigidBody* link : m_links) cube->setIgnoreCollisionCheck(link, true);
    cube->setActivationState(DISABLE_DEACTIVATION);
  }
  void release(int obj) override {
    if (!m_welds[obj]) return;
    m_world->removeConstraint(m_welds[obj].get());
    m_welds[obj].reset();
    for (btRigidBody* link : m_links) m_cubes[obj]->setIgnoreCollisionCheck(link, false);
    if (!m_awake) m_cubes[obj]->forceActivationState(ACTIVE_TAG);
    m_cubes[obj]->activate(true);
  }
  Vec3 object_position(int obj) const override {
    const btVector3& p = m_cubes[obj]->getCenterOfMassPosition();
    return {p.x(), p.y(), p.z()};
  }
  double body_seconds() const override { return m_body_s; }

 private:
  static btTransform transform(const skl_bench::LinkPose& l) {
    return btTransform(btQuaternion(l.q.x, l.q.y, l.q.z, l.q.w), bt(l.p));
  }
  btRigidBody* add_body(btCollisionShape* shape, double mass, const btTransform& X, btMotionState* motion) {
    return add_rigid_body(*m_world, m_bodies, shape, mass, X, motion);
  }

  bool m_awake;
  std::unique_ptr<btDefaultCollisionConfiguration> m_config;
  std::unique_ptr<btCollisionDispatcher> m_dispatcher;
  std::unique_ptr<btBroadphaseInterface> m_broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> m_solver;
  std::unique_ptr<btDiscreteDynamicsWorld> m_world;
  std::vector<std::unique_ptr<btConvexInternalShape>> m_shapes;
  std::vector<std::unique_ptr<btDefaultMotionState>> m_motions;
  std::vector<std::unique_ptr<btRigidBody>> m_bodies;  // table, links, cubes
  std::vector<btRigidBody*> m_links, m_cubes;
  std::vector<std::unique_ptr<btFixedConstraint>> m_welds;
  double m_body_s = 0;
};

}  // namespace

int main(int argc, char** argv) {
  if (skl_bench::wants_replay(argc, argv))
    return skl_bench::replay_main(argc, argv, "bullet", [](const skl_bench::Recording& rec, bool awake) {
      return std::make_unique<BulletReplay>(rec, awake);
    });
  return skl_bench::bench_main(argc, argv, "bullet", [](const skl_bench::Scene& scene) {
    return std::make_unique<BulletWorld>(scene);
  });
}
