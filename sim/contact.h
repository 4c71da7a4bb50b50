// Contact between the scene's bodies, the table, the arm's links and the held object, computed
// exactly on the shapes and applied as compliant forces (sim/NOTATION.md "Contact"). Plain data,
// no Simbody: sim/dynamics.cpp asks for the forces through Island's ForceField.
//
// - Where: the contact manifold of two convex hulls (boxes exactly, cylinders and arm links as
//   prisms) by the separating-axis test and clipping of the incident face against the reference
//   face, so a block resting on another is held at the corners of the overlap of their faces —
//   the full footprint, as a rigid body is.
// - Normal force: a linear spring-damper per point on the penetration depth (capped), stiffness
//   chosen from the lighter body's mass so every contact has the same natural frequency.
// - Friction: a stick point per contact point (a tangential spring-damper anchored where the two
//   surfaces met), capped at mu * normal force, where it slides and the anchor follows. So a body
//   at rest under a load friction can bear does not creep, as it would with regularised friction.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/dynamics.h"
#include "sim/geometry.h"
#include "sim/math.h"

namespace skl::sim {

// A convex hull in W with faces (each a loop of vertex indices, counter-clockwise seen from
// outside) and edges, for manifolds.
struct Hull {
  struct Face {
    Vec3 normal;  // outward, unit
    double offset = 0;  // dot(normal, x) <= offset inside
    std::vector<int> loop;
  };
  struct Edge {
    int a = 0, b = 0;  // vertex indices
    int dir = 0;       // index into edge_dirs
  };
  std::vector<Vec3> vertices;
  std::vector<Face> faces;
  std::vector<Edge> edges;
  std::vector<Vec3> edge_dirs;  // distinct directions (up to sign)
  Vec3 centre;
};

// Boxes exactly; a cylinder as a prism of `sides` sides with the mean of the inscribed and
// circumscribed radii (as geometry.h's polytopes).
Hull hull_of(const Shape& shape, const Pose& X_WB, int sides = 24);
// A capsule from a to b of radius r as a 12-sided prism of length |b - a| + 2r (the arm's links).
Hull hull_of_capsule(Vec3 a, Vec3 b, double r);

struct ContactPoint {
  Vec3 p;             // W: midway between the two surfaces
  Vec3 n;             // unit, from A to B (the force on B is along +n)
  double depth = 0;   // penetration, > 0
  std::uint64_t feature = 0;  // which features of the two hulls make it (stable while they touch)
};

// Points where A and B interpenetrate, or are closer than `skin` (depth = penetration + skin);
// empty when they are apart.
std::vector<ContactPoint> manifold(const Hull& a, const Hull& b, double skin = 0);
// Points of B below the table top z0 + skin (A is the table, n = +z).
std::vector<ContactPoint> manifold_table(const Hull& b, double z0, double skin = 0);

// A body as the contact model sees it: dynamic (integrated by Simbody) or kinematic (the arm's
// links and the held object: moved by the arm, pushed against, never pushed back).
struct ContactBody {
  Shape shape;
  bool capsule = false;   // kinematic arm link: shape unused, a..b radius r
  Vec3 a, b;
  double r = 0;
  Pose X;                 // W
  Vec3 v, w;              // of the centre, W
  double mass = 0;        // kg; kinematic bodies: unused
  double friction = 0;    // static coefficient; dynamic is 5/7 of it
  bool kinematic = false;
  bool active = true;     // inactive bodies (asleep, zones) take no part
  bool no_table = false;  // never in contact with the table (the arm's base stands on it)
};

struct ContactParams {
  double table_z = -0.001;
  double table_friction = 0.7;
  double frequency_hz = 150;   // natural frequency of every contact (the lighter body on it)
  double damping_ratio = 0.4;
  double max_depth = 2e-3;     // m: the spring does not grow beyond this depth
};

// What one pair of bodies exchanged in the last evaluation (for the account and protective stops).
struct PairContact {
  int a = -1, b = -1;  // body indices, -1 the table
  Vec3 force_on_b;     // N, W
  Vec3 at;             // mean contact point
  double depth = 0;    // deepest penetration (m)
  double elastic = 0;  // N: the springs' force without the depth cap (how hard they are pressed)
};

class ContactModel : public ForceField {
 public:
  explicit ContactModel(ContactParams params) : m_params(params) {}
  const ContactParams& params() const { return m_params; }
  // bodies: dynamic and kinematic, indices as in the island's order for the dynamic ones
  // (`dynamic[k]` is the index into `bodies` of the island's body k).
  void set_bodies(std::vector<ContactBody> bodies, std::vector<int> dynamic = {});
  void set_dynamic(std::vector<int> dynamic) { m_dynamic = std::move(dynamic); }
  // Called after every evaluation with its pairs.
  void set_observer(std::function<void(const std::vector<PairContact>&)> f) { m_observer = std::move(f); }
  std::vector<ContactBody>& bodies() { return m_bodies; }
  const std::vector<ContactBody>& bodies() const { return m_bodies; }
  // The contact skin: a body resting on four or more points of the table or of a body that
  // stays put is held exactly where it touches (its springs are compressed by this at zero
  // penetration, which holds its weight: g / omega^2, 11 micrometres at 150 Hz).
  double rest_depth() const {
    double omega = 2 * 3.14159265358979323846 * m_params.frequency_hz;
    return 9.81 / (omega * omega);
  }
  const std::vector<PairContact>& pairs() const { return m_pairs; }
  // Called with the time before each evaluation: moves the kinematic bodies along the arm's path.
  void set_kinematic_motion(std::function<void(double t, std::vector<ContactBody>&)> move) { m_move = std::move(move); }
  // Drops every stick point (bodies renumbered).
  void forget() { m_anchors.clear(); }

  // ForceField: forces and torques on the island's bodies from their states.
  void forces(double t, const std::vector<IslandBody>& island, std::vector<std::array<double, 6>>& out) override;
  void after_step(double t, const std::vector<IslandBody>& island) override;

  // The same computation on `bodies()` as they are (no island); fills pairs().
  void evaluate();

 private:
  struct Anchor {
    Vec3 on_a, on_b;  // the two material points, in the frames of A and B
  };
  using Key = std::pair<std::uint64_t, std::uint64_t>;  // pair, feature
  ContactParams m_params;
  std::vector<ContactBody> m_bodies;
  std::vector<int> m_dynamic;
  std::vector<std::pair<Key, Anchor>> m_anchors, m_next;  // m_anchors sorted by key
  std::vector<PairContact> m_pairs;
  std::vector<Hull> m_local, m_hulls;  // per body: in its own frame, and in W now
  std::vector<std::pair<double, double>> m_capsule_size;  // radius, length of m_local's link hulls
  std::vector<Aabb> m_boxes;
  std::vector<bool> m_built;
  std::vector<Vec3> m_force, m_torque;
  bool m_evaluated = false;
  void compute();
  void keep_anchors();
  std::function<void(double, std::vector<ContactBody>&)> m_move;
  std::function<void(const std::vector<PairContact>&)> m_observer;
};

// Combined friction of two surfaces (as Simbody's: 2 mu1 mu2 / (mu1 + mu2)).
double combined_friction(double a, double b);

}  // namespace skl::sim
