// Relaxation to a static state (protocol.static_criterion, docs/scenes.md): steps until the
// state is static or max_relax_steps have run (reported as not reached, never as static).
// Every kJudgeEvery steps (after min_relax_steps) the network balance and the judged
// pressure are taken; the "ke" criterion is judged after every step. A state with no
// load-bearing network at every judgement over kUnjammedWindow steps is unjammed: its static
// pressure is 0 and the relaxation ends (a gas of rattlers would take far longer than the
// guard to come to rest, and nothing it does carries load).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "driver/protocol/protocol_internal.hpp"
#include "driver/scene/check.hpp"
#include "driver/scene/projection.hpp"
#include "kernels/reduction.hpp"
#include "kernels/stability.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace {

constexpr std::uint64_t kJudgeEvery = 100, kDriftWindow = 1000, kUnjammedWindow = 10000;
constexpr std::size_t kHist = kDriftWindow / kJudgeEvery + 1;

// FIRE at the scene's dt (Bitzek et al. 2006, without the dt adaptation): after each
// velocity-Verlet step, with P = F.v + T.omega, the velocities are mixed toward the force
// direction, v <- (1 - a) v + a |v| F/|F| (translation and rotation apart), while P > 0,
// a shrinking by kFireAlphaShrink after kFireDelay such steps in a row; where P <= 0
// every velocity and spin is set to 0 and a restarts at kFireAlpha0.
constexpr double kFireAlpha0 = 0.1, kFireAlphaShrink = 0.99;
constexpr std::uint64_t kFireDelay = 5;

void fire_update(System& s, RelaxState& rs) {
  auto& p = s.p;
  const std::size_t n = p.n;
  const double power = fixed_order_sum(n, [&](std::size_t i) { return p.fx[i] * p.vx[i] + p.fy[i] * p.vy[i]; }) +
                       fixed_order_sum(n, [&](std::size_t i) { return p.tq[i] * p.omega[i]; });
  if (!(power > 0)) {
    for (std::size_t i = 0; i < n; ++i) p.vx[i] = p.vy[i] = p.omega[i] = 0.0;
    rs.fire_alpha = kFireAlpha0;
    rs.fire_downhill = 0;
    return;
  }
  const double a = rs.fire_alpha;
  const double v2 = fixed_order_sum(n, [&](std::size_t i) { return p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]; });
  const double f2 = fixed_order_sum(n, [&](std::size_t i) { return p.fx[i] * p.fx[i] + p.fy[i] * p.fy[i]; });
  const double w2 = fixed_order_sum(n, [&](std::size_t i) { return p.omega[i] * p.omega[i]; });
  const double t2 = fixed_order_sum(n, [&](std::size_t i) { return p.tq[i] * p.tq[i]; });
  const double cv = f2 > 0 ? a * std::sqrt(v2) / std::sqrt(f2) : 0.0,
               cw = t2 > 0 ? a * std::sqrt(w2) / std::sqrt(t2) : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    p.vx[i] = (1.0 - a) * p.vx[i] + cv * p.fx[i];
    p.vy[i] = (1.0 - a) * p.vy[i] + cv * p.fy[i];
    p.omega[i] = (1.0 - a) * p.omega[i] + cw * p.tq[i];
  }
  if (++rs.fire_downhill > kFireDelay) rs.fire_alpha *= kFireAlphaShrink;
}

double relax_ke(const Context& ctx, const System& s) {
  return ctx.pr.ke_without_free_spin ? kinetic_energy_without_free_spin(s) : kinetic_energy(s);
}

struct Judgement {
  bool is_static = false;
  bool unjammed = false;  // no network for kUnjammedWindow steps
  bool forces = false;    // nb holds the balance; else only its rattlers and kinetic energies
  NetworkBalance nb;
  double drift = std::numeric_limits<double>::quiet_NaN();
};

// The network criterion on s after `steps` steps of relaxation; records the pressure. The
// contact forces are evaluated (measure()) when they can decide: for a jammed state whose
// network KE and pressure drift are below their limits; otherwise the state is not static
// whatever the balance, and only the geometry's part (network_kinetics, the same bits) is
// taken. With forces (a relaxation's first and last judgement, and with the virial pressure,
// which needs them) they always are.
Judgement judge(Context& ctx, const System& s, std::uint64_t steps, bool forces) {
  RelaxState& rs = ctx.st.relax;
  const Scene::Protocol& pr = ctx.pr;
  Judgement j;
  auto measure_forces = [&] {
    j.forces = true;
    return ctx.judged(measure(s, ctx.sc.measure, false, &j.nb));
  };
  double p;
  if (forces || pr.pressure_virial) {
    p = measure_forces();
  } else {
    const NetworkKinetics nk = network_kinetics(s, ctx.sc.measure);
    p = nk.pressure_wall;
    j.nb.rattlers = nk.rattlers;
    j.nb.ke_network = nk.ke_network;
    j.nb.ke_rattlers = nk.ke_rattlers;
    j.nb.force_imbalance = j.nb.torque_imbalance = std::numeric_limits<double>::quiet_NaN();
  }
  if (!std::isfinite(p) || !std::isfinite(j.nb.ke_network + j.nb.ke_rattlers)) ctx.loop.nonfinite(s);
  if (rs.judged_at != steps) {  // a resumed relaxation judges its first state again without recording it twice
    rs.p_hist.push_back(p);
    if (rs.p_hist.size() > kHist) rs.p_hist.erase(rs.p_hist.begin());
    rs.judged_at = steps;
  }
  if (rs.p_hist.size() == kHist) j.drift = std::fabs(p - rs.p_hist.front()) / std::fabs(p);
  if (j.nb.rattlers == s.p.n) {  // no network to balance
    if (rs.unjammed_since == kNever) rs.unjammed_since = steps;
    j.unjammed = steps - rs.unjammed_since >= kUnjammedWindow;
    j.is_static = kinetic_energy(s) < pr.ke_threshold;
    return j;
  }
  rs.unjammed_since = kNever;
  if (!j.forces && j.nb.ke_network < pr.ke_threshold && j.drift < pr.drift_tolerance) measure_forces();
  j.is_static = j.nb.force_imbalance < pr.force_tolerance && j.nb.torque_imbalance < pr.force_tolerance &&
                j.nb.ke_network < pr.ke_threshold && j.drift < pr.drift_tolerance;
  return j;
}

// What the ETA follows: the largest of the network's three ratios to their tolerances.
double progress_measure(const Context& ctx, const Judgement& j) {
  if (!ctx.pr.static_network) return 0;
  return std::max({j.nb.force_imbalance / ctx.pr.force_tolerance, j.nb.torque_imbalance / ctx.pr.force_tolerance,
                   j.nb.ke_network / ctx.pr.ke_threshold});
}

// A relaxation that begins: its state from the start, FIRE stepping with velocity Verlet (a
// resumed one already does).
void begin(Context& ctx, System& s) {
  RelaxState& rs = ctx.st.relax;
  rs = RelaxState{};
  rs.active = true;
  rs.ke_start = relax_ke(ctx, s);
  rs.fire_alpha = kFireAlpha0;
  if (ctx.pr.fire) s.integ.kind = IntegratorKind::Verlet;
}

// The progress line of a relaxation, with an ETA from the mean decay rate so far of what the
// criterion waits for, capped by the guard.
// The whole run's remaining time beside the relaxation's: the protocol's projected steps
// (projected_particle_steps, as `jamdem check` prints them) less those run, at this
// relaxation's time per step.
std::string run_eta(const Context& ctx, const System& s, double per_step) {
  Scene counted = ctx.sc;
  counted.count = s.p.n;
  const double projected = projected_particle_steps(counted).total() / std::max<double>(1.0, s.p.n);
  const auto done = static_cast<double>(ctx.loop.steps_run());
  if (done >= projected)
    return "the run is past its projected " + std::to_string(static_cast<long long>(projected)) + " steps";
  return "run ETA about " + fmt_seconds((projected - done) * per_step);
}

void report(Context& ctx, const System& s, const char* what, const Judgement* last, double per_step) {
  const Scene::Protocol& pr = ctx.pr;
  const RelaxState& rs = ctx.st.relax;
  const double ke = relax_ke(ctx, s);
  Judgement shown;
  if (last && !last->forces) {  // the balance of this state instead (nothing is recorded)
    shown = *last;
    measure(s, ctx.sc.measure, false, &shown.nb);
    last = &shown;
  }
  const double now = pr.static_network && last ? progress_measure(ctx, *last) : ke / pr.ke_threshold;
  const double then = pr.static_network ? rs.measure_start : rs.ke_start / pr.ke_threshold;
  const double rate = (std::log(then) - std::log(now)) / static_cast<double>(rs.steps);
  double left = static_cast<double>(pr.max_relax_steps - rs.steps);
  if (rate > 0 && now > 1) left = std::min(left, std::log(now) / rate);
  const auto steps = static_cast<unsigned long long>(rs.steps),
             most = static_cast<unsigned long long>(pr.max_relax_steps);
  const std::string eta = fmt_seconds(left * per_step), el = fmt_seconds(ctx.loop.elapsed());
  const std::string run = run_eta(ctx, s, per_step);
  if (pr.static_network && last)
    std::fprintf(stderr,
                 "jamdem: %s: step %llu of at most %llu, network force imbalance %.2e, torque %.2e (tolerance %.0e), "
                 "network KE %.2e, ETA %s, %s (elapsed %s)\n",
                 what, steps, most, last->nb.force_imbalance, last->nb.torque_imbalance, pr.force_tolerance,
                 last->nb.ke_network, eta.c_str(), run.c_str(), el.c_str());
  else
    std::fprintf(stderr, "jamdem: %s: step %llu of at most %llu, KE %.3e (target %.1e), ETA %s, %s (elapsed %s)\n",
                 what, steps, most, ke, pr.ke_threshold, eta.c_str(), run.c_str(), el.c_str());
}

void report_guard_hit(const Context& ctx, const System& s, const char* what, const RelaxResult& r, bool no_network) {
  const Scene::Protocol& pr = ctx.pr;
  const auto most = static_cast<unsigned long long>(pr.max_relax_steps);
  if (pr.static_network)
    std::fprintf(
        stderr,
        "jamdem: %s: max_relax_steps = %llu reached: NOT a static state (network force imbalance %.2e, "
        "torque %.2e, tolerance %.0e; network KE %.2e; pressure drift over 1000 steps %.1e, tolerance %.0e%s)\n",
        what, most, r.force_imbalance, r.torque_imbalance, pr.force_tolerance, r.ke_network, r.pressure_drift,
        pr.drift_tolerance, no_network ? "; no load-bearing network, judged by the total KE" : "");
  else
    std::fprintf(stderr,
                 "jamdem: %s: max_relax_steps = %llu reached with KE %.3e >= %.1e: NOT a static state (pressure drift "
                 "over 1000 steps %.1e)\n",
                 what, most, relax_ke(ctx, s), pr.ke_threshold, r.pressure_drift);
}

// protocol.rattlers = "zero": the rattlers of a static packing are stopped (velocity and
// spin), so that the total KE is the network's.
void zero_rattlers(const Context& ctx, System& s) {
  const auto rattler = rattler_flags(s, ctx.sc.measure);
  for (std::size_t i = 0; i < s.p.n; ++i)
    if (rattler[i]) s.p.vx[i] = s.p.vy[i] = s.p.omega[i] = 0.0;
  s.integ.restart();
}

// The relaxation has stopped: its result from the last judgement, the run's counters.
RelaxResult finish(Context& ctx, System& s, const char* what, const Judgement& last) {
  const Scene::Protocol& pr = ctx.pr;
  RelaxState& rs = ctx.st.relax;
  rs.active = false;
  if (pr.fire) {  // back to the scene's integrator, whose history starts afresh
    s.integ.kind = ctx.sc.integrator;
    s.integ.restart();
  }
  RelaxResult r;
  r.steps = rs.steps;
  r.reached =
      pr.static_network ? (r.steps >= pr.min_relax_steps && last.is_static) : relax_ke(ctx, s) < pr.ke_threshold;
  r.kinetic_energy = kinetic_energy(s);
  if (!std::isfinite(r.kinetic_energy)) ctx.loop.nonfinite(s);
  r.pressure_drift = last.drift;
  r.force_imbalance = last.nb.force_imbalance;
  r.torque_imbalance = last.nb.torque_imbalance;
  r.ke_network = last.nb.ke_network;
  r.ke_rattlers = last.nb.ke_rattlers;
  r.unjammed = pr.static_network && last.unjammed && !last.is_static;
  if (r.reached && pr.zero_rattlers) {
    zero_rattlers(ctx, s);
    r.kinetic_energy = kinetic_energy(s);
    r.ke_rattlers = 0;
  }
  r.literal_static = r.kinetic_energy < pr.ke_threshold;
  ProtocolResult& res = ctx.res();
  ++res.relaxations;
  res.relax_steps_total += r.steps;
  res.relax_steps.push_back(r.steps);
  res.relax_stats = step_stats(res.relax_steps);
  res.literal_static += r.literal_static;
  if (r.unjammed) ++res.unjammed;
  if (!r.reached && !r.unjammed) {
    ++res.relax_guard_hits;
    if (ctx.progress) report_guard_hit(ctx, s, what, r, last.nb.rattlers == s.p.n);
  }
  return r;
}

}  // namespace

RelaxResult relax(Context& ctx, System& s, const char* what, bool main) {
  const Scene::Protocol& pr = ctx.pr;
  RelaxState& rs = ctx.st.relax;
  if (!rs.active) begin(ctx, s);
  const std::uint64_t steps_start = rs.steps;
  const double t_start = ctx.loop.elapsed();
  Judgement last;
  bool have_last = false;
  auto done = [&]() {
    const bool due = rs.steps % kJudgeEvery == 0 || rs.steps == pr.max_relax_steps;
    if (due) {
      last = judge(ctx, s, rs.steps, rs.steps == 0 || rs.steps == pr.max_relax_steps);
      have_last = true;
      if (rs.steps == 0) rs.measure_start = progress_measure(ctx, last);
    }
    if (rs.steps < pr.min_relax_steps) return false;
    if (!pr.static_network) {
      const double ke = relax_ke(ctx, s);
      if (!std::isfinite(ke)) ctx.loop.nonfinite(s);
      return ke < pr.ke_threshold;
    }
    return due && (last.is_static || last.unjammed);
  };
  while (!done() && rs.steps < pr.max_relax_steps) {
    ctx.step(s, main);
    ++rs.steps;
    if (pr.fire) fire_update(s, rs);
    if (ctx.loop.report_due()) {
      const double per_step = (ctx.loop.elapsed() - t_start) / static_cast<double>(rs.steps - steps_start);
      report(ctx, s, what, have_last ? &last : nullptr, per_step);
    }
  }
  // the result reports the balance: the last judgement with forces (of this state again if
  // the one made here had none; the pressure is not recorded twice)
  if (!have_last || rs.judged_at != rs.steps || !last.forces) last = judge(ctx, s, rs.steps, true);
  return finish(ctx, s, what, last);
}

Relaxed relax_measure(Context& ctx, System& s, const char* what, bool main) {
  const Scene& sc = ctx.sc;
  Relaxed out;
  out.relax = relax(ctx, s, what, main);
  out.m = measure(s, sc.measure);
  out.pressure = out.relax.unjammed ? 0.0 : ctx.judged(out.m);  // unjammed: no static stress
  out.hash = state_hash(s);
  if (sc.packings != Scene::Packings::None)
    out.packing = std::make_shared<const Snapshot>(take_snapshot(s, sc.measure.rattler_min_contacts));
  ctx.loop.snapshot(s, "measured", out.packing.get());  // one snapshot for the file and the frame
  const NetworkStiffness net = network_stiffness(s);
  const SceneStability st =
      analyse_stability(sc.law, distinct_diameters(s), sc.density, sc.integrator, sc.adams_order, &net, true);
  out.dt_crit = st.scene.dt_crit;
  out.dt_over_limit = out.dt_crit > 0 ? sc.dt / out.dt_crit : std::numeric_limits<double>::infinity();
  ctx.res().dt_over_limit = std::max(ctx.res().dt_over_limit, out.dt_over_limit);
  if (out.dt_over_limit > 1 && ctx.progress)
    std::fprintf(stderr,
                 "jamdem: warning: dt %g is %.2fx the stability limit %.4g of this packing (%s, %s): the integrator "
                 "is unstable on it (docs/stability.md)\n",
                 sc.dt, out.dt_over_limit, out.dt_crit, st.scene.method.name().c_str(), st.scene.mode.c_str());
  return out;
}

}  // namespace jamdem
