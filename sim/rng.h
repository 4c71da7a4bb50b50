// The one random number generator of sim/: splitmix64, seeded explicitly and recorded by the
// caller (no global RNG). Its doubles are defined bit for bit here, unlike the standard
// library's distributions, so a seed gives the same scene on every platform.
#pragma once

#include <cstdint>

namespace skl::sim {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : m_state(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (m_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

 private:
  std::uint64_t m_state;
};

}  // namespace skl::sim
