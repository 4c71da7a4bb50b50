// Internal to sim/: one Simbody system for the awake bodies of a world (an "island"). Built from
// plain data, stepped, read back. Simbody's headers stay in dynamics.cpp, which is compiled as
// C++17: Simbody 3.7's id types have ambiguous operator== under C++20's rewritten comparisons,
// so this header is plain C++17 too (no sim/math.h).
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
};

struct IslandSettings {
  double table_z = -0.001;  // m, the table top
  double table_friction = 0.7;
};

class Island {
 public:
  // Builds the system: the table (a half-space), each body free, with gravity.
  Island(const std::vector<IslandBody>& bodies, const IslandSettings& settings);
  ~Island();
  Island(const Island&) = delete;
  Island& operator=(const Island&) = delete;

  // Integrates until `duration` seconds after the island was built.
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
