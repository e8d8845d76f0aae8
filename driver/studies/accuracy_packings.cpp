// Problems (b) and (c) of the accuracy study, on dense packings: the trajectory of a
// 1000-disk packing over the horizon chaos allows, against a fine-step reference, and the
// relaxed wall pressure of packings made by the paper's protocol, against the ensemble noise.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "driver/studies/accuracy_internal.hpp"

namespace jamdem::accuracy_study {

namespace {

// A dense packing: the paper's bidisperse disks on a shuffled square lattice at phi
// (overlapping), relaxed for relax_time with Verlet at dt 0.011, so that contacts are
// active and disks still move.
System dense_packing(std::size_t n, double phi, std::uint64_t seed, double relax_time, const std::string& backend) {
  std::ostringstream sc;
  sc << "[particles]\ncount = " << n << "\nphi = " << phi << "\nplacement = \"lattice\"\nseed = " << seed
     << "\n[run]\nintegrator = \"verlet\"\ndt = 0.011\n";
  const Scene scene = parse_scene(sc.str(), "<accuracy dense packing>", {});
  System s;
  build_system(scene, s);
  auto b = make_backend(backend, 1);
  advance(s, *b, static_cast<std::uint64_t>(std::llround(relax_time / 0.011)));
  s.step = 0;
  return s;
}

// A packing made by the paper's protocol (driver/protocol/protocol.cpp): n frictional disks (mu =
// 0.4) scattered at phi = 0.5, compacted by jumps at strain rate 1e-2 until the interior
// phi reaches phi_target, then relaxed for at most 2000 steps (adams-3, dt 0.022).
System protocol_packing(std::size_t n, double phi_target, std::uint64_t seed, const std::string& backend) {
  std::ostringstream sc;
  sc << "[particles]\ncount = " << n << "\nseed = " << seed << "\n[contact]\nmu = 0.4\n"
     << "[protocol]\nkind = \"compact\"\nstrain_rate = 1e-2\nphi_target = " << phi_target
     << "\nmax_relax_steps = 2000\n";
  Scene scene = parse_scene(sc.str(), "<accuracy protocol packing>", {});
  scene.packings = Scene::Packings::None;  // the study keeps the state it is given, no packings
  System s;
  build_system(scene, s);
  auto b = make_backend(backend, 1);
  TimeSeries ts;
  run_protocol(scene, s, *b, ts, 1000000, false);
  s.step = 0;
  return s;
}

struct Positions {
  std::vector<double> x, y;  // by id
};
Positions positions(const System& s) {
  Positions p;
  p.x.assign(s.p.n, kNaN);
  p.y.assign(s.p.n, kNaN);
  for (std::size_t i = 0; i < s.p.n; ++i) {
    p.x[s.p.id[i]] = s.p.x[i];
    p.y[s.p.id[i]] = s.p.y[i];
  }
  return p;
}
// RMS and max over particles of |r_a - r_b|.
std::pair<double, double> distance(const Positions& a, const Positions& b) {
  double s2 = 0, mx = 0;
  for (std::size_t i = 0; i < a.x.size(); ++i) {
    const double d2 = (a.x[i] - b.x[i]) * (a.x[i] - b.x[i]) + (a.y[i] - b.y[i]) * (a.y[i] - b.y[i]);
    if (!std::isfinite(d2)) return {kNaN, kNaN};
    s2 += d2;
    mx = std::max(mx, d2);
  }
  return {std::sqrt(s2 / static_cast<double>(a.x.size())), std::sqrt(mx)};
}

// Runs a copy of s0 with method m for time T at the largest dt <= dt_target that divides T;
// with repeats > 1 the run is repeated and the shortest wall time kept (short runs on a
// shared machine time noisily; the state is the same bits every time).
struct TimedRun {
  System s;
  bool ok = false;
  double seconds = 0, dt = 0;
  std::uint64_t steps = 0;
};
TimedRun run_for(const System& s0, const Method& m, double dt_target, double T, const std::string& backend,
                 int repeats = 1) {
  TimedRun r;
  r.steps = static_cast<std::uint64_t>(std::ceil(T / dt_target - 1e-9));
  r.dt = T / static_cast<double>(r.steps);
  r.seconds = std::numeric_limits<double>::infinity();
  auto b = make_backend(backend, 1);
  for (int k = 0; k < repeats; ++k) {
    r.s = s0;
    set_method(r.s, m, r.dt);
    const double t0 = thread_seconds();
    r.ok = advance(r.s, *b, r.steps);
    r.seconds = std::min(r.seconds, thread_seconds() - t0);
  }
  return r;
}

}  // namespace

// ---------------------------------------------------------------- (b) trajectory

Table study_trajectory(const AccuracyOptions& opt, std::ostream& md, std::ostream& log) {
  const System s0 = dense_packing(1000, 0.84, 1, 5.0, opt.backend);
  const Method ref_method{IntegratorKind::Adams, 3};
  // Horizon: how fast a round-off-sized perturbation grows. Every disk moved by 1e-13
  // (alternately +x, -x); both copies run with the reference method at paper dt / 8;
  // amplification = max |dr| / 1e-13.
  const double t_max = opt.quick ? 40.0 : 80.0, sample = 20 * kPaperDt,
               amp_limit = kHorizonAmplification;  // 160 steps of dt/8
  Table h;
  h.header = {"time", "amplification"};
  double horizon = 0;
  {
    System a = s0, c = s0;
    for (std::size_t i = 0; i < c.p.n; ++i) c.p.x[i] += c.p.id[i] % 2 ? 1e-13 : -1e-13;
    const double dt = kPaperDt / 8;
    set_method(a, ref_method, dt);
    set_method(c, ref_method, dt);
    auto b = make_backend(opt.backend, 1);
    const auto per = static_cast<std::uint64_t>(std::llround(sample / dt));
    bool below = true;
    for (double t = sample; t <= t_max + 1e-9; t += sample) {
      advance(a, *b, per);
      advance(c, *b, per);
      const double amp = distance(positions(a), positions(c)).second / 1e-13;
      h.rows.push_back({num(a.time(), 4), num(amp, 4)});
      if (below && amp <= amp_limit)
        horizon = a.time();
      else
        below = false;
    }
  }
  horizon = std::max(horizon, sample);
  log << "  trajectory horizon " << horizon << " (round-off amplification <= " << amp_limit << ")\n";
  md << "\n(b) Dense packing: 1000 disks of the paper's scene at phi = 0.84 (shuffled lattice, "
        "relaxed 5 time units with Verlet at dt 0.011: the overlaps of the lattice are still "
        "driving disks apart, contacts open and close), then each method for the horizon T. "
        "Horizon: a 1e-13 displacement of every disk, run with adams-3 at paper dt / 8, is "
        "amplified by chaos as in horizon.csv; T = "
     << num(horizon)
     << " is the last sample time (every 20 paper steps) at which the amplification is <= " << num(amp_limit)
     << ": a difference made early in the run (round-off, or the truncation error of the first "
        "steps and of contact onsets) has grown at most tenfold by T, so the error at T is the "
        "integrator's and not chaos (at T = 40 the amplification is about 200 and every method "
        "shows the same amplified error).\n";
  h.write(std::filesystem::path(opt.out) / "horizon.csv", md, "(b) horizon: growth of a 1e-13 perturbation");

  // The reference is 32 times finer than the finest dt of the grid below.
  const int k_lo = opt.quick ? -3 : -4;
  const double dt_ref = kPaperDt * std::ldexp(1.0, k_lo) / 32;
  const TimedRun ref = run_for(s0, ref_method, dt_ref, horizon, opt.backend);
  const TimedRun ref_v = run_for(s0, {IntegratorKind::Verlet, 1}, dt_ref, horizon, opt.backend);
  const Positions pr = positions(ref.s);
  const double floor_err = distance(pr, positions(ref_v.s)).first;
  md << "\nReference: adams-3 at dt = " << num(dt_ref) << ", 32 times finer than the finest dt below (" << ref.steps
     << " steps); it differs from Verlet at the same dt by an RMS " << num(floor_err, 3)
     << ": errors below that are not resolved. err_rms / err_max: RMS and largest position "
        "error over the disks at T, in units of the large diameter.\n";
  Table t;
  t.header = {"method", "dt", "dt_label", "dt_over_limit", "steps", "err_rms", "err_max", "seconds", "status"};
  for (const Method& m : all_methods()) {
    const double limit = paper_limit(m);
    for (const DtPoint& p : dt_grid(k_lo, 1, limit)) {
      const TimedRun r = run_for(s0, m, p.dt, horizon, opt.backend, 3);
      const auto [rms, mx] = r.ok ? distance(positions(r.s), pr) : std::pair{kNaN, kNaN};
      t.rows.push_back({m.name(), num(r.dt), p.label, num(r.dt / limit, 3), std::to_string(r.steps), num(rms, 3),
                        num(mx, 3), num(r.seconds, 3), r.ok ? "ok" : "blew up"});
      log << "  trajectory " << m.name() << " dt " << num(r.dt, 4) << ": rms " << num(rms, 3) << ", "
          << num(r.seconds, 3) << " s" << (r.ok ? "" : " (blew up)") << "\n";
    }
  }
  t.write(std::filesystem::path(opt.out) / "trajectory.csv", md, "(b) dense-packing trajectory");
  return t;
}

// ---------------------------------------------------------------- (c) relaxed pressure

Table study_pressure(const AccuracyOptions& opt, std::ostream& md, std::ostream& log) {
  const int seeds = opt.quick ? 4 : 8;
  const std::size_t n = opt.quick ? 256 : 400;
  const double phi = 0.84, T = opt.quick ? 100.0 : 200.0;
  const double dt_ref = kPaperDt / (opt.quick ? 16 : 32);
  const Method ref_method{IntegratorKind::Adams, 3};
  std::vector<System> starts;
  for (int k = 0; k < seeds; ++k) starts.push_back(protocol_packing(n, phi, 100 + k, opt.backend));
  auto pressure = [&](const System& s) { return make_backend(opt.backend, 1)->observe(s).pressure_wall; };
  auto mean_se = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    double s2 = 0;
    for (double x : v) s2 += (x - m) * (x - m);
    const double se =
        v.size() > 1 ? std::sqrt(s2 / static_cast<double>(v.size() - 1) / static_cast<double>(v.size())) : kNaN;
    return std::pair{m, se};
  };
  std::vector<double> p_ref;
  double ke_max = 0;
  for (const System& s0 : starts) {
    const TimedRun r = run_for(s0, ref_method, dt_ref, T, opt.backend);
    p_ref.push_back(r.ok ? pressure(r.s) : kNaN);
    ke_max = std::max(ke_max, make_backend(opt.backend, 1)->observe(r.s).kinetic_energy);
  }
  const auto [pm, pse] = mean_se(p_ref);
  log << "  pressure reference " << num(pm) << " +- " << num(pse, 3) << "\n";
  md << "\n(c) Relaxed wall pressure at fixed phi on the protocol's path: " << seeds << " seeds of " << n
     << " frictional disks (mu 0.4) compacted by the paper's jumps "
        "(strain rate 1e-2, driver/protocol/protocol.cpp) to interior phi = "
     << phi << ", then relaxed for T = " << num(T)
     << " at fixed walls by each method; p = mean wall pressure at T. "
        "Reference: adams-3 at dt = "
     << num(dt_ref) << ": p = " << num(pm) << " +- " << num(pse, 3)
     << " (standard error over the seeds: the ensemble noise), largest kinetic energy left at T " << num(ke_max, 3)
     << ". bias = mean over seeds of p(method, dt) - p_ref(seed) (paired), "
        "bias_se its standard error; |bias| against p_se says whether the numerical error is "
        "visible against the noise.\n";
  Table t;
  t.header = {"method", "dt",      "dt_label",           "dt_over_limit", "p_mean",  "p_se",
              "bias",   "bias_se", "abs_bias_over_p_se", "ref_se",        "seconds", "status"};
  for (const Method& m : all_methods()) {
    const double limit = paper_limit(m);
    std::vector<DtPoint> grid;
    for (const DtPoint& p : dt_grid(opt.quick ? -1 : -2, 1, limit))
      if (p.label.find("limit") == std::string::npos || p.label[0] == '0') grid.push_back(p);
    for (const DtPoint& p : grid) {
      std::vector<double> pv, diff;
      double sec = 0, dt_used = p.dt;
      bool ok = true;
      for (int k = 0; k < seeds; ++k) {
        const TimedRun r = run_for(starts[k], m, p.dt, T, opt.backend);
        sec += r.seconds;
        dt_used = r.dt;
        ok = ok && r.ok;
        const double pk = r.ok ? pressure(r.s) : kNaN;
        pv.push_back(pk);
        diff.push_back(pk - p_ref[k]);
      }
      const auto [m1, s1] = mean_se(pv);
      const auto [bias, bse] = mean_se(diff);
      t.rows.push_back({m.name(), num(dt_used), p.label, num(dt_used / limit, 3), num(m1), num(s1, 3), num(bias, 3),
                        num(bse, 3), num(std::fabs(bias) / pse, 3), num(pse, 3), num(sec, 3), ok ? "ok" : "blew up"});
      log << "  pressure " << m.name() << " dt " << num(dt_used, 4) << ": bias " << num(bias, 3) << " (p_se "
          << num(pse, 3) << "), " << num(sec, 3) << " s\n";
    }
  }
  t.write(std::filesystem::path(opt.out) / "pressure.csv", md, "(c) relaxed pressure at fixed phi");
  return t;
}

}  // namespace jamdem::accuracy_study
