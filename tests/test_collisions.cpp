// Binary head-on collisions against the closed form of the linear spring-dashpot
// (docs/model.md, "Contact law"):
//   meff = m_i m_j / (m_i + m_j)  (wall: meff = m_i),  m = pi d^2 / 4,
//   g = eta_n / (2 meff),  w = sqrt(k_n / meff - g^2),
//   e = exp(-pi g / w),  contact time t_c = pi / w.
// Head-on with no spin: v^t = 0 and u^t = 0 throughout, so the tangential force is zero
// and only the normal law acts. The overlap is then delta(t) = (v0/w) e^{-g t} sin(w t)
// exactly, so the geometric contact (delta > 0) lasts t_c and the restitution is e.
//
// Every case runs on each backend of the build (test::each_backend: scalar, simd at each
// instruction set, omp and omp-simd at 2 threads) with the same assertions, and every
// collision's state_hash after each step must equal the scalar run's.
// Measured (scalar backend, Release; the others give the same bits). Closed form:
// e = 0.40105 (large-large), 0.26330 (small-small), 0.32149 (large-small), 0.53109
// (large-wall), 0.40506 (small-wall); t_c = 2.05027, 1.52782, 1.72060, 2.84009, 2.06934.
// (1) The canonical collision at dt = 0.022, contact beginning half-way through a step:
//   pair         Adams e   (rel err)   Verlet e  (rel err)
//   large-large  0.402558  (3.8e-3)    0.397265  (9.4e-3)
//   small-small  0.267762  (1.7e-2)    0.258131  (1.96e-2)
//   large-small  0.323409  (6.0e-3)    0.315708  (1.8e-2)
//   large-wall   0.531581  (9.2e-4)    0.529121  (3.7e-3)
//   small-wall   0.405519  (1.1e-3)    0.400311  (1.2e-2)
// (2) Over 64 start phases per dt, relative error of e: worst case / phase mean.
//   pair    integ   dt=0.022           dt=0.011           dt=0.0055          dt=0.00275
//   LL      Adams   1.58e-2/+1.3e-4    6.02e-3/-2.1e-5    3.82e-3/-2.4e-5    1.36e-3/+1.5e-5
//   LL      Verlet  1.05e-2/-4.8e-3    7.12e-3/-2.5e-3    4.38e-3/-1.2e-3    2.73e-3/-6.2e-4
//   SS      Adams   2.14e-2/+4.1e-4    1.73e-2/+2.9e-5    7.58e-3/+4.1e-5    2.75e-3/-3.4e-5
//   SS      Verlet  1.97e-2/-1.5e-2    2.03e-2/-7.6e-3    1.11e-2/-3.8e-3    6.58e-3/-1.9e-3
//   LS      Adams   2.29e-2/+1.8e-4    8.48e-3/-4.4e-5    6.09e-3/-5.3e-5    2.45e-3/+4.9e-6
//   LS      Verlet  1.81e-2/-9.2e-3    8.82e-3/-4.7e-3    7.12e-3/-2.4e-3    4.14e-3/-1.1e-3
//   LW      Adams   8.86e-3/+7.0e-6    3.98e-3/+1.0e-5    1.52e-3/+1.1e-5    9.31e-4/-8.6e-6
//   LW      Verlet  6.21e-3/-1.5e-3    3.55e-3/-8.4e-4    2.67e-3/-4.1e-4    8.71e-4/-2.0e-4
//   SW      Adams   1.79e-2/-5.2e-5    8.43e-3/-3.7e-5    3.64e-3/-3.4e-5    1.24e-3/+3.6e-6
//   SW      Verlet  1.18e-2/-4.7e-3    5.23e-3/-2.3e-3    2.81e-3/-1.2e-3    2.82e-3/-5.7e-4
// So at dt = 0.022 a single collision can miss e by more than 2% (small-small and
// large-small with Adams, worst phase 2.1% and 2.3%), while the phase-averaged e is within
// 1.5% (Verlet, small-small) and within 4e-4 for Adams.
// Contact time (zero crossings of the overlap interpolated), worst relative error at
// dt = 0.022 / 0.00275: Adams 1.1e-4 / 1.8e-6 (small-small; the others smaller), Verlet
// 8.1e-3 / 9.9e-4 (small-small), 4.6e-3 / 5.6e-4 (large-large). Steps with overlap at
// dt = 0.022: LL 93-94 (Verlet 92-93), SS 69-70 (68-69), LS 78-79 (77-78), LW 129-130
// (128-129), SW 94-95 (93-94).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include "test_util.hpp"

using namespace jamdem;

namespace {

enum class Pair { LargeLarge, SmallSmall, LargeSmall, LargeWall, SmallWall };

using test::kLarge;
using test::kSmall;

const char* pair_name(Pair p) {
  switch (p) {
    case Pair::LargeLarge:
      return "LargeLarge";
    case Pair::SmallSmall:
      return "SmallSmall";
    case Pair::LargeSmall:
      return "LargeSmall";
    case Pair::LargeWall:
      return "LargeWall";
    default:
      return "SmallWall";
  }
}

void PrintTo(Pair p, std::ostream* os) { *os << pair_name(p); }

bool is_wall(Pair p) { return p == Pair::LargeWall || p == Pair::SmallWall; }

// Diameters of the two partners (d_j = 0 for a wall).
std::pair<double, double> diameters(Pair p) {
  switch (p) {
    case Pair::LargeLarge:
      return {kLarge, kLarge};
    case Pair::SmallSmall:
      return {kSmall, kSmall};
    case Pair::LargeSmall:
      return {kLarge, kSmall};
    case Pair::LargeWall:
      return {kLarge, 0.0};
    default:
      return {kSmall, 0.0};
  }
}

test::Closed expected(Pair p, const ContactParams& law) {
  const auto [di, dj] = diameters(p);
  const double mi = test::disk_mass(di);
  const double meff = is_wall(p) ? mi : mi * test::disk_mass(dj) / (mi + test::disk_mass(dj));
  return test::closed_form(law.kn, law.eta_n, meff);
}

struct Measured {
  double e;               // restitution from velocities well after the contact ended
  double t_interp;        // contact time, overlap zero-crossings interpolated linearly
  double t_steps;         // (number of steps whose end state overlaps) * dt
  int contact_steps;      // that number
  double max_vy;          // largest |transverse velocity| seen (must stay 0: head-on)
  double max_omega;       // largest |omega| seen (must stay 0: no tangential force)
  test::HashTrace trace;  // state_hash after every step
};

// One head-on collision at relative speed 1. The initial gap is (10 + phase) dt in time,
// so that the contact begins at the fraction `phase` of a step.
Measured collide(Pair pair, IntegratorKind kind, double dt, double phase, const test::BackendConfig& config) {
  const auto [di, dj] = diameters(pair);
  test::Setup st;
  st.integrator = kind;
  st.dt = dt;
  const double v_rel = 1.0;
  const double gap = v_rel * (10.0 + phase) * dt;
  const double mid = 0.5 * st.width;
  std::vector<test::Disk> disks;
  if (is_wall(pair)) {
    // Toward the bottom wall (y = 0), far from the others.
    disks.push_back({0, mid, 0.5 * di + gap, 0.0, -v_rel, 0.0, di});
  } else {
    const double rsum = 0.5 * (di + dj);
    disks.push_back({0, mid - 0.5 * (rsum + gap), mid, 0.5 * v_rel, 0.0, 0.0, di});
    disks.push_back({1, mid + 0.5 * (rsum + gap), mid, -0.5 * v_rel, 0.0, 0.0, dj});
  }
  System s;
  test::make_system(s, disks, st);
  auto backend = test::backend_for(config);

  auto overlap = [&] {
    const std::size_t a = test::slot_of(s, 0);
    if (is_wall(pair)) return 0.5 * di - s.p.y[a];
    const std::size_t b = test::slot_of(s, 1);
    return 0.5 * (di + dj) - std::hypot(s.p.x[a] - s.p.x[b], s.p.y[a] - s.p.y[b]);
  };
  auto rel_velocity = [&] {  // along the line of centres (x for pairs, y for the wall)
    const std::size_t a = test::slot_of(s, 0);
    if (is_wall(pair)) return s.p.vy[a];
    const std::size_t b = test::slot_of(s, 1);
    return s.p.vx[a] - s.p.vx[b];
  };
  const double v_before = rel_velocity();  // no force acts before the contact
  Measured m{};
  double prev = overlap(), t_start = -1, t_end = -1;
  int first = -1, last = -1, after = 0;
  const int max_steps = static_cast<int>(20.0 / dt);
  for (int k = 1; k <= max_steps; ++k) {
    backend->step(s);
    m.trace.record(s);
    const double cur = overlap();
    if (cur > 0.0) {
      if (first < 0) {
        first = k;
        t_start = dt * ((k - 1) + (-prev) / (cur - prev));
      }
      last = k;
    } else if (prev > 0.0 && t_end < 0) {
      t_end = dt * ((k - 1) + prev / (prev - cur));
    }
    for (std::size_t i = 0; i < s.p.n; ++i) {
      const double transverse = is_wall(pair) ? s.p.vx[i] : s.p.vy[i];
      m.max_vy = std::max(m.max_vy, std::fabs(transverse));
      m.max_omega = std::max(m.max_omega, std::fabs(s.p.omega[i]));
    }
    prev = cur;
    // Adams keeps contact forces in its derivative history for `order` steps after the
    // contact ends; wait well past that before reading the outgoing velocity.
    if (t_end >= 0 && ++after > 20) break;
  }
  EXPECT_GT(first, 0) << "no contact";
  EXPECT_GE(t_end, 0.0) << "contact never ended";
  m.e = -rel_velocity() / v_before;
  m.t_interp = t_end - t_start;
  m.contact_steps = last - first + 1;
  m.t_steps = m.contact_steps * dt;
  return m;
}

// The paper's numbers follow from the closed form (computed here, not copied into the
// engine comparison below).
TEST(CollisionClosedForm, MatchesPaperNumbers) {
  const ContactParams law{};
  EXPECT_NEAR(expected(Pair::LargeLarge, law).e, 0.401, 5e-4);
  EXPECT_NEAR(expected(Pair::SmallSmall, law).e, 0.263, 5e-4);
  EXPECT_NEAR(expected(Pair::LargeSmall, law).e, 0.321, 5e-4);
  EXPECT_NEAR(expected(Pair::LargeWall, law).e, 0.531, 5e-4);
  EXPECT_NEAR(expected(Pair::SmallWall, law).e, 0.405, 5e-4);
  const auto ll = expected(Pair::LargeLarge, law);
  EXPECT_NEAR(ll.t_contact, 2.05, 5e-3);
  EXPECT_EQ(static_cast<int>(std::lround(ll.t_contact / 0.022)), 93);
}

// On a backend other than scalar, also the scalar run of the same collision, and its bits.
Measured collide_checked(Pair pair, IntegratorKind kind, double dt, double phase, const test::BackendConfig& config) {
  Measured m = collide(pair, kind, dt, phase, config);
  if (!test::is_reference(config)) {
    char what[96];
    std::snprintf(what, sizeof what, "%s %s dt=%g phase %.6f", pair_name(pair),
                  kind == IntegratorKind::Adams ? "Adams" : "Verlet", dt, phase);
    test::expect_same_bits(m.trace, collide(pair, kind, dt, phase, test::reference_config()).trace, config, what);
  }
  return m;
}

class HeadOn : public test::OnEveryBackend<std::tuple<Pair, IntegratorKind, test::BackendConfig>> {};

TEST_P(HeadOn, RestitutionAndContactTimeConvergeToClosedForm) {
  const auto [pair, kind, config] = GetParam();
  const char* kind_name = kind == IntegratorKind::Adams ? "Adams" : "Verlet";
  const ContactParams law{};
  const auto ref = expected(pair, law);
  const auto [di, dj] = diameters(pair);
  const double mi = test::disk_mass(di);
  const double meff = is_wall(pair) ? mi : mi * test::disk_mass(dj) / (mi + test::disk_mass(dj));

  // The canonical collision: the contact begins half-way through a step.
  const Measured mid = collide_checked(pair, kind, 0.022, 0.5, config);
  const double mid_err = std::fabs(mid.e - ref.e) / ref.e;
  std::printf(
      "[collision] %s %-10s %-6s dt=0.022 phase 0.5: e=%.6f (closed %.6f, rel err %.2e), "
      "t_c=%.5f (closed %.5f), %d steps with overlap\n",
      test::describe(config).c_str(), pair_name(pair), kind_name, mid.e, ref.e, mid_err, mid.t_interp, ref.t_contact,
      mid.contact_steps);
  EXPECT_LT(mid_err, 0.02);

  // The force jumps where the contact begins and ends: the dashpot term eta_n v^n is not
  // zero at delta = 0 (eta_n v0 at the start, eta_n e v0 at the end). Either integrator
  // places each jump to within a step; measured, the outgoing velocity is off by up to
  // about eta_n (e v0) dt / meff, i.e. a relative error in e up to about eta_n dt / meff,
  // whose sign and size depend on where inside a step the contact begins and ends (for
  // Adams it takes two values as the start phase sweeps a step, K dt (c - F) and
  // K dt (c - F + 1), K = eta_n / meff, F depending on t_c / dt, c near 0: the worst case
  // is between K dt / 2 and K dt and the phase mean near 0). A single start phase per dt
  // would make the convergence look erratic,
  // so every dt is run at kPhases start phases spread over one step: we check the worst
  // case (bounded by a first-order law) and the phase average (the restitution a gas with
  // collisions at random phases sees).
  constexpr int kPhases = 64;
  constexpr int kDts = 4;
  const double dts[kDts] = {0.022, 0.011, 0.0055, 0.00275};
  double max_e[kDts], mean_e[kDts], max_t[kDts];
  for (int k = 0; k < kDts; ++k) {
    const double dt = dts[k];
    double e_lo = 1e9, e_hi = -1e9;
    int n_lo = 1 << 30, n_hi = 0;
    max_e[k] = mean_e[k] = max_t[k] = 0.0;
    for (int ph = 0; ph < kPhases; ++ph) {
      const Measured m = collide_checked(pair, kind, dt, (ph + 0.5) / kPhases, config);
      const double err = (m.e - ref.e) / ref.e;
      max_e[k] = std::max(max_e[k], std::fabs(err));
      mean_e[k] += err / kPhases;
      max_t[k] = std::max(max_t[k], std::fabs(m.t_interp - ref.t_contact) / ref.t_contact);
      e_lo = std::min(e_lo, m.e);
      e_hi = std::max(e_hi, m.e);
      n_lo = std::min(n_lo, m.contact_steps);
      n_hi = std::max(n_hi, m.contact_steps);
      // Head-on without spin: no transverse motion and no spin may appear.
      EXPECT_EQ(m.max_vy, 0.0);
      EXPECT_EQ(m.max_omega, 0.0);
      // Counting the steps whose end state overlaps samples the contact to within a step.
      EXPECT_NEAR(m.t_steps, m.t_interp, dt);
    }
    std::printf(
        "[collision] %s %-10s %-6s dt=%-7g e in [%.6f, %.6f] (closed %.6f): rel err max "
        "%.2e, phase mean %+.2e; t_c rel err max %.2e; %d-%d steps with overlap\n",
        test::describe(config).c_str(), pair_name(pair), kind_name, dt, e_lo, e_hi, ref.e, max_e[k], mean_e[k],
        max_t[k], n_lo, n_hi);
    // First-order bound of the jump error (with room for the smooth truncation error).
    EXPECT_LT(max_e[k], 1.5 * law.eta_n * dt / meff) << "dt = " << dt;
  }
  // At the paper's dt: the phase-averaged restitution within 2%, contact time within 1%.
  EXPECT_LT(std::fabs(mean_e[0]), 0.02);
  EXPECT_LT(max_t[0], 0.01);
  // Convergence: the worst case shrinks with dt. The jump error's worst case lies between
  // K dt / 2 and K dt, so 8x smaller dt gives at least 4x smaller worst case for the jump
  // part; we ask for 2x, and a decrease from 0.022 to 0.0055.
  EXPECT_LT(max_e[2], max_e[0]);
  EXPECT_LT(max_e[3], 0.5 * max_e[0]);
  EXPECT_LT(max_t[3], 0.5 * max_t[0]);
  if (kind == IntegratorKind::Verlet) {
    // Verlet's dashpot sees the half-step velocity v_{n+1/2}: a smooth first-order bias
    // that the phase average exposes. It must halve with dt (8x smaller dt: < 1/4).
    EXPECT_LT(std::fabs(mean_e[3]), 0.25 * std::fabs(mean_e[0]));
  } else {
    // Adams (AM corrector 9/24, 19/24, -5/24, 1/24) integrates a jump J at phase p of a
    // step with an impulse error (p - 1/2) J dt, zero on average over p, and its smooth
    // error is of third order or more: the phase average is far below the worst case.
    for (int k = 0; k < kDts; ++k)
      EXPECT_LT(std::fabs(mean_e[k]), 0.1 * law.eta_n * dts[k] / meff) << "dt = " << dts[k];
  }
}

INSTANTIATE_TEST_SUITE_P(PairsAndIntegrators, HeadOn,
                         ::testing::Combine(::testing::Values(Pair::LargeLarge, Pair::SmallSmall, Pair::LargeSmall,
                                                              Pair::LargeWall, Pair::SmallWall),
                                            ::testing::Values(IntegratorKind::Adams, IntegratorKind::Verlet),
                                            ::testing::ValuesIn(test::each_backend())),
                         [](const auto& info) {
                           return std::string(pair_name(std::get<0>(info.param))) +
                                  (std::get<1>(info.param) == IntegratorKind::Adams ? "_Adams_" : "_Verlet_") +
                                  test::config_name(std::get<2>(info.param));
                         });

}  // namespace
