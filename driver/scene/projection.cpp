#include "driver/scene/projection.hpp"

#include <algorithm>
#include <cmath>

namespace jamdem {

// Particle-steps a task will take: the compaction to its last goal plus its relaxations,
// each at the length measured for the network criterion (docs/scenes.md, [protocol]), capped
// by the guard: a jammed packing of the paper's disks takes about 75,000 steps (the default
// job, adams-1: median 72,500, 42,900 to 99,700), a fork below jamming ends unjammed
// after its 10,000-step window. A compaction to a static pressure relaxes about 3 probes
// before the biaxial increments (2 to 5 measured on the moduli scene from 1e-2 to 3.56e-4,
// docs/scenes.md); a p(phi) fork is below jamming under phi 0.80 (mu > 0) or 0.84 (mu = 0).
ProjectedSteps projected_particle_steps(const Scene& sc) {
  const double n = static_cast<double>(sc.count);
  if (sc.protocol.kind == Scene::Kind::Run) return {n * static_cast<double>(sc.steps), 0.0};
  constexpr double kJammed = 75000, kUnjammed = 10100;
  const auto& pr = sc.protocol;
  const double phi0 = sc.phi > 0 ? sc.phi : 0.5;
  const double cap = static_cast<double>(pr.max_relax_steps);
  double goal = 0.87, relax_steps = 0;
  if (pr.kind == Scene::Kind::PressureCurve) {
    goal = pr.phi_targets.empty() ? goal : pr.phi_targets.back();
    const double phi_j = sc.law.mu > 0 ? 0.80 : 0.84;
    for (double t : pr.phi_targets) relax_steps += std::min(cap, t < phi_j ? kUnjammed : kJammed);
  } else {
    relax_steps = (3.0 + (sc.biaxial.enabled ? sc.biaxial.increments : 0)) * std::min(cap, kJammed);
  }
  const double compaction = std::max(0.0, 1.0 - std::sqrt(phi0 / goal)) / (pr.strain_rate * sc.dt);
  return {n * compaction, n * relax_steps};
}

}  // namespace jamdem
