// p(phi) curves: one compaction per sample (particles.seed, seed + 1, ...; the first on the
// run's own system, which alone feeds the time series and /compaction); at each target
// packing fraction the state is forked, relaxed and measured while the compaction goes on;
// phi_c is estimated per sample and pooled.
#include <cstdio>

#include "driver/protocol/protocol_internal.hpp"
#include "driver/scene/setup.hpp"

namespace jamdem {

namespace {

// After a jump of sample `sample`'s compaction at packing fraction phi: a relaxed fork for
// each target passed. A fork that exists is the one being relaxed for the next target.
bool fork_points(Context& ctx, System& s, std::uint64_t k, double phi) {
  ProtocolState& st = ctx.st;
  CurveState& cv = st.curve;
  const auto& targets = ctx.pr.phi_targets;
  while (cv.next < targets.size() && phi >= targets[cv.next]) {
    if (!st.fork) ctx.begin_fork(s);
    CurvePoint c{targets[cv.next], k, cv.sample, relax_measure(ctx, *st.fork, "relax fork", false)};
    if (ctx.progress)
      std::fprintf(stderr, "jamdem: p(phi) sample %llu/%llu point %zu/%zu: phi %.4f, static p %.4e, Z %.3f%s\n",
                   static_cast<unsigned long long>(cv.sample + 1), static_cast<unsigned long long>(ctx.pr.samples),
                   cv.next + 1, targets.size(), c.r.m.phi, c.r.pressure, c.r.m.z,
                   c.r.relax.reached ? "" : " [relaxation guard hit]");
    ctx.res().curve.push_back(c);
    cv.last_fork = ctx.end_fork(c.r);
    ++cv.next;
  }
  return cv.next < targets.size();
}

// phi_c of the points of one sample (from its first point in the result on).
PhiC sample_phi_c(const Context& ctx, const std::vector<CurvePoint>& curve, std::size_t first) {
  std::vector<double> phi, p;
  for (std::size_t k = first; k < curve.size(); ++k) {
    phi.push_back(curve[k].r.m.phi);
    p.push_back(curve[k].r.pressure);
  }
  return estimate_phi_c(phi, p, ctx.pr.phi_c_threshold, ctx.pr.phi_c_fit_max_pressure);
}

}  // namespace

void pressure_curve(Context& ctx, System& s) {
  ProtocolState& st = ctx.st;
  CurveState& cv = st.curve;
  ProtocolResult& res = ctx.res();
  for (; cv.sample < ctx.pr.samples; ++cv.sample) {
    if (!st.compact.active) {  // the sample begins (else its compaction goes on)
      // The last sample's path leads to the run's state: it alone feeds the time series
      // and /compaction (the earlier samples' paths are not kept).
      st.main_path = cv.sample + 1 == ctx.pr.samples;
      if (cv.sample > 0) {
        Scene other = ctx.sc;
        other.seed = ctx.sc.seed + cv.sample;
        build_system(other, s);
        if (st.main_path) ctx.restart_path(s);
      }
      cv.next = 0;
      cv.first = res.curve.size();
    }
    compact(ctx, s, ctx.pr.phi_targets.back(),
            [&](System& state, std::uint64_t k, double phi, double) { return fork_points(ctx, state, k, phi); });
    res.phi_c_samples.push_back(sample_phi_c(ctx, res.curve, cv.first));
  }
  res.phi_c = pool_phi_c(res.phi_c_samples);
  res.final = res.curve.back().r;
  res.has_final = true;
  ctx.take_path_of(cv.last_fork);
  s = *cv.last_fork.system;
  cv.last_fork = RelaxedFork{};
}

}  // namespace jamdem
