#include "driver/studies/accuracy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/scene/check.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/base/spawn.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/guards.hpp"

namespace jamdem {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPaperDt = 0.022;
constexpr double kLarge = 1.0, kSmall = 1.0 / 1.4;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The run time of a study run: the CPU time of this (the only) thread, which is what the
// wall time is on an idle core; on a shared machine the wall time also counts the waits.
double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string num(double x, int prec = 6) {
  if (std::isnan(x)) return "nan";
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", prec, x);
  return b;
}

std::vector<Method> all_methods() {
  std::vector<Method> m{{IntegratorKind::Verlet, 1}};
  for (int k = 1; k <= kMaxAdamsOrder; ++k) m.push_back({IntegratorKind::Adams, k});
  return m;
}

// Sets the integrator of s (its history restarts; u^t and the neighbour list are kept).
void set_method(System& s, const Method& m, double dt) {
  s.integ.kind = m.kind;
  s.integ.order = m.kind == IntegratorKind::Adams ? m.order : 1;
  s.integ.dt = dt;
  s.integ.resize(s.p.n);
}

// Steps s, checking the guards every 50 steps; false when one fails (the run blew up).
bool advance(System& s, Backend& b, std::uint64_t steps) {
  const GuardLimits lim;
  for (std::uint64_t k = 0; k < steps; ++k) {
    b.step(s);
    if ((k + 1) % 50 == 0 || k + 1 == steps)
      if (check_guards(s, lim)) return false;
  }
  return true;
}

// The critical dt of each method for the paper's scene, as `jamdem check` computes and
// `jamdem run` enforces it (isolated contacts and the dense-packing collective modes).
double paper_limit(const Method& m) {
  static const SceneStability st = [] {
    const Scene sc = parse_scene(kDefaultScene, "<default scene>", {});
    System s;
    build_system(sc, s);
    return scene_stability(sc, s);
  }();
  for (const ModeLimit& l : st.limits)
    if (l.method.kind == m.kind && l.method.order == m.order) return l.dt_crit;
  return kNaN;
}

// dt grid: kPaperDt * 2^k for k in [k_lo, k_hi], plus 0.9 and 1.1 times the limit.
struct DtPoint {
  double dt;
  std::string label;  // "dt0*2^-3", "0.9 limit", ...
};
std::vector<DtPoint> dt_grid(int k_lo, int k_hi, double limit) {
  std::vector<DtPoint> g;
  for (int k = k_lo; k <= k_hi; ++k)
    g.push_back({kPaperDt * std::ldexp(1.0, k), k == 0 ? "paper dt" : "paper dt x 2^" + std::to_string(k)});
  g.push_back({0.9 * limit, "0.9 x limit"});
  g.push_back({1.1 * limit, "1.1 x limit"});
  std::stable_sort(g.begin(), g.end(), [](const DtPoint& a, const DtPoint& b) { return a.dt < b.dt; });
  return g;
}

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  void write(const std::filesystem::path& csv, std::ostream& md, const std::string& title) const {
    std::ostringstream c;
    for (std::size_t k = 0; k < header.size(); ++k) c << (k ? "," : "") << header[k];
    c << "\n";
    for (const auto& r : rows) {
      for (std::size_t k = 0; k < r.size(); ++k) c << (k ? "," : "") << r[k];
      c << "\n";
    }
    write_file_atomic(csv.string(), c.str());
    md << "\n## " << title << "\n\n|";
    for (const auto& h : header) md << " " << h << " |";
    md << "\n|";
    for (std::size_t k = 0; k < header.size(); ++k) md << "---|";
    md << "\n";
    for (const auto& r : rows) {
      md << "|";
      for (const auto& v : r) md << " " << v << " |";
      md << "\n";
    }
  }
};

// ---------------------------------------------------------------- (a) collisions

struct PairCase {
  const char* name;
  double di, dj;
};
const PairCase kPairs[] = {{"1-1", kLarge, kLarge},
                           {"0.714-0.714", kSmall, kSmall},
                           {"1-0.714", kLarge, kSmall},
                           {"1-wall", kLarge, 0.0},
                           {"0.714-wall", kSmall, 0.0}};

Table study_collisions(const AccuracyOptions& opt, std::ostream& md, std::ostream& log) {
  const int phases = opt.quick ? 8 : 32;
  const ContactParams law{};
  Table t;
  t.header = {"method",     "dt",         "dt_label", "dt_over_limit", "e_err_max",
              "e_err_mean", "tc_err_max", "seconds",  "status"};
  for (const Method& m : all_methods()) {
    const double limit = paper_limit(m);
    for (const DtPoint& p : dt_grid(opt.quick ? -4 : -6, 1, limit)) {
      const double t0 = thread_seconds();
      double worst = 0, sum = 0, tc_worst = 0;
      int count = 0;
      bool ended = true;
      for (const PairCase& pc : kPairs) {
        const double mi = std::numbers::pi * pc.di * pc.di / 4;
        const double mj = std::numbers::pi * pc.dj * pc.dj / 4;
        const double meff = pc.dj > 0 ? mi * mj / (mi + mj) : mi;
        const double gam = law.eta_n / (2 * meff), w = std::sqrt(law.kn / meff - gam * gam);
        const double e_c = std::exp(-std::numbers::pi * gam / w), tc_c = std::numbers::pi / w;
        for (int ph = 0; ph < phases; ++ph) {
          const CollisionResult r = head_on(law, m, p.dt, pc.di, pc.dj, (ph + 0.5) / phases, opt.backend);
          ended = ended && r.ended;
          const double err = std::fabs(r.restitution - e_c) / e_c;
          worst = std::max(worst, err);
          sum += err;
          tc_worst = std::max(tc_worst, std::fabs(r.contact_time - tc_c) / tc_c);
          ++count;
        }
      }
      const double sec = thread_seconds() - t0;
      const bool ok = ended && std::isfinite(worst);
      t.rows.push_back({m.name(), num(p.dt), p.label, num(p.dt / limit, 3), ok ? num(worst, 3) : "nan",
                        ok ? num(sum / count, 3) : "nan", ok ? num(tc_worst, 3) : "nan", num(sec, 3),
                        ok ? "ok" : "failed"});
      log << "  collisions " << m.name() << " dt " << num(p.dt, 4) << ": e error max " << num(worst, 3) << ", "
          << num(sec, 3) << " s\n";
    }
  }
  md << "\n(a) Binary head-on collisions at relative speed 1, five contact types of the paper's "
        "scene, "
     << phases
     << " start phases per step each; e_err is |e - e_closed|/e_closed (worst and mean "
        "over types and phases), tc_err the relative error of the contact time.\n";
  t.write(std::filesystem::path(opt.out) / "collisions.csv", md, "(a) binary collisions");
  return t;
}

// ---------------------------------------------------------------- dense packings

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
  const Scene scene = parse_scene(sc.str(), "<accuracy protocol packing>", {});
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

// ---------------------------------------------------------------- (b) trajectory

Table study_trajectory(const AccuracyOptions& opt, std::ostream& md, std::ostream& log) {
  const System s0 = dense_packing(1000, 0.84, 1, 5.0, opt.backend);
  const Method ref_method{IntegratorKind::Adams, 3};
  // Horizon: how fast a round-off-sized perturbation grows. Every disk moved by 1e-13
  // (alternately +x, -x); both copies run with the reference method at paper dt / 8;
  // amplification = max |dr| / 1e-13.
  const double t_max = opt.quick ? 40.0 : 80.0, sample = 20 * kPaperDt, amp_limit = 10;  // 160 steps of dt/8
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

// Per method, the largest dt (below 0.9 of the limit) at which a problem's error is within
// its tolerance at that dt and at every smaller dt of the grid. columns: the error column
// and the tolerance column (or a fixed tolerance).
struct Criterion {
  const Table* table;
  std::string name, column, tol_column;
  double tol;
};
double column_value(const Table& t, const std::vector<std::string>& row, const std::string& col) {
  for (std::size_t k = 0; k < t.header.size(); ++k)
    if (t.header[k] == col) return row[k] == "nan" ? kNaN : std::stod(row[k]);
  return kNaN;
}
double largest_good_dt(const Criterion& c, const std::string& method) {
  std::vector<std::pair<double, bool>> pts;
  for (const auto& row : c.table->rows) {
    if (row[0] != method || column_value(*c.table, row, "dt_over_limit") > 0.91) continue;
    const double err = std::fabs(column_value(*c.table, row, c.column));
    const double tol = c.tol_column.empty() ? c.tol : column_value(*c.table, row, c.tol_column);
    pts.push_back({column_value(*c.table, row, "dt"), row.back() == "ok" && err <= tol});
  }
  std::sort(pts.begin(), pts.end());
  double best = kNaN;
  for (const auto& [dt, ok] : pts) {
    if (!ok) break;
    best = dt;
  }
  return best;
}

void recommend(const std::vector<Criterion>& cs, std::ostream& md) {
  md << "\n## Recommended dt\n\nPer method, the largest dt of the grid (at most 0.9 of the limit) at "
        "which every problem run is within its tolerance, at that dt and at every smaller one: ";
  for (std::size_t k = 0; k < cs.size(); ++k)
    md << (k ? "; " : "") << cs[k].name << ": " << cs[k].column
       << " <= " << (cs[k].tol_column.empty() ? num(cs[k].tol) : cs[k].tol_column);
  md << ".\n\n| method |";
  for (const auto& c : cs) md << " " << c.name << " |";
  md << " recommended dt | paper dt 0.022 within all? |\n|---|";
  for (std::size_t k = 0; k < cs.size(); ++k) md << "---|";
  md << "---|---|\n";
  for (const Method& m : all_methods()) {
    md << "| " << m.name() << " |";
    double rec = std::numeric_limits<double>::infinity();
    for (const auto& c : cs) {
      const double d = largest_good_dt(c, m.name());
      md << " " << num(d, 4) << " |";
      rec = std::isnan(d) ? kNaN : std::min(rec, d);
    }
    md << " " << num(rec, 4) << " | " << (rec >= 0.0219 ? "yes" : "no") << " |\n";
  }
}

}  // namespace

CollisionResult head_on(const ContactParams& law, const Method& method, double dt, double di, double dj, double phase,
                        const std::string& backend, double speed) {
  const double width = 20.0, mid = 0.5 * width, gap = (10.0 + phase) * dt * speed;
  System s;
  const bool wall = !(dj > 0);
  s.p.resize(wall ? 1 : 2);
  if (wall) {
    s.p.x[0] = mid;
    s.p.y[0] = 0.5 * di + gap;
    s.p.vy[0] = -speed;
  } else {
    const double rsum = 0.5 * (di + dj);
    s.p.x[0] = mid - 0.5 * (rsum + gap);
    s.p.x[1] = mid + 0.5 * (rsum + gap);
    s.p.y[0] = s.p.y[1] = mid;
    s.p.vx[0] = 0.5 * speed;
    s.p.vx[1] = -0.5 * speed;
    s.p.id[1] = 1;
  }
  s.p.id[0] = 0;
  s.p.set_disk(0, di, 1.0);
  if (!wall) s.p.set_disk(1, dj, 1.0);
  s.box = Box{0.0, width, 0.0, width};
  s.law = law;
  s.prepare();
  set_method(s, method, dt);
  auto b = make_backend(backend, 1);
  auto slot = [&](std::uint32_t id) { return s.p.id[0] == id ? 0u : 1u; };
  auto overlap = [&] {
    const auto a = slot(0);
    if (wall) return 0.5 * di - s.p.y[a];
    const auto c = slot(1);
    return 0.5 * (di + dj) - std::hypot(s.p.x[a] - s.p.x[c], s.p.y[a] - s.p.y[c]);
  };
  auto vrel = [&] { return wall ? s.p.vy[slot(0)] : s.p.vx[slot(0)] - s.p.vx[slot(1)]; };
  const double v0 = vrel();
  CollisionResult r;
  double prev = overlap(), t_start = -1, t_end = -1;
  int after = 0;
  const auto max_steps = static_cast<std::uint64_t>(60.0 / dt) + 100;
  for (std::uint64_t k = 1; k <= max_steps; ++k) {
    b->step(s);
    const double cur = overlap();
    if (!std::isfinite(cur)) break;
    r.max_overlap = std::max(r.max_overlap, cur);
    if (cur > 0.0 && t_start < 0) t_start = dt * ((k - 1) + (-prev) / (cur - prev));
    if (cur <= 0.0 && prev > 0.0 && t_end < 0) t_end = dt * ((k - 1) + prev / (prev - cur));
    prev = cur;
    // Adams keeps the contact force in its history for `order` steps after the contact.
    if (t_end >= 0 && ++after > 20) break;
  }
  r.ended = t_start >= 0 && t_end >= 0;
  r.restitution = -vrel() / v0;
  r.contact_time = r.ended ? t_end - t_start : kNaN;
  return r;
}

int accuracy_command(const AccuracyOptions& opt) {
  try {
    make_backend(opt.backend, 1);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(opt.out, ec);
  if (ec || !std::filesystem::is_directory(opt.out)) {
    std::cerr << "jamdem: error: --out " << opt.out << ": cannot create the directory\n";
    return 2;
  }
  const auto t0 = Clock::now();
  std::ostringstream md;
  md << "# jamdem accuracy" << (opt.quick ? " --quick" : "")
     << "\n\nWork-precision study (docs/accuracy.md): "
        "error against run time (backend "
     << opt.backend
     << ", one thread; the CPU time of the thread, which is the wall time on an idle core) per method and time step. "
        "Methods: verlet (velocity Verlet), "
        "adams-m (Adams-Bashforth-Moulton PEC with m stored derivatives, order m+1). "
        "dt_over_limit is dt over the method's critical time step for the paper's scene as "
        "jamdem check computes and jamdem run enforces it (the stiffest of the isolated contacts "
        "and of the collective modes of a dense packing): 1.1 x limit is run on purpose, to show "
        "what happens above it.\n\nLimits:";
  for (const Method& m : all_methods()) md << " " << m.name() << " " << num(paper_limit(m), 4) << ";";
  md << "\n";
  std::ostream& log = std::cerr;
  const bool all = opt.only.empty();
  try {
    Table a, b, c;
    std::vector<Criterion> cs;
    if (all || opt.only == "collisions") {
      a = study_collisions(opt, md, log);
      cs.push_back({&a, "(a) collisions", "e_err_mean", "", 0.01});
    }
    if (all || opt.only == "trajectory") {
      b = study_trajectory(opt, md, log);
      cs.push_back({&b, "(b) trajectory", "err_rms", "", 1e-4});
    }
    if (all || opt.only == "pressure") {
      c = study_pressure(opt, md, log);
      cs.push_back({&c, "(c) pressure", "bias", "ref_se", 0});
    }
    recommend(cs, md);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: accuracy study failed: " << e.what() << "\n";
    return 3;
  }
  md << "\nTotal wall time " << num(seconds_since(t0), 3) << " s.\n";
  const auto md_path = std::filesystem::path(opt.out) / "accuracy.md";
  try {
    write_file_atomic(md_path.string(), md.str());
  } catch (const AtomicWriteError& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 3;
  }
  std::printf("jamdem accuracy: tables in %s (accuracy.md, *.csv), %.1f s\n", opt.out.c_str(), seconds_since(t0));
  if (opt.no_plot) return 0;
  const std::string script = JAMDEM_PLOT_ACCURACY;
  if (!std::filesystem::exists(script) || !std::filesystem::exists("/usr/bin/python3")) {
    std::fprintf(stderr, "jamdem: no plots: needs /usr/bin/python3 and %s\n", script.c_str());
    return 0;
  }
  const std::vector<std::string> argv{"/usr/bin/python3", script, opt.out};
  if (!run_child(argv).ok()) {
    std::fprintf(stderr, "jamdem: the plot script failed: %s\n", shell_quoted(argv).c_str());
    return 3;
  }
  return 0;
}

}  // namespace jamdem
