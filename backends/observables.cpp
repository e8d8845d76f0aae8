#include "backends/observables.hpp"

#include <vector>

#include "kernels/reduction.hpp"

namespace jamdem {

namespace {

// Fixed-order sum (kernels/reduction.hpp) with the chunk sums computed on `threads`
// threads; term(i, count) returns the term of index i and may add to a per-chunk count.
template <class F>
double chunked(std::size_t n, int threads, std::size_t* count, F&& term) {
  const std::size_t nc = (n + kReduceChunk - 1) / kReduceChunk;
  std::vector<double> sums(nc, 0.0);
  std::vector<std::size_t> counts(nc, 0);
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (std::size_t c = 0; c < nc; ++c) {
    const std::size_t b = c * kReduceChunk, e = b + kReduceChunk < n ? b + kReduceChunk : n;
    double s = 0.0;
    std::size_t k = 0;
    for (std::size_t i = b; i < e; ++i) s += term(i, k);
    sums[c] = s;
    counts[c] = k;
  }
  double total = 0.0;
  for (std::size_t c = 0; c < nc; ++c) {
    total += sums[c];
    if (count) *count += counts[c];
  }
  return total;
}

}  // namespace

Observables compute_observables(const System& s, int threads) {
  const Particles& p = s.p;
  const ContactParams& law = s.law;
  Observables o;
  // With mu = 0 the tangential spring exerts no force (F^t is capped at 0), so its energy
  // is not counted; the frictionless kernel variant keeps no u^t at all.
  const bool tangential = !(law.mu == 0.0);
  o.ke_translational = chunked(p.n, threads, nullptr, [&](std::size_t i, std::size_t&) {
    return 0.5 * ((p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]) / p.inv_mass[i]);
  });
  o.ke_rotational = chunked(p.n, threads, nullptr, [&](std::size_t i, std::size_t&) {
    return 0.5 * ((p.omega[i] * p.omega[i]) / p.inv_inertia[i]);
  });
  o.kinetic_energy = o.ke_translational + o.ke_rotational;

  const double pe_pairs = chunked(s.nl.size(), threads, &o.n_pair_contacts, [&](std::size_t k, std::size_t& c) {
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    const auto g = pair_geometry(p.x[i] - p.x[j], p.y[i] - p.y[j], p.diameter[i], p.diameter[j]);
    if (!g.touching) return 0.0;
    ++c;
    const double u = tangential ? s.nl.ut[k] : 0.0;
    return 0.5 * law.kn * (g.delta * g.delta) + (tangential ? 0.5 * law.kt * (u * u) : 0.0);
  });
  double pe_walls = 0.0;
  double mean = 0.0;
  for (int w = 0; w < kNumWalls; ++w) {
    pe_walls += chunked(p.n, threads, &o.n_wall_contacts, [&](std::size_t i, std::size_t& c) {
      const double delta = 0.5 * p.diameter[i] - s.box.wall_distance(w, p.x[i], p.y[i]);
      if (!(delta > 0.0)) return 0.0;
      ++c;
      const double u = tangential ? s.wall.ut[w][i] : 0.0;
      return 0.5 * law.kn * (delta * delta) + (tangential ? 0.5 * law.kt * (u * u) : 0.0);
    });
    const double force = chunked(p.n, threads, nullptr, [&](std::size_t i, std::size_t&) {
      const double di = p.diameter[i];
      const double delta = 0.5 * di - s.box.wall_distance(w, p.x[i], p.y[i]);
      if (!(delta > 0.0)) return 0.0;
      // dt = 0: the force implied by the stored u^t
      const auto r = contact_law(law, 0.0, kWallNormalX[w], kWallNormalY[w], delta, p.vx[i], p.vy[i],
                                 (di * p.omega[i]) * 0.5, 0.5 * di, 0.0, tangential ? s.wall.ut[w][i] : 0.0);
      return -r.fn;
    });
    const double len = s.box.wall_length(w);
    o.wall_pressure[w] = len > 0 ? force / len : 0.0;
    mean += o.wall_pressure[w];
  }
  o.potential_energy = pe_pairs + pe_walls;
  o.pressure_wall = 0.25 * mean;
  return o;
}

}  // namespace jamdem
