// Compaction by wall jumps with an affine remap (docs/model.md, choice 4), and the protocol
// that compacts to an interior packing fraction and relaxes there.
#include <cmath>
#include <cstdio>

#include "driver/protocol/protocol_internal.hpp"
#include "driver/scene/setup.hpp"

namespace jamdem {

double Context::measure_phi(const System& s) const {
  return interior_phi(s, interior_window(s.box, sc.measure.window * s.max_diameter));
}

// Steps to jump k (once the step count since the start reaches round(k delta_tau / dt)),
// makes it, and records the packing fraction and the dynamic wall pressure after it.
void begin_compaction(Context& ctx, const System& s) {
  CompactState& cs = ctx.st.compact;
  if (!cs.active) cs = CompactState{true, false, s.step, 1, ctx.measure_phi(s), 0, 0};
}

void compaction_jump(Context& ctx, System& s, double phi_goal) {
  CompactState& cs = ctx.st.compact;
  const Scene::Protocol& pr = ctx.pr;
  const std::uint64_t k = cs.k;
  const auto at =
      cs.start + static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * pr.delta_tau / ctx.sc.dt));
  while (s.step < at) ctx.step(s, ctx.st.main_path);
  const double f = (s.box.width() - pr.delta_w) / s.box.width();
  affine_jump(s, f, f);
  if (ctx.st.main_path) ctx.loop.snapshot(s, "jump");
  const double phi = ctx.measure_phi(s);
  const Observables o = ctx.loop.backend().observe(s);
  if (!std::isfinite(o.pressure_wall)) ctx.loop.nonfinite(s);
  if (ctx.st.main_path)
    ctx.res().compaction.push_back({k, s.step, s.time(), s.box.width(), s.box.height(), phi, o.pressure_wall});
  if (ctx.loop.report_due()) {
    const double frac = phi_goal > cs.phi0 ? (phi - cs.phi0) / (phi_goal - cs.phi0) : 0.0;
    const double eta = frac > 0 ? ctx.loop.elapsed() * (1 - frac) / frac : -1;
    std::fprintf(stderr,
                 "jamdem: compact: jump %llu, step %llu, phi %.4f (goal %.4f), dynamic wall p %.3e, ETA of the "
                 "compaction %s\n",
                 static_cast<unsigned long long>(k), static_cast<unsigned long long>(s.step), phi, phi_goal,
                 o.pressure_wall, fmt_seconds(eta).c_str());
  }
  cs.phi = phi;
  cs.p_dyn = o.pressure_wall;
}

// Steps, and every delta_tau a jump that shrinks both box sides by the factor
// (W - delta_w) / W; after each jump `after` decides whether to go on. A compaction whose
// state is active goes on from it: at its next jump, or (in_after) deciding after one.
void compact(Context& ctx, System& s, double phi_goal, const AfterJump& after) {
  CompactState& cs = ctx.st.compact;
  begin_compaction(ctx, s);
  for (;; ++cs.k) {
    if (!cs.in_after) {
      compaction_jump(ctx, s, phi_goal);
      cs.in_after = true;
    }
    const bool go_on = after(s, cs.k, cs.phi, cs.p_dyn);
    cs.in_after = false;
    if (!go_on) {
      cs.active = false;
      return;
    }
    if (cs.phi >= ctx.pr.phi_max)
      throw RunFailure("compaction passed protocol.phi_max = " + std::to_string(ctx.pr.phi_max) + " (interior phi " +
                       std::to_string(cs.phi) + ") before its target");
  }
}

void compact_to_phi(Context& ctx, System& s) {
  const double target = ctx.pr.phi_target;
  if (ctx.st.phase == 0)
    compact(ctx, s, target, [&](System&, std::uint64_t, double phi, double) { return phi < target; });
  ctx.st.phase = 1;
  ctx.res().final = relax_measure(ctx, s, "relax", true);
  ctx.res().has_final = true;
}

}  // namespace jamdem
