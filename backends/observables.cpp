#include "backends/observables.hpp"

#include <vector>

#include "kernels/observe.hpp"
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
  Observables o;
  o.ke_translational =
      chunked(p.n, threads, nullptr, [&](std::size_t i, std::size_t&) { return kernels::kinetic_translational(p, i); });
  o.ke_rotational =
      chunked(p.n, threads, nullptr, [&](std::size_t i, std::size_t&) { return kernels::kinetic_rotational(p, i); });
  o.kinetic_energy = o.ke_translational + o.ke_rotational;

  // The contact terms are the law's (kernels/observe.hpp), in the system's kernel variant.
  double pe_pairs = 0.0, pe_walls = 0.0, mean = 0.0;
  with_variant(s.variant, [&]<class F>() {
    pe_pairs = chunked(s.nl.size(), threads, &o.n_pair_contacts, [&](std::size_t k, std::size_t& c) {
      LawResult<double> r;
      if (!kernels::observe_pair_energy<F>(s, k, r)) return 0.0;
      ++c;
      return r.energy;
    });
    for (int w = 0; w < kNumWalls; ++w) {
      if (!s.box.has_wall(w)) continue;  // a periodic axis: no wall, pressure 0
      pe_walls += chunked(p.n, threads, &o.n_wall_contacts, [&](std::size_t i, std::size_t& c) {
        LawResult<double> r;
        if (!kernels::observe_wall_energy<F>(s, i, w, r)) return 0.0;
        ++c;
        return r.energy;
      });
      const double force = chunked(p.n, threads, nullptr, [&](std::size_t i, std::size_t&) {
        LawResult<double> r;
        return kernels::observe_wall_energy<F>(s, i, w, r) ? -r.fn : 0.0;
      });
      o.wall_pressure[w] = kernels::wall_pressure(s.box, w, force);
      mean += o.wall_pressure[w];
    }
  });
  o.potential_energy = pe_pairs + pe_walls;
  o.pressure_wall = kernels::mean_wall_pressure(s.box, mean);
  return o;
}

}  // namespace jamdem
