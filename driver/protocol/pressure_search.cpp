// The stop by the static pressure of relaxed forks (docs/model.md, choice 7): the compaction
// is probed (a stored jump state forked and relaxed) once the dynamic wall pressure reaches
// the target, and after a probe below it once the dynamic pressure has risen by what the
// static one lacked (at the latest probe_every jumps on). The last keep_states jump states
// are stored, so once a probe reaches the target the first jump whose relaxed pressure does
// is found inside the bracket between the last probe below and that one. The main system
// becomes that relaxed fork. Every decision follows from the probes made, which are kept,
// so a resumed search makes the same ones again and goes on with the fork being relaxed.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "driver/protocol/protocol_internal.hpp"

namespace jamdem {

namespace {

// The relaxed probe of jump k: made once (a fork of the stored jump state relaxed and
// measured), then remembered.
const Relaxed& probe(Context& ctx, std::uint64_t k) {
  ProtocolState& st = ctx.st;
  PressureSearch& ps = st.search;
  auto it = ps.probed.find(k);
  if (it != ps.probed.end()) return it->second.r;
  if (!st.fork) {  // none is being relaxed: fork the stored state of jump k
    const System* src = nullptr;
    for (const auto& [kk, state] : ps.kept)
      if (kk == k) src = &state;
    if (!src) throw std::logic_error("pressure_target: jump " + std::to_string(k) + " is no longer stored");
    ctx.begin_fork(*src);
    st.fork_phi = ctx.measure_phi(*st.fork);
  }
  const Relaxed r = relax_measure(ctx, *st.fork, "relax probe", false);
  ctx.res().probes.push_back({k, st.fork_phi, r});
  if (ctx.progress)
    std::fprintf(stderr, "jamdem: probe at jump %llu: phi %.4f, static p %.4e (target %.4e)%s\n",
                 static_cast<unsigned long long>(k), r.m.phi, r.pressure, ctx.pr.pressure_target,
                 r.relax.reached ? "" : " [relaxation guard hit]");
  return ps.probed.emplace(k, ctx.end_fork(r)).first->second.r;
}

// After jump k of the compaction: store the state, probe when due; false ends the
// compaction (a probe reached the target). A fork that exists is this jump's probe being
// relaxed: the state is stored already and the probe was due.
bool after_jump(Context& ctx, System& s, std::uint64_t k, double p_dyn) {
  PressureSearch& ps = ctx.st.search;
  const double target = ctx.pr.pressure_target;
  if (!ctx.st.fork) {
    ps.kept.emplace_back(k, s);
    if (ps.kept.size() > ctx.pr.keep_states) ps.kept.pop_front();
    const bool due = p_dyn >= ps.dyn_threshold || (ps.next_probe != 0 && k >= ps.next_probe);
    if (!due) return true;
  }
  const double p_static = probe(ctx, k).pressure;
  if (p_static < target) {
    ps.below = k;
    // The next probe: where the dynamic pressure, less its excess over the static one
    // measured here, reaches the target (the excess changes slowly from jump to jump), and
    // at the latest probe_every jumps on.
    ps.next_probe = k + ctx.pr.probe_every;
    ps.dyn_threshold = target + (p_dyn - p_static);
    return true;
  }
  ps.above = k;
  return false;
}

// The next jump to probe inside the bracket (below, above) with relaxed pressures
// p_lo < target <= p_hi: where the line through the two ends crosses the target, kept at
// least a quarter of the bracket from either end (so the bracket shrinks by a quarter at
// worst; near-linear pressures need one probe).
std::uint64_t bracket_guess(const PressureSearch& ps, double target, double p_lo, double p_hi) {
  const std::uint64_t w = ps.above - ps.below;  // > 1
  const std::uint64_t margin = std::max<std::uint64_t>(1, w / 4);
  const std::uint64_t lo = ps.below + margin, hi = ps.above - margin;
  if (lo >= hi) return ps.below + w / 2;
  const double f = (target - p_lo) / (p_hi - p_lo);
  const double at = std::ceil(static_cast<double>(ps.below) + f * static_cast<double>(w));
  if (!(at > static_cast<double>(lo))) return lo;  // NaN (p_hi == p_lo) too
  if (at >= static_cast<double>(hi)) return hi;
  return static_cast<std::uint64_t>(at);
}

// The lower end of the bracket when no probe below the target is stored (the first probe
// was above already, as at slow rates, where the dynamic pressure is close to the static
// one): stored states 1, 3, 7, 15, ... jumps before the first probe, down to the oldest
// stored one, until one is below.
void find_lower_end(Context& ctx) {
  PressureSearch& ps = ctx.st.search;
  const std::uint64_t oldest = ps.kept.front().first;
  if (ps.below != 0 && ps.below >= oldest) return;
  const std::uint64_t first = ps.probed.rbegin()->first;
  for (;;) {
    const std::uint64_t back = 2 * (first - ps.above) + 1;
    const std::uint64_t k = first > oldest + back ? first - back : oldest;
    if (probe(ctx, k).pressure < ctx.pr.pressure_target) {
      ps.below = k;
      return;
    }
    ps.above = k;
    if (k == oldest) return;  // even the oldest stored state is above: the bracket is open
  }
}

}  // namespace

void compact_to_pressure(Context& ctx, System& s) {
  ProtocolState& st = ctx.st;
  PressureSearch& ps = st.search;
  const double target = ctx.pr.pressure_target;
  if (st.phase == 0)
    compact(ctx, s, std::numeric_limits<double>::quiet_NaN(),
            [&](System& state, std::uint64_t k, double, double p_dyn) { return after_jump(ctx, state, k, p_dyn); });
  st.phase = 1;
  find_lower_end(ctx);
  ctx.res().pressure_bracketed = ps.below != 0 && ps.below >= ps.kept.front().first;
  while (ctx.res().pressure_bracketed && ps.above - ps.below > 1) {
    const std::uint64_t mid =
        bracket_guess(ps, target, ps.probed.at(ps.below).r.pressure, ps.probed.at(ps.above).r.pressure);
    if (probe(ctx, mid).pressure < target)
      ps.below = mid;
    else
      ps.above = mid;
  }
  const RelaxedFork& chosen = ps.probed.at(ps.above);
  ctx.res().final = chosen.r;
  ctx.res().has_final = true;
  ctx.res().chosen_jump = ps.above;
  ctx.take_path_of(chosen);
  s = *chosen.system;
  ps.kept.clear();  // later checkpoints (the biaxial test) need none of these
  ps.probed.clear();
}

}  // namespace jamdem
