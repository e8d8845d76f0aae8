#include "driver/protocol/protocol.hpp"

#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>

#include "driver/scene/check.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/reduction.hpp"
#include "kernels/stability.hpp"
#include "kernels/state_hash.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

void affine_jump(System& s, double sx, double sy) {
  Box& b = s.box;
  const double cx = 0.5 * (b.xlo + b.xhi), cy = 0.5 * (b.ylo + b.yhi);
  b.xlo = cx - (cx - b.xlo) * sx;
  b.xhi = cx + (b.xhi - cx) * sx;
  b.ylo = cy - (cy - b.ylo) * sy;
  b.yhi = cy + (b.yhi - cy) * sy;
  Particles& p = s.p;
  for (std::size_t i = 0; i < p.n; ++i) {
    p.x[i] = cx + (p.x[i] - cx) * sx;
    p.y[i] = cy + (p.y[i] - cy) * sy;
  }
  s.integ.restart();
}

LineFit line_fit(const std::vector<double>& x, const std::vector<double>& y) {
  LineFit f;
  f.n = x.size();
  if (f.n < 2) return f;
  for (std::size_t k = 0; k < f.n; ++k) {
    f.mean_x += x[k];
    f.mean_y += y[k];
  }
  f.mean_x /= static_cast<double>(f.n);
  f.mean_y /= static_cast<double>(f.n);
  double sxy = 0;
  for (std::size_t k = 0; k < f.n; ++k) {
    f.sxx += (x[k] - f.mean_x) * (x[k] - f.mean_x);
    sxy += (x[k] - f.mean_x) * (y[k] - f.mean_y);
  }
  if (!(f.sxx > 0)) return f;
  f.slope = sxy / f.sxx;
  f.intercept = f.mean_y - f.slope * f.mean_x;
  for (std::size_t k = 0; k < f.n; ++k) {
    const double r = y[k] - (f.slope * x[k] + f.intercept);
    f.ssr += r * r;
  }
  return f;
}

double ls_slope(const std::vector<double>& x, const std::vector<double>& y) { return line_fit(x, y).slope; }

Moduli isotropic_moduli(const std::vector<double>& exx, const std::vector<double>& eyy, const std::vector<double>& dsxx,
                        const std::vector<double>& dsyy) {
  double a11 = 0, a12 = 0, b1 = 0, b2 = 0;
  for (std::size_t k = 0; k < exx.size(); ++k) {
    a11 += exx[k] * exx[k] + eyy[k] * eyy[k];
    a12 += 2.0 * exx[k] * eyy[k];
    b1 += exx[k] * dsxx[k] + eyy[k] * dsyy[k];
    b2 += eyy[k] * dsxx[k] + exx[k] * dsyy[k];
  }
  const double det = a11 * a11 - a12 * a12;
  Moduli m;
  m.c11 = (a11 * b1 - a12 * b2) / det;
  m.c12 = (a11 * b2 - a12 * b1) / det;
  m.nu = m.c12 / m.c11;
  m.E = (1.0 - m.nu * m.nu) * m.c11;
  return m;
}

PhiC estimate_phi_c(const std::vector<double>& phi, const std::vector<double>& p, double threshold, double fit_max) {
  PhiC c;
  // Threshold: the crossing of p = threshold, interpolated linearly between the last sample
  // at or below it and the first above it; the error is half that phi interval.
  for (std::size_t k = 0; k < phi.size(); ++k) {
    if (!(p[k] > threshold)) continue;
    if (k > 0) {
      const double f = (threshold - p[k - 1]) / (p[k] - p[k - 1]);
      c.threshold = phi[k - 1] + f * (phi[k] - phi[k - 1]);
      c.threshold_error = 0.5 * (phi[k] - phi[k - 1]);
    }
    break;
  }
  // Fit p = a phi + b over threshold < p <= fit_max; phi_c = -b/a, its standard error from
  // the fit's residual variance (needs three points or more).
  std::vector<double> x, y;
  for (std::size_t k = 0; k < phi.size(); ++k)
    if (p[k] > threshold && p[k] <= fit_max) {
      x.push_back(phi[k]);
      y.push_back(p[k]);
    }
  c.fit_points = x.size();
  const LineFit lf = line_fit(x, y);
  const double a = lf.slope;
  if (!std::isfinite(a) || !(a > 0)) return c;
  c.slope = a;
  c.fit = -lf.intercept / a;
  if (lf.n >= 3) {
    const double s2 = lf.ssr / static_cast<double>(lf.n - 2);
    const double n = static_cast<double>(lf.n), my = lf.mean_y;
    // phi_c = mean_x - mean_y / a: var = s2 / (n a^2) + (mean_y^2 / a^4) s2 / sxx (mean and
    // slope are independent)
    c.fit_error = std::sqrt(s2 / (n * a * a) + (my * my) / (a * a * a * a) * s2 / lf.sxx);
  }
  return c;
}

PhiC pool_phi_c(const std::vector<PhiC>& per) {
  if (per.size() == 1) return per[0];
  PhiC c;
  // mean and sample standard deviation of the finite estimates
  auto pool = [&](double PhiC::*field, double& mean, double& sd) {
    std::vector<double> v;
    for (const auto& q : per)
      if (std::isfinite(q.*field)) v.push_back(q.*field);
    if (v.empty()) return;
    mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    if (v.size() < 2) return;
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
  };
  double unused = 0;
  pool(&PhiC::fit, c.fit, c.fit_error);
  pool(&PhiC::threshold, c.threshold, c.threshold_error);
  pool(&PhiC::slope, c.slope, unused);
  for (const auto& q : per) c.fit_points += q.fit_points;
  return c;
}

std::string fmt_seconds(double s) {
  char b[32];
  if (!std::isfinite(s) || s < 0) return "unknown";
  if (s < 120)
    std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s < 7200)
    std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else
    std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

namespace {

using Clock = std::chrono::steady_clock;

class Runner {
 public:
  Runner(const Scene& sc, Backend& b, TimeSeries& ts, std::uint64_t every, bool progress, RunGuard* guard,
         Checkpointer* cp)
      : sc_(sc),
        pr_(sc.protocol),
        b_(b),
        ts_(ts),
        guard_(guard),
        cp_(cp),
        every_(every),
        progress_(progress),
        t0_(Clock::now()),
        last_(t0_) {}

  // Continue from a checkpoint: the control state below is loaded, and each function of
  // the protocol re-enters where the checkpoint was taken (resume_ is cleared at the step
  // loop that was running then).
  void load(Bag& bag) {
    Archive a(bag, true);
    a.push("protocol");
    io(a);
    a.pop();
    resume_ = true;
  }

  ProtocolResult run(System& s) {
    main_ = &s;
    if (!resume_) ts_.add(s.step, s.time(), b_.observe(s));
    if (!resume_ || stage_ == 0) {
      stage_ = 0;
      switch (pr_.kind) {
        case Scene::Kind::Compact:
          if (pr_.phi_target > 0)
            compact_to_phi(s);
          else
            compact_to_pressure(s);
          break;
        case Scene::Kind::PressureCurve:
          pressure_curve(s);
          break;
        case Scene::Kind::Relax: {
          res_.final = relax_measure(s, "relax", true);
          res_.has_final = true;
          break;
        }
        default:
          break;
      }
    }
    if (sc_.biaxial.enabled) {
      stage_ = 1;
      biaxial(s);
    }
    stage_ = 2;
    return std::move(res_);
  }

 private:
  const Scene& sc_;
  const Scene::Protocol& pr_;
  Backend& b_;
  TimeSeries& ts_;
  RunGuard* guard_ = nullptr;
  Checkpointer* cp_ = nullptr;
  std::uint64_t every_;
  bool progress_;
  Clock::time_point t0_, last_;
  ProtocolResult res_;
  System* main_ = nullptr;
  bool resume_ = false;

  // ---- control state: everything a checkpoint carries besides the main system ----
  int stage_ = 0;          // 0 the protocol, 1 the biaxial test, 2 done
  int phase_ = 0;          // compact to phi: 0 compaction, 1 final relaxation; to pressure: 0, 1 bisection
  bool main_path_ = true;  // compaction steps feed the time series and /compaction
  struct RelaxFrame {      // the relaxation that is running
    bool active = false;
    std::uint64_t steps = 0;
    double ke_start = 0;
    std::vector<double> p_hist;  // judged pressure at the last judgements (every 100 steps), oldest first
    std::uint64_t judged_at = std::numeric_limits<std::uint64_t>::max();  // relaxation step of the last one
    double measure_start = 0;  // the criterion's measure at the start (for the ETA)
    // relaxation step since which no judgement found a load-bearing network (max: it has one)
    std::uint64_t unjammed_since = std::numeric_limits<std::uint64_t>::max();
    double fire_alpha = kFireAlpha0;  // protocol.relaxation = "fire": the mixing, and the
    std::uint64_t fire_downhill = 0;  // steps since the power F.v was last <= 0
  } rf_;
  struct CompactFrame {                     // the compaction that is running
    bool active = false, in_after = false;  // in_after: deciding after jump k (forks relax there)
    std::uint64_t start = 0, k = 0;
    double phi0 = 0, phi = 0, p_dyn = 0;
  } cf_;
  std::shared_ptr<System> fork_;  // the fork being relaxed (probe or p(phi) point)
  double fork_phi_ = 0;           // a probe's phi before its relaxation
  // pressure_target
  std::deque<std::pair<std::uint64_t, System>> kept_;
  std::map<std::uint64_t, std::pair<Relaxed, std::shared_ptr<System>>> probed_;
  std::uint64_t next_probe_ = 0, below_ = 0, above_ = 0;
  double dyn_threshold_ = 0;  // the dynamic pressure at which the next probe is due
  // pressure_curve
  std::uint64_t sample_ = 0;
  std::size_t next_ = 0, first_ = 0;
  std::shared_ptr<System> last_fork_;
  // biaxial
  double bx_h0_ = 0;
  int bx_k_ = 1;
  std::vector<std::uint32_t> bx_ids_;
  std::vector<double> bx_x0_, bx_y0_;

  void io(Archive& a);

  double judged(const Measurement& m) const { return pr_.pressure_virial ? m.pressure_virial : m.pressure_wall; }

  bool report_due() {
    if (!progress_) return false;
    const auto now = Clock::now();
    if (now - last_ < std::chrono::seconds(5)) return false;
    last_ = now;
    return true;
  }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

  // One step; main: on the path the time series samples. A checkpoint, when due, is taken
  // before the step, where every loop has its counters in the frames above. A stop request
  // (SIGINT, SIGTERM) is taken there too: a checkpoint where they are on, then Interrupted.
  void step(System& s, bool main) {
    const bool stop = stop_requested();
    if (cp_ && (stop || cp_->due(res_.steps_total)))
      cp_->save(res_.steps_total, [&](Archive& a) {
        io_run_state(a, *main_, ts_);
        a.push("protocol");
        io(a);
        a.pop();
      });
    if (stop) throw Interrupted(stop_signal());
    b_.step(s);
    ++res_.steps_total;
    if (guard_)
      if (auto f = guard_->check(s)) throw GuardStop(*f);
    if (main && s.step % every_ == 0) {
      const Observables o = b_.observe(s);
      if (!std::isfinite(o.kinetic_energy) || !std::isfinite(o.pressure_wall)) nonfinite(s);
      ts_.add(s.step, s.time(), o);
      if (guard_) guard_->keep(s);
    }
  }
  [[noreturn]] void nonfinite(const System& s) const {
    throw RunFailure("the state became non-finite (NaN or Inf) by step " + std::to_string(s.step) +
                     "; run.dt = " + std::to_string(sc_.dt) + " may be too large for this scene");
  }

  // Relaxation to a static state (protocol.static_criterion, docs/scenes.md): steps until
  // the state is static or max_relax_steps have run (reported as not reached, never as
  // static). Every kJudgeEvery steps (after min_relax_steps) the network balance and the
  // judged pressure are taken; the "ke" criterion is judged after every step as before.
  // A state with no load-bearing network at every judgement over kUnjammedWindow steps is
  // unjammed: its static pressure is 0 and the relaxation ends (a gas of rattlers would
  // take far longer than the guard to come to rest, and nothing it does carries load).
  static constexpr std::uint64_t kJudgeEvery = 100, kDriftWindow = 1000, kUnjammedWindow = 10000;
  // FIRE at the scene's dt (Bitzek et al. 2006, without the dt adaptation): after each
  // velocity-Verlet step, with P = F.v + T.omega, the velocities are mixed toward the force
  // direction, v <- (1 - a) v + a |v| F/|F| (translation and rotation apart), while P > 0,
  // a shrinking by kFireAlphaShrink after kFireDelay such steps in a row; where P <= 0
  // every velocity and spin is set to 0 and a restarts at kFireAlpha0.
  static constexpr double kFireAlpha0 = 0.1, kFireAlphaShrink = 0.99;
  static constexpr std::uint64_t kFireDelay = 5;

  void fire_update(System& s) {
    auto& p = s.p;
    const std::size_t n = p.n;
    const double power = fixed_order_sum(n, [&](std::size_t i) { return p.fx[i] * p.vx[i] + p.fy[i] * p.vy[i]; }) +
                         fixed_order_sum(n, [&](std::size_t i) { return p.tq[i] * p.omega[i]; });
    if (!(power > 0)) {
      for (std::size_t i = 0; i < n; ++i) p.vx[i] = p.vy[i] = p.omega[i] = 0.0;
      rf_.fire_alpha = kFireAlpha0;
      rf_.fire_downhill = 0;
      return;
    }
    const double a = rf_.fire_alpha;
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
    if (++rf_.fire_downhill > kFireDelay) rf_.fire_alpha *= kFireAlphaShrink;
  }
  static constexpr std::size_t kHist = kDriftWindow / kJudgeEvery + 1;

  double relax_ke(const System& s) const {
    return pr_.ke_without_free_spin ? kinetic_energy_without_free_spin(s) : kinetic_energy(s);
  }

  struct Judgement {
    bool is_static = false;
    bool unjammed = false;  // no network for kUnjammedWindow steps
    NetworkBalance nb;
    double drift = std::numeric_limits<double>::quiet_NaN();
  };

  // The network criterion on s after `steps` steps of relaxation; records the pressure.
  Judgement judge(const System& s, std::uint64_t steps) {
    Judgement j;
    const double p = judged(measure(s, sc_.measure, false, &j.nb));
    if (!std::isfinite(p) || !std::isfinite(j.nb.ke_network + j.nb.ke_rattlers)) nonfinite(s);
    if (rf_.judged_at != steps) {  // a resumed relaxation judges its first state again without recording it twice
      rf_.p_hist.push_back(p);
      if (rf_.p_hist.size() > kHist) rf_.p_hist.erase(rf_.p_hist.begin());
      rf_.judged_at = steps;
    }
    if (rf_.p_hist.size() == kHist) j.drift = std::fabs(p - rf_.p_hist.front()) / std::fabs(p);
    if (j.nb.rattlers == s.p.n) {  // no network to balance
      if (rf_.unjammed_since == std::numeric_limits<std::uint64_t>::max()) rf_.unjammed_since = steps;
      j.unjammed = steps - rf_.unjammed_since >= kUnjammedWindow;
      j.is_static = kinetic_energy(s) < pr_.ke_threshold;
      return j;
    }
    rf_.unjammed_since = std::numeric_limits<std::uint64_t>::max();
    j.is_static = j.nb.force_imbalance < pr_.force_tolerance && j.nb.torque_imbalance < pr_.force_tolerance &&
                  j.nb.ke_network < pr_.ke_threshold && j.drift < pr_.drift_tolerance;
    return j;
  }

  // What the ETA follows: the largest of the network's three ratios to their tolerances.
  double progress_measure(const Judgement& j) const {
    if (!pr_.static_network) return 0;
    return std::max({j.nb.force_imbalance / pr_.force_tolerance, j.nb.torque_imbalance / pr_.force_tolerance,
                     j.nb.ke_network / pr_.ke_threshold});
  }

  RelaxResult relax(System& s, const char* what, bool main) {
    RelaxResult r;
    if (resume_) {
      r.steps = rf_.steps;
      resume_ = false;
    } else {
      rf_ = RelaxFrame{true,
                       0,
                       relax_ke(s),
                       {},
                       std::numeric_limits<std::uint64_t>::max(),
                       0,
                       std::numeric_limits<std::uint64_t>::max(),
                       kFireAlpha0,
                       0};
      if (pr_.fire)
        s.integ.kind = IntegratorKind::Verlet;  // FIRE steps with velocity Verlet (a resumed one already does)
    }
    const auto t_start = Clock::now();
    const std::uint64_t steps_start = r.steps;
    Judgement last;
    bool have_last = false;
    auto done = [&]() {
      const bool due = r.steps % kJudgeEvery == 0 || r.steps == pr_.max_relax_steps;
      if (due) {
        last = judge(s, r.steps);
        have_last = true;
        if (r.steps == 0) rf_.measure_start = progress_measure(last);
      }
      if (r.steps < pr_.min_relax_steps) return false;
      if (!pr_.static_network) {
        const double ke = relax_ke(s);
        if (!std::isfinite(ke)) nonfinite(s);
        return ke < pr_.ke_threshold;
      }
      return due && (last.is_static || last.unjammed);
    };
    while (!done() && r.steps < pr_.max_relax_steps) {
      rf_.steps = r.steps;
      step(s, main);
      ++r.steps;
      if (pr_.fire) fire_update(s);
      if (report_due()) {
        // ETA from the mean decay rate so far of what the criterion waits for, capped by the guard.
        const double el = std::chrono::duration<double>(Clock::now() - t_start).count();
        const double per_step = el / static_cast<double>(r.steps - steps_start);
        const double ke = relax_ke(s);
        const double now = pr_.static_network && have_last ? progress_measure(last) : ke / pr_.ke_threshold;
        const double then = pr_.static_network ? rf_.measure_start : rf_.ke_start / pr_.ke_threshold;
        const double rate = (std::log(then) - std::log(now)) / static_cast<double>(r.steps);
        double left = static_cast<double>(pr_.max_relax_steps - r.steps);
        if (rate > 0 && now > 1) left = std::min(left, std::log(now) / rate);
        if (pr_.static_network && have_last)
          std::fprintf(stderr,
                       "jamdem: %s: step %llu of at most %llu, network force imbalance %.2e, torque %.2e (tolerance "
                       "%.0e), network KE %.2e, ETA %s (elapsed %s)\n",
                       what, static_cast<unsigned long long>(r.steps),
                       static_cast<unsigned long long>(pr_.max_relax_steps), last.nb.force_imbalance,
                       last.nb.torque_imbalance, pr_.force_tolerance, last.nb.ke_network,
                       fmt_seconds(left * per_step).c_str(), fmt_seconds(elapsed()).c_str());
        else
          std::fprintf(stderr, "jamdem: %s: step %llu of at most %llu, KE %.3e (target %.1e), ETA %s (elapsed %s)\n",
                       what, static_cast<unsigned long long>(r.steps),
                       static_cast<unsigned long long>(pr_.max_relax_steps), ke, pr_.ke_threshold,
                       fmt_seconds(left * per_step).c_str(), fmt_seconds(elapsed()).c_str());
      }
    }
    if (!have_last || rf_.judged_at != r.steps) last = judge(s, r.steps);
    rf_.active = false;
    if (pr_.fire) {  // back to the scene's integrator, whose history starts afresh
      s.integ.kind = sc_.integrator;
      s.integ.restart();
    }
    r.reached =
        pr_.static_network ? (r.steps >= pr_.min_relax_steps && last.is_static) : relax_ke(s) < pr_.ke_threshold;
    r.kinetic_energy = kinetic_energy(s);
    if (!std::isfinite(r.kinetic_energy)) nonfinite(s);
    r.pressure_drift = last.drift;
    r.force_imbalance = last.nb.force_imbalance;
    r.torque_imbalance = last.nb.torque_imbalance;
    r.ke_network = last.nb.ke_network;
    r.ke_rattlers = last.nb.ke_rattlers;
    r.unjammed = pr_.static_network && last.unjammed && !last.is_static;
    if (r.reached && pr_.zero_rattlers) {
      zero_rattlers(s);
      r.kinetic_energy = kinetic_energy(s);
      r.ke_rattlers = 0;
    }
    r.literal_static = r.kinetic_energy < pr_.ke_threshold;
    ++res_.relaxations;
    res_.relax_steps_total += r.steps;
    res_.relax_steps.push_back(r.steps);
    res_.literal_static += r.literal_static;
    if (r.unjammed) ++res_.unjammed;
    if (!r.reached && !r.unjammed) {
      ++res_.relax_guard_hits;
      if (progress_) {
        if (pr_.static_network)
          std::fprintf(
              stderr,
              "jamdem: %s: max_relax_steps = %llu reached: NOT a static state (network force imbalance %.2e, torque "
              "%.2e, tolerance %.0e; network KE %.2e; pressure drift over 1000 steps %.1e, tolerance %.0e%s)\n",
              what, static_cast<unsigned long long>(pr_.max_relax_steps), r.force_imbalance, r.torque_imbalance,
              pr_.force_tolerance, r.ke_network, r.pressure_drift, pr_.drift_tolerance,
              last.nb.rattlers == s.p.n ? "; no load-bearing network, judged by the total KE" : "");
        else
          std::fprintf(stderr,
                       "jamdem: %s: max_relax_steps = %llu reached with KE %.3e >= %.1e: NOT a static state (pressure "
                       "drift over 1000 steps %.1e)\n",
                       what, static_cast<unsigned long long>(pr_.max_relax_steps), relax_ke(s), pr_.ke_threshold,
                       r.pressure_drift);
      }
    }
    return r;
  }

  // protocol.rattlers = "zero": the rattlers of a static packing are stopped (velocity and
  // spin), so that the total KE is the network's.
  void zero_rattlers(System& s) const {
    const auto& p = s.p;
    const auto rattler = rattler_flags(s, sc_.measure);
    for (std::size_t i = 0; i < p.n; ++i)
      if (rattler[i]) s.p.vx[i] = s.p.vy[i] = s.p.omega[i] = 0.0;
    s.integ.restart();
  }

  Relaxed relax_measure(System& s, const char* what, bool main) {
    Relaxed out;
    out.relax = relax(s, what, main);
    out.m = measure(s, sc_.measure);
    out.pressure = out.relax.unjammed ? 0.0 : judged(out.m);  // unjammed: no static stress
    out.hash = state_hash(s);
    const NetworkStiffness net = network_stiffness(s);
    const SceneStability st =
        analyse_stability(sc_.law, distinct_diameters(s), sc_.density, sc_.integrator, sc_.adams_order, &net, true);
    out.dt_crit = st.scene.dt_crit;
    out.dt_over_limit = out.dt_crit > 0 ? sc_.dt / out.dt_crit : std::numeric_limits<double>::infinity();
    res_.dt_over_limit = std::max(res_.dt_over_limit, out.dt_over_limit);
    if (out.dt_over_limit > 1 && progress_)
      std::fprintf(stderr,
                   "jamdem: warning: dt %g is %.2fx the stability limit %.4g of this packing (%s, %s): the integrator "
                   "is unstable on it (docs/stability.md)\n",
                   sc_.dt, out.dt_over_limit, out.dt_crit, st.scene.method.name().c_str(), st.scene.mode.c_str());
    return out;
  }

  // Compaction: steps, and every delta_tau a jump that shrinks both box sides by the factor
  // (W - delta_w) / W (the width by delta_w); after each jump `after(s, jump, phi)` decides
  // whether to go on. Jump k happens once the step count since the start reaches
  // round(k delta_tau / dt).
  template <class After>
  void compact(System& s, double phi_goal, After&& after) {
    if (!resume_) cf_ = CompactFrame{true, false, s.step, 1, measure_phi(s), 0, 0};
    for (;; ++cf_.k) {
      const std::uint64_t k = cf_.k;
      if (!(resume_ && cf_.in_after)) {  // resumed in after(): the jump is done, a fork relaxes
        resume_ = false;
        const auto at =
            cf_.start + static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * pr_.delta_tau / sc_.dt));
        while (s.step < at) step(s, main_path_);
        const double f = (s.box.width() - pr_.delta_w) / s.box.width();
        affine_jump(s, f, f);
        const double phi = measure_phi(s);
        const Observables o = b_.observe(s);
        if (!std::isfinite(o.pressure_wall)) nonfinite(s);
        if (main_path_)
          res_.compaction.push_back({k, s.step, s.time(), s.box.width(), s.box.height(), phi, o.pressure_wall});
        if (report_due()) {
          const double frac = phi_goal > cf_.phi0 ? (phi - cf_.phi0) / (phi_goal - cf_.phi0) : 0.0;
          const double eta = frac > 0 ? elapsed() * (1 - frac) / frac : -1;
          std::fprintf(stderr,
                       "jamdem: compact: jump %llu, step %llu, phi %.4f (goal %.4f), dynamic wall p %.3e, ETA of the "
                       "compaction %s\n",
                       static_cast<unsigned long long>(k), static_cast<unsigned long long>(s.step), phi, phi_goal,
                       o.pressure_wall, fmt_seconds(eta).c_str());
        }
        cf_.phi = phi;
        cf_.p_dyn = o.pressure_wall;
      }
      cf_.in_after = true;
      const bool go_on = after(s, k, cf_.phi, cf_.p_dyn);
      cf_.in_after = false;
      if (!go_on) {
        cf_.active = false;
        return;
      }
      if (cf_.phi >= pr_.phi_max)
        throw RunFailure("compaction passed protocol.phi_max = " + std::to_string(pr_.phi_max) + " (interior phi " +
                         std::to_string(cf_.phi) + ") before its target");
    }
  }

  double measure_phi(const System& s) const {
    return interior_phi(s, interior_window(s.box, sc_.measure.window * s.max_diameter));
  }

  void compact_to_phi(System& s) {
    if (!resume_ || phase_ == 0) {
      phase_ = 0;
      compact(s, pr_.phi_target, [&](System&, std::uint64_t, double phi, double) { return phi < pr_.phi_target; });
    }
    phase_ = 1;
    res_.final = relax_measure(s, "relax", true);
    res_.has_final = true;
  }

  // The next jump to probe inside the bracket (below_, above_) with relaxed pressures
  // p_lo < target <= p_hi: where the line through the two ends crosses the target,
  // kept at least a quarter of the bracket from either end (so the bracket shrinks by a
  // quarter at worst; near-linear pressures need one probe). Depends only on the bracket
  // and its probes, so a resumed search repeats the same decisions.
  std::uint64_t bracket_guess(double p_lo, double p_hi) const {
    const std::uint64_t w = above_ - below_;  // > 1
    const std::uint64_t margin = std::max<std::uint64_t>(1, w / 4);
    const std::uint64_t lo = below_ + margin, hi = above_ - margin;
    if (lo >= hi) return below_ + w / 2;
    const double f = (pr_.pressure_target - p_lo) / (p_hi - p_lo);
    const double at = std::ceil(static_cast<double>(below_) + f * static_cast<double>(w));
    if (!(at > static_cast<double>(lo))) return lo;  // NaN (p_hi == p_lo) too
    if (at >= static_cast<double>(hi)) return hi;
    return static_cast<std::uint64_t>(at);
  }

  // Stop by the static pressure of relaxed forks (docs/model.md, choice 7): probe the path once the
  // dynamic wall pressure reaches the target; after a probe below it, once the dynamic
  // pressure has risen by what the static one lacked (at the latest probe_every jumps on).
  // The last keep_states jump states are stored, so once a probe reaches the target the
  // first jump whose relaxed pressure does is found inside the bracket between the last
  // probe below and that one (bracket_guess). The main system becomes that relaxed fork.
  // Resumed: probes already relaxed are found in probed_, the one that was relaxing
  // continues from fork_, and the bisection re-runs its (memoised) decisions.
  void compact_to_pressure(System& s) {
    auto probe = [&](std::uint64_t k) -> const Relaxed& {
      auto it = probed_.find(k);
      if (it != probed_.end()) return it->second.first;
      if (!resume_) {
        const System* src = nullptr;
        for (const auto& [kk, st] : kept_)
          if (kk == k) src = &st;
        if (!src) throw std::logic_error("pressure_target: jump " + std::to_string(k) + " is no longer stored");
        fork_ = std::make_shared<System>(*src);
        fork_phi_ = measure_phi(*fork_);
      } else if (!fork_) {
        throw std::logic_error("pressure_target: the resumed probe has no stored fork");
      }
      Relaxed r = relax_measure(*fork_, "relax probe", false);
      std::shared_ptr<System> fork = std::move(fork_);
      fork_.reset();
      res_.probes.push_back({k, fork_phi_, r});
      if (progress_)
        std::fprintf(stderr, "jamdem: probe at jump %llu: phi %.4f, static p %.4e (target %.4e)%s\n",
                     static_cast<unsigned long long>(k), r.m.phi, r.pressure, pr_.pressure_target,
                     r.relax.reached ? "" : " [relaxation guard hit]");
      return probed_.emplace(k, std::make_pair(r, fork)).first->second.first;
    };
    if (!resume_) dyn_threshold_ = pr_.pressure_target;
    if (!resume_ || phase_ == 0) {
      phase_ = 0;
      compact(s, std::numeric_limits<double>::quiet_NaN(), [&](System& st, std::uint64_t k, double, double p_dyn) {
        if (!resume_) {  // resumed here: kept_ and next_probe_ are as they were at the probe
          kept_.emplace_back(k, st);
          if (kept_.size() > pr_.keep_states) kept_.pop_front();
          const bool due = p_dyn >= dyn_threshold_ || (next_probe_ != 0 && k >= next_probe_);
          if (!due) return true;
        }
        const double p_static = probe(k).pressure;
        if (p_static < pr_.pressure_target) {
          below_ = k;
          // The next probe: where the dynamic pressure, less its excess over the static one
          // measured here, reaches the target (the excess changes slowly from jump to
          // jump), and at the latest probe_every jumps on.
          next_probe_ = k + pr_.probe_every;
          dyn_threshold_ = pr_.pressure_target + (p_dyn - p_static);
          return true;
        }
        above_ = k;
        return false;
      });
    }
    phase_ = 1;
    // Lower end of the bracket: the last probe below; else (the first probe was above
    // already, as at slow rates, where the dynamic pressure is close to the static one)
    // stored states 1, 3, 7, 15, ... jumps before the first probe, down to the oldest
    // stored one, until one is below. The offsets follow from the probes made (the first
    // probe is the latest jump probed), so a resumed search takes the same ones.
    const std::uint64_t oldest = kept_.front().first;
    if (below_ == 0 || below_ < oldest) {
      const std::uint64_t first = probed_.rbegin()->first;
      for (;;) {
        const std::uint64_t back = 2 * (first - above_) + 1;
        const std::uint64_t k = first > oldest + back ? first - back : oldest;
        if (probe(k).pressure < pr_.pressure_target) {
          below_ = k;
          break;
        }
        above_ = k;
        if (k == oldest) break;  // even the oldest stored state is above: the bracket is open
      }
    }
    res_.pressure_bracketed = below_ != 0 && below_ >= oldest;
    while (res_.pressure_bracketed && above_ - below_ > 1) {
      const std::uint64_t mid = bracket_guess(probed_.at(below_).first.pressure, probed_.at(above_).first.pressure);
      if (probe(mid).pressure < pr_.pressure_target)
        below_ = mid;
      else
        above_ = mid;
    }
    const auto& chosen = probed_.at(above_);
    res_.final = chosen.first;
    res_.has_final = true;
    s = *chosen.second;
    kept_.clear();  // later checkpoints (the biaxial test) need none of these
    probed_.clear();
  }

  // One compaction per sample (particles.seed, seed + 1, ...; the first on the run's own
  // system, which alone feeds the time series and /compaction); at each target the state
  // is forked, relaxed and measured while the compaction goes on.
  void pressure_curve(System& s) {
    const auto& targets = pr_.phi_targets;
    if (!resume_) sample_ = 0;
    for (; sample_ < pr_.samples; ++sample_) {
      if (!resume_) {
        if (sample_ > 0) {
          Scene other = sc_;
          other.seed = sc_.seed + sample_;
          build_system(other, s);
          main_path_ = false;
        }
        next_ = 0;
        first_ = res_.curve.size();
      }
      compact(s, targets.back(), [&](System& st, std::uint64_t k, double phi, double) {
        while (next_ < targets.size() && phi >= targets[next_]) {
          if (!resume_) fork_ = std::make_shared<System>(st);  // resumed: fork_ is relaxing
          CurvePoint c{targets[next_], k, sample_, relax_measure(*fork_, "relax fork", false)};
          if (progress_)
            std::fprintf(stderr, "jamdem: p(phi) sample %llu/%llu point %zu/%zu: phi %.4f, static p %.4e, Z %.3f%s\n",
                         static_cast<unsigned long long>(sample_ + 1), static_cast<unsigned long long>(pr_.samples),
                         next_ + 1, targets.size(), c.r.m.phi, c.r.pressure, c.r.m.z,
                         c.r.relax.reached ? "" : " [relaxation guard hit]");
          res_.curve.push_back(c);
          last_fork_ = std::move(fork_);
          fork_.reset();
          ++next_;
        }
        return next_ < targets.size();
      });
      std::vector<double> phi, p;
      for (std::size_t k = first_; k < res_.curve.size(); ++k) {
        phi.push_back(res_.curve[k].r.m.phi);
        p.push_back(res_.curve[k].r.pressure);
      }
      res_.phi_c_samples.push_back(estimate_phi_c(phi, p, pr_.phi_c_threshold, pr_.phi_c_fit_max_pressure));
    }
    res_.phi_c = pool_phi_c(res_.phi_c_samples);
    res_.final = res_.curve.back().r;
    res_.has_final = true;
    s = *last_fork_;
    last_fork_.reset();
  }

  // Quasi-static biaxial test from the relaxed state: the top and bottom walls move in
  // `increments` equal steps of the height to eps_yy = strain (the side walls held), each
  // followed by relaxation; E and nu from isotropic_moduli over the path.
  void biaxial(System& s) {
    const Scene::Biaxial& bx = sc_.biaxial;
    auto stress = [&](const Measurement& m, double& sxx, double& syy) {
      if (bx.virial_stress) {
        sxx = m.sigma_xx;
        syy = m.sigma_yy;
      } else {
        sxx = 0.5 * (m.wall_pressure[0] + m.wall_pressure[1]);
        syy = 0.5 * (m.wall_pressure[2] + m.wall_pressure[3]);
      }
    };
    // Interior strain: least-squares slopes of the displacement since the start against
    // the position, over the disks (by id) whose centre starts in the interior window.
    if (!resume_) {
      bx_h0_ = s.box.height();
      const Window w0 = res_.final.m.window;
      bx_ids_.clear();
      bx_x0_.clear();
      bx_y0_.clear();
      for (std::size_t i = 0; i < s.p.n; ++i)
        if (w0.contains(s.p.x[i], s.p.y[i])) {
          bx_ids_.push_back(s.p.id[i]);
          bx_x0_.push_back(s.p.x[i]);
          bx_y0_.push_back(s.p.y[i]);
        }
      BiaxialPoint p0{0.0, 0, 0, 0.0, 0.0, res_.final};
      stress(p0.r.m, p0.sigma_xx, p0.sigma_yy);
      res_.biaxial.push_back(p0);
      bx_k_ = 1;
    }
    const double h0 = bx_h0_;
    const auto& ids = bx_ids_;
    const auto& x0 = bx_x0_;
    const auto& y0 = bx_y0_;
    auto interior_strain = [&](double& exx, double& eyy) {
      std::vector<double> dx, dy;
      std::map<std::uint32_t, std::size_t> where;
      for (std::size_t i = 0; i < s.p.n; ++i) where[s.p.id[i]] = i;
      for (std::size_t k = 0; k < ids.size(); ++k) {
        const std::size_t i = where.at(ids[k]);
        dx.push_back(s.p.x[i] - x0[k]);
        dy.push_back(s.p.y[i] - y0[k]);
      }
      exx = -ls_slope(x0, dx);
      eyy = -ls_slope(y0, dy);
    };
    const BiaxialPoint p0 = res_.biaxial.front();
    for (; bx_k_ <= bx.increments; ++bx_k_) {
      const int k = bx_k_;
      if (!resume_) {  // resumed: this increment's jump is done, its relaxation goes on
        const double h = h0 * (1.0 - bx.strain * k / bx.increments);
        affine_jump(s, 1.0, h / s.box.height());
      }
      BiaxialPoint bp{1.0 - s.box.height() / h0, 0, 0, 0, 0, relax_measure(s, "biaxial", true)};
      stress(bp.r.m, bp.sigma_xx, bp.sigma_yy);
      interior_strain(bp.eps_xx_interior, bp.eps_yy_interior);
      if (progress_)
        std::fprintf(
            stderr, "jamdem: biaxial %d/%d: eps_yy %.4g (interior %.4g, eps_xx %.3g), sigma_xx %.4e, sigma_yy %.4e%s\n",
            k, bx.increments, bp.eps_yy, bp.eps_yy_interior, bp.eps_xx_interior, bp.sigma_xx, bp.sigma_yy,
            bp.r.relax.reached ? "" : " [relaxation guard hit]");
      res_.biaxial.push_back(bp);
    }
    std::vector<double> exx, eyy, dsx, dsy;
    for (const auto& bp : res_.biaxial) {
      exx.push_back(bx.interior_strain ? bp.eps_xx_interior : 0.0);
      eyy.push_back(bx.interior_strain ? bp.eps_yy_interior : bp.eps_yy);
      dsx.push_back(bp.sigma_xx - p0.sigma_xx);
      dsy.push_back(bp.sigma_yy - p0.sigma_yy);
    }
    const Moduli mod = isotropic_moduli(exx, eyy, dsx, dsy);
    res_.nu = mod.nu;
    res_.E = mod.E;
  }
};

}  // namespace

// A shared_ptr<System> that may be empty.
void io(Archive& a, const std::string& name, std::shared_ptr<System>& p) {
  bool have = p != nullptr;
  a.val(name + "_present", have);
  if (!have) {
    if (a.loading()) p.reset();
    return;
  }
  if (a.loading()) p = std::make_shared<System>();
  a.push(name);
  io(a, *p);
  a.pop();
}

void Runner::io(Archive& a) {
  a.val("stage", stage_);
  a.val("phase", phase_);
  a.val("main_path", main_path_);
  a.push("relax");
  a.val("active", rf_.active);
  a.u64("steps", rf_.steps);
  a.f64("ke_start", rf_.ke_start);
  a.arr("p_hist", rf_.p_hist);
  a.u64("judged_at", rf_.judged_at);
  a.f64("measure_start", rf_.measure_start);
  a.u64("unjammed_since", rf_.unjammed_since);
  a.f64("fire_alpha", rf_.fire_alpha);
  a.u64("fire_downhill", rf_.fire_downhill);
  a.pop();
  a.push("compact");
  a.val("active", cf_.active);
  a.val("in_after", cf_.in_after);
  a.u64("start", cf_.start);
  a.u64("k", cf_.k);
  a.f64("phi0", cf_.phi0);
  a.f64("phi", cf_.phi);
  a.f64("p_dyn", cf_.p_dyn);
  a.pop();
  jamdem::io(a, "fork", fork_);
  a.f64("fork_phi", fork_phi_);
  a.push("pressure_target");
  a.u64("next_probe", next_probe_);
  a.f64("dyn_threshold", dyn_threshold_);
  a.u64("below", below_);
  a.u64("above", above_);
  a.groups("kept", kept_, [&](std::pair<std::uint64_t, System>& e) {
    a.u64("jump", e.first);
    jamdem::io(a, e.second);
  });
  std::vector<std::pair<std::uint64_t, std::pair<Relaxed, std::shared_ptr<System>>>> probed(probed_.begin(),
                                                                                            probed_.end());
  a.groups("probed", probed, [&](auto& e) {
    a.u64("jump", e.first);
    jamdem::io(a, e.second.first);
    jamdem::io(a, "system", e.second.second);
  });
  if (a.loading()) probed_ = {probed.begin(), probed.end()};
  a.pop();
  a.push("pressure_curve");
  a.u64("sample", sample_);
  a.val("next", next_);
  a.val("first", first_);
  jamdem::io(a, "last_fork", last_fork_);
  a.pop();
  a.push("biaxial");
  a.f64("h0", bx_h0_);
  a.val("k", bx_k_);
  a.arr("ids", bx_ids_);
  a.arr("x0", bx_x0_);
  a.arr("y0", bx_y0_);
  a.pop();
  a.push("result");
  jamdem::io(a, res_);
  a.pop();
}

ProtocolResult run_protocol(const Scene& scene, System& sys, Backend& backend, TimeSeries& ts, std::uint64_t every,
                            bool progress, RunGuard* guard, Checkpointer* checkpoints, Bag* resume) {
  if (sys.p.n == 0)  // a compaction or relaxation of nothing would never reach its target
    throw std::runtime_error("the " + kind_name(scene.protocol.kind) + " protocol needs at least one particle");
  Runner r(scene, backend, ts, every, progress, guard, checkpoints);
  if (resume) r.load(*resume);
  return r.run(sys);
}

}  // namespace jamdem
