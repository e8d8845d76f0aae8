#include "backends/observables.hpp"

#include "kernels/reduction.hpp"

namespace jamdem {

Observables reference_observables(const System& s) {
  const Particles& p = s.p;
  const ContactParams& law = s.law;
  Observables o;
  o.ke_translational = fixed_order_sum(p.n, [&](std::size_t i) {
    return 0.5 * ((p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]) / p.inv_mass[i]);
  });
  o.ke_rotational = fixed_order_sum(
      p.n, [&](std::size_t i) { return 0.5 * ((p.omega[i] * p.omega[i]) / p.inv_inertia[i]); });
  o.kinetic_energy = o.ke_translational + o.ke_rotational;

  // Pairs: potential energy over list entries in list order.
  std::size_t pair_contacts = 0;
  const double pe_pairs = fixed_order_sum(s.nl.size(), [&](std::size_t k) {
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    const auto g = pair_geometry(p.x[i] - p.x[j], p.y[i] - p.y[j], p.diameter[i], p.diameter[j]);
    if (!g.touching) return 0.0;
    ++pair_contacts;
    return 0.5 * law.kn * (g.delta * g.delta) + 0.5 * law.kt * (s.nl.ut[k] * s.nl.ut[k]);
  });
  std::size_t wall_contacts = 0;
  std::array<double, kNumWalls> wall_force{};
  double pe_walls = 0.0;
  for (int w = 0; w < kNumWalls; ++w) {
    pe_walls += fixed_order_sum(p.n, [&](std::size_t i) {
      const double di = p.diameter[i];
      const double delta = 0.5 * di - s.box.wall_distance(w, p.x[i], p.y[i]);
      if (!(delta > 0.0)) return 0.0;
      ++wall_contacts;
      const double u = s.wall.ut[w][i];
      return 0.5 * law.kn * (delta * delta) + 0.5 * law.kt * (u * u);
    });
    wall_force[w] = fixed_order_sum(p.n, [&](std::size_t i) {
      const double di = p.diameter[i];
      const double delta = 0.5 * di - s.box.wall_distance(w, p.x[i], p.y[i]);
      if (!(delta > 0.0)) return 0.0;
      const auto r = contact_law(law, 0.0, kWallNormalX[w], kWallNormalY[w], delta,
                                 p.vx[i], p.vy[i], (di * p.omega[i]) * 0.5, 0.5 * di, 0.0,
                                 s.wall.ut[w][i]);
      return -r.fn;
    });
  }
  o.potential_energy = pe_pairs + pe_walls;
  o.n_pair_contacts = pair_contacts;
  o.n_wall_contacts = wall_contacts;
  double mean = 0.0;
  for (int w = 0; w < kNumWalls; ++w) {
    const double len = s.box.wall_length(w);
    o.wall_pressure[w] = len > 0 ? wall_force[w] / len : 0.0;
    mean += o.wall_pressure[w];
  }
  o.pressure_wall = 0.25 * mean;
  return o;
}

}  // namespace jamdem
