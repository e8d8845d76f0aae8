#pragma once
// The terms of the observables of a state (Observables: kinetic and potential energy,
// contacts, wall pressures), one element at a time. They are physics, so they are written
// here once; a backend only decides how the fixed-order sums over them are scheduled
// (backends/observables.cpp), and measure() uses the same terms.
// The contact terms are the law itself (contact_law with LawOutput::WithEnergy) evaluated
// at dt = 0, as every observer does: the forces implied by the stored u^t, nothing stored.
#include <cstddef>

#include "kernels/step_kernels.hpp"

namespace jamdem::kernels {

// Kinetic energy of slot i: translational m v^2/2 and rotational I w^2/2.
inline double kinetic_translational(const Particles& p, std::size_t i) {
  return 0.5 * ((p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]) / p.inv_mass[i]);
}
inline double kinetic_rotational(const Particles& p, std::size_t i) {
  return 0.5 * ((p.omega[i] * p.omega[i]) / p.inv_inertia[i]);
}

// Pair k of the list and the contact of slot i with wall w as observed, in the kernel
// variant F (the one the system runs in: the same bits as the general law); false when not
// touching. out.energy is the contact's elastic energy, -out.fn its push on the partner.
template <class F>
inline bool observe_pair_energy(const System& s, std::size_t k, LawResult<double>& out) {
  return eval_pair<false, F, LawOutput::WithEnergy>(s, k, 0.0, out);
}
template <class F>
inline bool observe_wall_energy(const System& s, std::size_t i, int w, LawResult<double>& out) {
  return eval_wall<false, F, LawOutput::WithEnergy>(s, i, w, 0.0, out);
}

// Pressure on wall w from the sum of -F^n of its contacts: force per unit length (0 for a
// wall of no length).
inline double wall_pressure(const Box& b, int w, double normal_force) {
  const double len = b.wall_length(w);
  return len > 0 ? normal_force / len : 0.0;
}

// The mean pressure on the walls that exist, from the sum of their wall_pressure: a wall
// of a periodic axis does not exist and reports 0, and the mean leaves it out (0 when
// both axes are periodic; docs/scenes.md, [box] boundary).
inline double mean_wall_pressure(const Box& b, double sum) {
  if (!b.periodic_any()) return 0.25 * sum;
  const int walls = (b.periodic_x ? 0 : 2) + (b.periodic_y ? 0 : 2);
  return walls > 0 ? sum / walls : 0.0;
}

}  // namespace jamdem::kernels
