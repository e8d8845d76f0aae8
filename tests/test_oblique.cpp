// Oblique disk-wall impacts with Coulomb friction, against impulse balances.
//
// Sign conventions (kernels/contact_law.hpp) for the bottom wall (wall 2, y = 0):
//   n = (0, 1) (the wall's inward normal), t = (-n_y, n_x) = (-1, 0);
//   v^t = v . t - d w / 2 = -(v_x + w d/2): minus the slip speed of the contact point;
//   force on the disk: -F^n n - F^t t = (F^t, -F^n); torque on it: +(d/2) F^t.
// So the friction force along x is F^t, it opposes the slip (F^t has the sign of
// h = k_t u^t + eta_t v^t, i.e. of -slip while sliding), and the torque (d/2) F^t spins the
// disk toward rolling (v_x + w d/2 -> 0).
//
// With normal_clamp the normal force F^n <= 0 never pulls, so the normal impulse is
// J_n = m dv_y >= 0 and the friction impulse along x is J_t = m dv_x.
//  * Gross sliding (|h| > mu |F^n| at every force evaluation): F^t = -mu |F^n| throughout,
//    so dv_x = -mu dv_y and dw = (d/2) J_t / I = -4 mu dv_y / d  (I = m d^2 / 8).
//  * Sticking for part of the contact: |F^t| < mu |F^n| there, so |J_t| < mu J_n.
//  * In both cases the only force acts at the contact point, so the angular momentum about
//    it, L_c = I w + m (v . t)(d/2) = I w - m v_x d/2, is unchanged: dL_c/dt =
//    (d/2) F^t - (d/2) F^t = 0 with the paper's arm d/2 (each integrator step adds
//    dt (d/2) F^t / I to w and dt F^t / m to v_x, so L_c is kept to round-off).
//
// Every case runs on each backend of the build (test::each_backend: scalar, simd at each
// instruction set, omp and omp-simd at 2 threads) with the same assertions, and its
// state_hash after each step must equal the scalar run's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <tuple>

#include "test_util.hpp"

using namespace jamdem;

namespace {

struct Impact {
  double m, inertia, d;
  double vx0, vy0, w0;                // before
  double vx1, vy1, w1;                // after the contact ended (and the Adams history emptied)
  int contact_evals = 0;              // force evaluations with a wall force
  int sliding_evals = 0;              // ... at the Coulomb cap |F^t| = mu |F^n|
  int sticking_evals = 0;             // ... strictly below it
  bool friction_opposes_slip = true;  // sign(F^t) = -sign(slip) whenever F^t != 0
  double min_slip = 1e9;              // smallest slip speed v_x + w d/2 seen (for a positive start)
  double max_abs_fn = 0.0;
  test::HashTrace trace;  // state_hash after every step
};

Impact impact(double d, double vx, double vy, const ContactParams& law, IntegratorKind kind,
              const test::BackendConfig& config, double dt = 0.022) {
  test::Setup st;
  st.law = law;
  st.integrator = kind;
  st.dt = dt;
  const double gap = -vy * 10.5 * dt;
  System s;
  test::make_system(s, {{0, 4.0, 0.5 * d + gap, vx, vy, 0.0, d}}, st);
  auto backend = test::backend_for(config);
  Impact r;
  r.d = d;
  r.m = 1.0 / s.p.inv_mass[0];
  r.inertia = 1.0 / s.p.inv_inertia[0];
  r.vx0 = s.p.vx[0];
  r.vy0 = s.p.vy[0];
  r.w0 = s.p.omega[0];
  bool began = false;
  int after = 0;
  for (int k = 0; k < 100000; ++k) {
    backend->step(s);
    r.trace.record(s);
    const double fx = s.p.fx[0], fy = s.p.fy[0];
    if (fx != 0.0 || fy != 0.0) {
      // fy = -F^n >= 0 with the clamp; fx = F^t.
      ++r.contact_evals;
      r.max_abs_fn = std::max(r.max_abs_fn, std::fabs(fy));
      const double cap = law.mu * fy;
      if (std::fabs(std::fabs(fx) - cap) <= 1e-12 * cap)
        ++r.sliding_evals;
      else if (std::fabs(fx) < cap)
        ++r.sticking_evals;
      const double slip = s.p.vx[0] + s.p.omega[0] * 0.5 * d;
      if (fx != 0.0 && slip != 0.0 && (fx > 0.0) == (slip > 0.0)) r.friction_opposes_slip = false;
      EXPECT_GE(fy, 0.0) << "the clamped normal force pulled at step " << k;
    }
    r.min_slip = std::min(r.min_slip, s.p.vx[0] + s.p.omega[0] * 0.5 * d);
    const bool touching = 0.5 * d - s.p.y[0] > 0.0;
    began = began || touching;
    if (began && !touching && ++after > 20) break;
  }
  EXPECT_TRUE(began) << "no contact";
  EXPECT_EQ(after, 21) << "the contact never ended";
  r.vx1 = s.p.vx[0];
  r.vy1 = s.p.vy[0];
  r.w1 = s.p.omega[0];
  return r;
}

const char* name(IntegratorKind k) { return k == IntegratorKind::Adams ? "Adams" : "Verlet"; }

// impact() on config and, on a backend other than scalar, the scalar run of the same case,
// whose bits it must give.
Impact impact_checked(const char* label, double d, double vx, double vy, const ContactParams& law, IntegratorKind kind,
                      const test::BackendConfig& config) {
  Impact r = impact(d, vx, vy, law, kind, config);
  if (!test::is_reference(config))
    test::expect_same_bits(r.trace, impact(d, vx, vy, law, kind, test::reference_config()).trace, config,
                           std::string(label) + " " + name(kind));
  return r;
}

// L_c = I w + m (v . t)(d/2), t = (-1, 0).
double l_contact(const Impact& r, double vx, double w) { return r.inertia * w - r.m * vx * 0.5 * r.d; }

// ---- gross sliding -------------------------------------------------------------------

class ObliqueSliding : public test::OnEveryBackend<std::tuple<double, IntegratorKind, test::BackendConfig>> {};

TEST_P(ObliqueSliding, ImpulsesFollowCoulombThroughout) {
  const auto [d, kind, config] = GetParam();
  ContactParams law;
  law.mu = 0.4;
  law.normal_clamp = true;
  // v_x = 2 against v_y = -0.5: the slip (about 2 at the start) never comes near zero.
  const Impact r = impact_checked(d == 1.0 ? "Large" : "Small", d, 2.0, -0.5, law, kind, config);
  const double dvx = r.vx1 - r.vx0, dvy = r.vy1 - r.vy0, dw = r.w1 - r.w0;
  std::printf(
      "[oblique sliding] %s d=%.4f %-6s dv_x=%.9f dv_y=%.9f (ratio %.12f, mu %.1f) "
      "dw=%.9f (predicted -4 mu dv_y/d = %.9f); %d evals, %d at the cap; "
      "L_c %.15f -> %.15f\n",
      test::describe(config).c_str(), d, name(kind), dvx, dvy, -dvx / dvy, law.mu, dw, -4.0 * law.mu * dvy / d,
      r.contact_evals, r.sliding_evals, l_contact(r, r.vx0, r.w0), l_contact(r, r.vx1, r.w1));
  ASSERT_GT(r.contact_evals, 10);
  // The normal velocity reverses (the bounce is real) and the contact slides at every
  // force evaluation, friction always opposing the slip, which stays positive.
  EXPECT_GT(r.vy1, 0.0);
  EXPECT_EQ(r.sliding_evals, r.contact_evals);
  EXPECT_TRUE(r.friction_opposes_slip);
  EXPECT_GT(r.min_slip, 0.0);
  // Impulse balance: |dv_t| = mu |dv_n|, friction against the motion (dv_x < 0).
  const double tol = 1e-12 * (std::fabs(r.vx0) + std::fabs(r.vy0));
  EXPECT_LT(dvx, 0.0);
  EXPECT_NEAR(dvx, -law.mu * dvy, tol);
  // Spin: dw = J_t (d/2) / I = -4 mu dv_y / d (negative: toward rolling in +x).
  EXPECT_LT(dw, 0.0);
  EXPECT_NEAR(dw, -4.0 * law.mu * dvy / d, tol / d);
  // Angular momentum about the contact point is conserved.
  EXPECT_NEAR(l_contact(r, r.vx1, r.w1), l_contact(r, r.vx0, r.w0), 1e-12 * r.m * std::hypot(r.vx0, r.vy0) * r.d);
}

INSTANTIATE_TEST_SUITE_P(DiametersAndIntegrators, ObliqueSliding,
                         ::testing::Combine(::testing::Values(1.0, 1.0 / 1.4),
                                            ::testing::Values(IntegratorKind::Adams, IntegratorKind::Verlet),
                                            ::testing::ValuesIn(test::each_backend())),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) == 1.0 ? "Large" : "Small") + "_" +
                                  name(std::get<1>(info.param)) + "_" + test::config_name(std::get<2>(info.param));
                         });

// ---- sticking ------------------------------------------------------------------------

struct StickCase {
  const char* label;
  double mu, vx, vy;
};

void PrintTo(const StickCase& c, std::ostream* os) {
  *os << c.label << " (mu " << c.mu << ", v = (" << c.vx << ", " << c.vy << "))";
}

class ObliqueSticking : public test::OnEveryBackend<std::tuple<StickCase, IntegratorKind, test::BackendConfig>> {};

TEST_P(ObliqueSticking, FrictionBelowCapAndContactAngularMomentumKept) {
  const auto [c, kind, config] = GetParam();
  ContactParams law;
  law.mu = c.mu;
  law.normal_clamp = true;
  const double d = 1.0;
  const Impact r = impact_checked(c.label, d, c.vx, c.vy, law, kind, config);
  const double jn = r.m * (r.vy1 - r.vy0), jt = r.m * (r.vx1 - r.vx0);
  const double slip0 = r.vx0 + r.w0 * 0.5 * d, slip1 = r.vx1 + r.w1 * 0.5 * d;
  const double l0 = l_contact(r, r.vx0, r.w0), l1 = l_contact(r, r.vx1, r.w1);
  std::printf(
      "[oblique sticking] %s %-10s %-6s J_n=%.6f J_t=%.6f |J_t|/(mu J_n)=%.4f; %d evals: "
      "%d below the cap, %d at it; slip %.6f -> %.6f; L_c %.15f -> %.15f\n",
      test::describe(config).c_str(), c.label, name(kind), jn, jt, std::fabs(jt) / (law.mu * jn), r.contact_evals,
      r.sticking_evals, r.sliding_evals, slip0, slip1, l0, l1);
  ASSERT_GT(r.contact_evals, 10);
  EXPECT_GT(jn, 0.0);
  // Most of the contact is below the Coulomb cap, and so is the total impulse, strictly.
  EXPECT_GT(r.sticking_evals, r.contact_evals / 2);
  EXPECT_LT(std::fabs(jt), (1.0 - 1e-3) * law.mu * jn);
  // Friction acts against the initial slip and reduces it. (While sticking, F^t is the
  // tangential spring-dashpot h: it can overshoot and reverse the slip, so its sign is
  // not tied to the instantaneous slip as it is while sliding.)
  EXPECT_LT(jt * slip0, 0.0);
  EXPECT_LT(std::fabs(slip1), std::fabs(slip0));
  // Angular momentum about the contact point is conserved (to round-off).
  EXPECT_NEAR(l1, l0, 1e-12 * r.m * std::hypot(r.vx0, r.vy0) * d);
}

INSTANTIATE_TEST_SUITE_P(CasesAndIntegrators, ObliqueSticking,
                         ::testing::Combine(::testing::Values(StickCase{"HighMu", 10.0, 2.0, -0.5},
                                                              StickCase{"SlowSlip", 0.4, 0.05, -1.0}),
                                            ::testing::Values(IntegratorKind::Adams, IntegratorKind::Verlet),
                                            ::testing::ValuesIn(test::each_backend())),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param).label) + "_" + name(std::get<1>(info.param)) +
                                  "_" + test::config_name(std::get<2>(info.param));
                         });

}  // namespace
