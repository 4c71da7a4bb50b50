#include <algorithm>
#include <cmath>

#include "sim/rng.h"
#include "sim/world.h"

namespace skl::sim {

format::Scene perturb(const format::Scene& scene, const Perturbation& p, std::uint64_t seed) {
  format::Scene out = scene;
  Rng rng(seed);
  for (auto& o : out.objects) {
    // Four draws for every object, rigid or not, so each object's perturbation depends only on
    // the seed and its position in the list.
    double r = std::sqrt(rng.uniform()) * p.jitter_mm / 1000, a = rng.uniform(0, 2 * k_pi);
    double dyaw = rad(rng.uniform(-p.jitter_deg, p.jitter_deg));
    double fscale = 1 + rng.uniform(-p.friction_scale, p.friction_scale);
    if (o.type == "zone" || o.category != "rigid") continue;
    o.position[0] += r * std::cos(a);
    o.position[1] += r * std::sin(a);
    Quat q = normalized(quat_from_yaw(dyaw) * Quat(o.quaternion));
    o.quaternion = q.array();
    if (p.friction_scale > 0) o.friction = std::max(0.0, (o.friction ? *o.friction : k_default_friction) * fscale);
  }
  return out;
}

}  // namespace skl::sim
