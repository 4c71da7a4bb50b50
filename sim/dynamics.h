// Internal to sim/: one Simbody system for the awake bodies of a world (an "island"). Built from
// plain data, stepped at a fixed step, read back. Contact is not Simbody's: every force but
// gravity comes from a ForceField (sim/contact.cpp), asked at every step. Simbody's headers stay
// in dynamics.cpp, which is compiled as C++17: Simbody 3.7's id types have ambiguous operator==
// under C++20's rewritten comparisons, so this header is plain C++17 too (no sim/math.h).
#pragma once

#include <array>
#include <memory>
#include <vector>

namespace skl::sim {

struct IslandBody {
  bool cylinder = false;           // else a box
  std::array<double, 3> size{};    // full extents in the body frame (cylinder: diameter, -, height)
  double mass = 0;                 // kg
  double friction = 0;             // static coefficient; dynamic = 5/7 of it
  std::array<double, 3> p{};       // centre in W
  std::array<double, 4> q{0, 0, 0, 1};  // R_WB, x y z w
  std::array<double, 3> v{}, w{};  // linear velocity of the centre, angular velocity, in W
  // Principal moments of inertia about the centre, body frame (kg m^2); all 0: those of a
  // uniform solid of `mass` and the shape.
  std::array<double, 3> inertia{};
};

// Forces on the island's bodies other than gravity.
class ForceField {
 public:
  virtual ~ForceField() = default;
  // out[k] = {torque about body k's centre, force at its centre}, in W; `bodies` are the states
  // at time t (since the island was built).
  virtual void forces(double t, const std::vector<IslandBody>& bodies, std::vector<std::array<double, 6>>& out) = 0;
  // After every step, with the states at its end.
  virtual void after_step(double t, const std::vector<IslandBody>& bodies) = 0;
};

class Island {
 public:
  // Builds the system: each body free, with gravity and `field`'s forces (which must outlive the
  // island), integrated by semi-explicit Euler at a fixed step of `step` seconds.
  Island(const std::vector<IslandBody>& bodies, ForceField& field, double step);
  ~Island();
  Island(const Island&) = delete;
  Island& operator=(const Island&) = delete;

  // Integrates until `duration` seconds after the island was built (a whole number of steps: the
  // last step may end up to one step later).
  void advance_to(double duration);
  double time() const;
  // Poses and velocities of the bodies now, in the order given.
  void read(std::vector<IslandBody>& bodies) const;
  long steps() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace skl::sim
