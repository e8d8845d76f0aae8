#include "driver/protocol.hpp"

#include "driver/run_guard.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>

#include "driver/setup.hpp"
#include "kernels/state_hash.hpp"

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

Moduli isotropic_moduli(const std::vector<double>& exx, const std::vector<double>& eyy,
                        const std::vector<double>& dsxx, const std::vector<double>& dsyy) {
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

PhiC estimate_phi_c(const std::vector<double>& phi, const std::vector<double>& p, double threshold,
                    double fit_max) {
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
  if (s < 120) std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s < 7200) std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

namespace {

using Clock = std::chrono::steady_clock;

class Runner {
 public:
  Runner(const Scene& sc, Backend& b, TimeSeries& ts, std::uint64_t every, bool progress,
         RunGuard* guard)
      : sc_(sc), pr_(sc.protocol), b_(b), ts_(ts), every_(every), progress_(progress),
        guard_(guard), t0_(Clock::now()), last_(t0_) {}

  ProtocolResult run(System& s) {
    ts_.add(s.step, s.time(), b_.observe(s));
    switch (pr_.kind) {
      case Scene::Kind::Compact:
        if (pr_.phi_target > 0) compact_to_phi(s);
        else compact_to_pressure(s);
        break;
      case Scene::Kind::PressureCurve: pressure_curve(s); break;
      case Scene::Kind::Relax: {
        res_.final = relax_measure(s, "relax", true);
        res_.has_final = true;
        break;
      }
      default: break;
    }
    if (sc_.biaxial.enabled) biaxial(s);
    return std::move(res_);
  }

 private:
  const Scene& sc_;
  const Scene::Protocol& pr_;
  Backend& b_;
  TimeSeries& ts_;
  RunGuard* guard_ = nullptr;
  std::uint64_t every_;
  bool progress_;
  Clock::time_point t0_, last_;
  ProtocolResult res_;
  bool main_path_ = true;  // compaction steps feed the time series and /compaction

  double judged(const Measurement& m) const { return pr_.pressure_virial ? m.pressure_virial : m.pressure_wall; }

  bool report_due() {
    if (!progress_) return false;
    const auto now = Clock::now();
    if (now - last_ < std::chrono::seconds(5)) return false;
    last_ = now;
    return true;
  }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

  // One step; main: on the path the time series samples.
  void step(System& s, bool main) {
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

  // Steps until the kinetic energy (translational + rotational) is below ke_threshold, or
  // max_relax_steps have run (reported as not reached, never as static).
  double relax_ke(const System& s) const {
    return pr_.ke_without_free_spin ? kinetic_energy_without_free_spin(s) : kinetic_energy(s);
  }

  RelaxResult relax(System& s, const char* what, bool main) {
    RelaxResult r;
    double ke = relax_ke(s);
    const double ke_start = ke;
    const auto t_start = Clock::now();
    const std::uint64_t tenth_left = pr_.max_relax_steps - pr_.max_relax_steps / 10;
    double p_tenth = std::numeric_limits<double>::quiet_NaN();
    while ((r.steps < pr_.min_relax_steps || !(ke < pr_.ke_threshold)) && r.steps < pr_.max_relax_steps) {
      step(s, main);
      ++r.steps;
      if (r.steps == tenth_left && pr_.max_relax_steps >= 10) p_tenth = judged(measure(s, sc_.measure));
      ke = relax_ke(s);
      if (!std::isfinite(ke)) nonfinite(s);
      if (report_due()) {
        // ETA from the mean decay rate of log KE so far, capped by the guard.
        const double el = std::chrono::duration<double>(Clock::now() - t_start).count();
        const double per_step = el / static_cast<double>(r.steps);
        const double rate = (std::log(ke_start) - std::log(ke)) / static_cast<double>(r.steps);
        double left = static_cast<double>(pr_.max_relax_steps - r.steps);
        if (rate > 0) left = std::min(left, (std::log(ke) - std::log(pr_.ke_threshold)) / rate);
        std::fprintf(stderr, "jamdem: %s: step %llu of at most %llu, KE %.3e (target %.1e), ETA %s (elapsed %s)\n",
                     what, static_cast<unsigned long long>(r.steps),
                     static_cast<unsigned long long>(pr_.max_relax_steps), ke, pr_.ke_threshold,
                     fmt_seconds(left * per_step).c_str(), fmt_seconds(elapsed()).c_str());
      }
    }
    r.reached = ke < pr_.ke_threshold;
    r.kinetic_energy = ke;
    if (!r.reached && std::isfinite(p_tenth)) {
      const double p_end = judged(measure(s, sc_.measure));
      r.pressure_drift = (p_end - p_tenth) / p_end;
    }
    ++res_.relaxations;
    res_.relax_steps_total += r.steps;
    if (!r.reached) {
      ++res_.relax_guard_hits;
      if (progress_)
        std::fprintf(stderr, "jamdem: %s: max_relax_steps = %llu reached with KE %.3e >= %.1e: NOT a static state (pressure drift over the last tenth %.1e)\n",
                     what, static_cast<unsigned long long>(pr_.max_relax_steps), ke, pr_.ke_threshold, r.pressure_drift);
    }
    return r;
  }

  Relaxed relax_measure(System& s, const char* what, bool main) {
    Relaxed out;
    out.relax = relax(s, what, main);
    out.m = measure(s, sc_.measure);
    out.pressure = judged(out.m);
    out.hash = state_hash(s);
    return out;
  }

  // Compaction: steps, and every delta_tau a jump that shrinks both box sides by the factor
  // (W - delta_w) / W (the width by delta_w); after each jump `after(s, jump, phi)` decides
  // whether to go on. Jump k happens once the step count since the start reaches
  // round(k delta_tau / dt).
  template <class After>
  void compact(System& s, double phi_goal, After&& after) {
    const std::uint64_t start = s.step;
    const double phi0 = measure_phi(s);
    for (std::uint64_t k = 1;; ++k) {
      const auto at = start + static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * pr_.delta_tau / sc_.dt));
      while (s.step < at) step(s, main_path_);
      const double f = (s.box.width() - pr_.delta_w) / s.box.width();
      affine_jump(s, f, f);
      const double phi = measure_phi(s);
      const Observables o = b_.observe(s);
      if (!std::isfinite(o.pressure_wall)) nonfinite(s);
      if (main_path_) res_.compaction.push_back({k, s.step, s.time(), s.box.width(), s.box.height(), phi, o.pressure_wall});
      if (report_due()) {
        const double frac = phi_goal > phi0 ? (phi - phi0) / (phi_goal - phi0) : 0.0;
        const double eta = frac > 0 ? elapsed() * (1 - frac) / frac : -1;
        std::fprintf(stderr, "jamdem: compact: jump %llu, step %llu, phi %.4f (goal %.4f), dynamic wall p %.3e, ETA of the compaction %s\n",
                     static_cast<unsigned long long>(k), static_cast<unsigned long long>(s.step), phi,
                     phi_goal, o.pressure_wall, fmt_seconds(eta).c_str());
      }
      if (!after(s, k, phi, o.pressure_wall)) return;
      if (phi >= pr_.phi_max)
        throw RunFailure("compaction passed protocol.phi_max = " + std::to_string(pr_.phi_max) +
                         " (interior phi " + std::to_string(phi) + ") before its target");
    }
  }

  double measure_phi(const System& s) const {
    return interior_phi(s, interior_window(s.box, sc_.measure.window * s.max_diameter));
  }

  void compact_to_phi(System& s) {
    compact(s, pr_.phi_target, [&](System&, std::uint64_t, double phi, double) { return phi < pr_.phi_target; });
    res_.final = relax_measure(s, "relax", true);
    res_.has_final = true;
  }

  // Stop by the static pressure of relaxed forks (paper.md item 7): probe the path once the
  // dynamic wall pressure reaches the target and then every probe_every jumps; the last
  // keep_states jump states are stored, so once a probe reaches the target the first
  // jump whose relaxed pressure does is found by bisection between the last probe below
  // and that one. The main system becomes that relaxed fork.
  void compact_to_pressure(System& s) {
    std::deque<std::pair<std::uint64_t, System>> kept;
    std::map<std::uint64_t, std::pair<Relaxed, std::shared_ptr<System>>> probed;
    std::uint64_t next_probe = 0, below = 0, above = 0;
    auto probe = [&](std::uint64_t k) -> const Relaxed& {
      auto it = probed.find(k);
      if (it != probed.end()) return it->second.first;
      const System* src = nullptr;
      for (const auto& [kk, st] : kept)
        if (kk == k) src = &st;
      if (!src) throw std::logic_error("pressure_target: jump " + std::to_string(k) + " is no longer stored");
      auto fork = std::make_shared<System>(*src);
      const double phi = measure_phi(*fork);
      Relaxed r = relax_measure(*fork, "relax probe", false);
      res_.probes.push_back({k, phi, r});
      if (progress_)
        std::fprintf(stderr, "jamdem: probe at jump %llu: phi %.4f, static p %.4e (target %.4e)%s\n",
                     static_cast<unsigned long long>(k), r.m.phi, r.pressure, pr_.pressure_target,
                     r.relax.reached ? "" : " [relaxation guard hit]");
      return probed.emplace(k, std::make_pair(r, fork)).first->second.first;
    };
    compact(s, std::numeric_limits<double>::quiet_NaN(), [&](System& st, std::uint64_t k, double, double p_dyn) {
      kept.emplace_back(k, st);
      if (kept.size() > pr_.keep_states) kept.pop_front();
      if (next_probe == 0 && p_dyn >= pr_.pressure_target) next_probe = k;
      if (next_probe == 0 || k < next_probe) return true;
      next_probe = k + pr_.probe_every;
      if (probe(k).pressure < pr_.pressure_target) {
        below = k;
        return true;
      }
      above = k;
      return false;
    });
    // Lower end of the bracket: the last probe below, else the oldest stored state.
    const std::uint64_t oldest = kept.front().first;
    if (below == 0 || below < oldest) {
      if (probe(oldest).pressure < pr_.pressure_target) below = oldest;
      else above = oldest;  // even the oldest stored state is above: the bracket is open
    }
    res_.pressure_bracketed = below != 0 && below >= oldest;
    while (res_.pressure_bracketed && above - below > 1) {
      const std::uint64_t mid = below + (above - below) / 2;
      if (probe(mid).pressure < pr_.pressure_target) below = mid;
      else above = mid;
    }
    const auto& chosen = probed.at(above);
    res_.final = chosen.first;
    res_.has_final = true;
    s = *chosen.second;
  }

  // One compaction per sample (particles.seed, seed + 1, ...; the first on the run's own
  // system, which alone feeds the time series and /compaction); at each target the state
  // is forked, relaxed and measured while the compaction goes on.
  void pressure_curve(System& s) {
    const auto& targets = pr_.phi_targets;
    std::shared_ptr<System> last;
    for (std::uint64_t sample = 0; sample < pr_.samples; ++sample) {
      if (sample > 0) {
        Scene other = sc_;
        other.seed = sc_.seed + sample;
        build_system(other, s);
        main_path_ = false;
      }
      std::size_t next = 0;
      const std::size_t first = res_.curve.size();
      compact(s, targets.back(), [&](System& st, std::uint64_t k, double phi, double) {
        while (next < targets.size() && phi >= targets[next]) {
          auto fork = std::make_shared<System>(st);
          CurvePoint c{targets[next], k, sample, relax_measure(*fork, "relax fork", false)};
          if (progress_)
            std::fprintf(stderr, "jamdem: p(phi) sample %llu/%llu point %zu/%zu: phi %.4f, static p %.4e, Z %.3f%s\n",
                         static_cast<unsigned long long>(sample + 1), static_cast<unsigned long long>(pr_.samples),
                         next + 1, targets.size(), c.r.m.phi, c.r.pressure, c.r.m.z,
                         c.r.relax.reached ? "" : " [relaxation guard hit]");
          res_.curve.push_back(c);
          last = fork;
          ++next;
        }
        return next < targets.size();
      });
      std::vector<double> phi, p;
      for (std::size_t k = first; k < res_.curve.size(); ++k) {
        phi.push_back(res_.curve[k].r.m.phi);
        p.push_back(res_.curve[k].r.pressure);
      }
      res_.phi_c_samples.push_back(estimate_phi_c(phi, p, pr_.phi_c_threshold, pr_.phi_c_fit_max_pressure));
    }
    res_.phi_c = pool_phi_c(res_.phi_c_samples);
    res_.final = res_.curve.back().r;
    res_.has_final = true;
    s = *last;
  }

  // Quasi-static biaxial test from the relaxed state: the top and bottom walls move in
  // `increments` equal steps of the height to eps_yy = strain (the side walls held), each
  // followed by relaxation; E and nu from isotropic_moduli over the path.
  void biaxial(System& s) {
    const Scene::Biaxial& bx = sc_.biaxial;
    const double h0 = s.box.height();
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
    const Window w0 = res_.final.m.window;
    std::vector<std::uint32_t> ids;
    std::vector<double> x0, y0;
    for (std::size_t i = 0; i < s.p.n; ++i)
      if (w0.contains(s.p.x[i], s.p.y[i])) {
        ids.push_back(s.p.id[i]);
        x0.push_back(s.p.x[i]);
        y0.push_back(s.p.y[i]);
      }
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
    BiaxialPoint p0{0.0, 0, 0, 0.0, 0.0, res_.final};
    stress(p0.r.m, p0.sigma_xx, p0.sigma_yy);
    res_.biaxial.push_back(p0);
    for (int k = 1; k <= bx.increments; ++k) {
      const double h = h0 * (1.0 - bx.strain * k / bx.increments);
      affine_jump(s, 1.0, h / s.box.height());
      BiaxialPoint bp{1.0 - s.box.height() / h0, 0, 0, 0, 0, relax_measure(s, "biaxial", true)};
      stress(bp.r.m, bp.sigma_xx, bp.sigma_yy);
      interior_strain(bp.eps_xx_interior, bp.eps_yy_interior);
      if (progress_)
        std::fprintf(stderr, "jamdem: biaxial %d/%d: eps_yy %.4g (interior %.4g, eps_xx %.3g), sigma_xx %.4e, sigma_yy %.4e%s\n",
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

ProtocolResult run_protocol(const Scene& scene, System& sys, Backend& backend, TimeSeries& ts,
                            std::uint64_t every, bool progress, RunGuard* guard) {
  if (sys.p.n == 0)  // a compaction or relaxation of nothing would never reach its target
    throw std::runtime_error("the " + kind_name(scene.protocol.kind) + " protocol needs at least one particle");
  Runner r(scene, backend, ts, every, progress, guard);
  return r.run(sys);
}

}  // namespace jamdem
