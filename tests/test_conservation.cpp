// Conservation laws: linear momentum, angular momentum (and the couple of the paper's
// torque arm), and energy of an elastic gas.
//
// L = sum_i (m_i r_i x v_i + I_i w_i) about the origin. For a pair, the force on i is
// F = -F^n n - F^t t and j receives -F, so
//   dL/dt = (r_i - r_j) x F + tau_i + tau_j = -|r_ij| F^t + (arm_i + arm_j) F^t.
// With the arm at the contact point (d/2 - delta/2 each) arm_i + arm_j = |r_ij| and L is
// conserved. With the paper's arm d/2 (TorqueArm::HalfDiameter) arm_i + arm_j =
// |r_ij| + delta: the two contact points, one on each disk, lie delta apart along n, and the
// equal and opposite tangential forces acting there form a couple delta F^t, so
//   dL/dt = delta F^t.
// Velocity Verlet keeps L exactly for central forces (each half kick adds
// dt/2 * sum(r x F + tau), the drift moves r along v), so with the couple the change over a
// run is sum over force evaluations of dt * delta * F^t, to round-off.
//
// Every test runs on each backend of the build (test::each_backend: scalar, simd at each
// instruction set, omp and omp-simd at 2 threads) with the same assertions, and its
// state_hash after each step (the energy gas: at each energy sample, with the energies)
// must equal the scalar run's.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>

#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "energy_gas.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

const char* name(IntegratorKind k) { return k == IntegratorKind::Adams ? "Adams" : "Verlet"; }

struct Totals {
  double px, py, l;
  double p_scale, l_scale;  // sums of the magnitudes of the terms (round-off scale)
};

Totals totals(const System& s) {
  Totals t{0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < s.p.n; ++i) {
    const double m = 1.0 / s.p.inv_mass[i], inertia = 1.0 / s.p.inv_inertia[i];
    t.px += m * s.p.vx[i];
    t.py += m * s.p.vy[i];
    t.p_scale += m * std::hypot(s.p.vx[i], s.p.vy[i]);
    const double orbital = m * (s.p.x[i] * s.p.vy[i] - s.p.y[i] * s.p.vx[i]);
    t.l += orbital + inertia * s.p.omega[i];
    t.l_scale += std::fabs(orbital) + std::fabs(inertia * s.p.omega[i]);
  }
  return t;
}

struct PairRun {
  Totals before, after;
  double couple_sum = 0.0;  // sum over force evaluations of dt * delta * F^t
  int contact_evals = 0;
  double dw0 = 0.0, dw1 = 0.0;  // spin changes of the two disks
  test::HashTrace trace;        // state_hash after every step
};

// An oblique collision of a large disk (id 0, spinning) into a small one (id 1), away from
// the walls. Runs until 20 steps after the contact ended.
PairRun pair_collision(const ContactParams& law, IntegratorKind kind, double dt, const test::BackendConfig& config) {
  test::Setup st;
  st.law = law;
  st.integrator = kind;
  st.dt = dt;
  System s;
  test::make_system(s, {{0, 8.0, 10.0, 1.0, 0.1, 0.5, 1.0}, {1, 9.3, 10.35, -0.2, 0.0, -0.3, 1.0 / 1.4}}, st);
  auto backend = test::backend_for(config);
  PairRun r;
  r.before = totals(s);
  const double w0 = s.p.omega[test::slot_of(s, 0)], w1 = s.p.omega[test::slot_of(s, 1)];
  bool began = false;
  int after = 0;
  const int max_steps = static_cast<int>(40.0 / dt);
  for (int k = 0; k < max_steps; ++k) {
    backend->step(s);
    r.trace.record(s);
    const std::size_t a = test::slot_of(s, 0), b = test::slot_of(s, 1);
    const double dx = s.p.x[a] - s.p.x[b], dy = s.p.y[a] - s.p.y[b];
    const double dist = std::hypot(dx, dy);
    const double delta = 0.5 * (s.p.diameter[a] + s.p.diameter[b]) - dist;
    if (s.p.fx[a] != 0.0 || s.p.fy[a] != 0.0) {
      // Forces of the last evaluation, at the state where it was made (Verlet: these
      // positions; Adams: the predicted ones, so this sum is only approximate there).
      // F^t = -(F_a . t) with t = (-n_y, n_x), n from b to a; the couple delta F^t does not
      // depend on which disk is called i.
      const double nx = dx / dist, ny = dy / dist;
      const double ft = -(s.p.fx[a] * -ny + s.p.fy[a] * nx);
      r.couple_sum += dt * delta * ft;
      ++r.contact_evals;
    }
    began = began || delta > 0.0;
    if (began && delta <= 0.0 && ++after > 20) break;
  }
  EXPECT_TRUE(began) << "no contact";
  EXPECT_EQ(after, 21) << "the contact never ended";
  for (std::size_t i = 0; i < s.p.n; ++i)
    for (int w = 0; w < kNumWalls; ++w) EXPECT_GT(s.box.wall_distance(w, s.p.x[i], s.p.y[i]), 0.5 * s.p.diameter[i]);
  r.after = totals(s);
  r.dw0 = s.p.omega[test::slot_of(s, 0)] - w0;
  r.dw1 = s.p.omega[test::slot_of(s, 1)] - w1;
  return r;
}

// pair_collision() on config and, on a backend other than scalar, the scalar run of the same
// case (`what`), whose bits it must give.
PairRun pair_collision_checked(const char* what, const ContactParams& law, IntegratorKind kind, double dt,
                               const test::BackendConfig& config) {
  PairRun r = pair_collision(law, kind, dt, config);
  if (!test::is_reference(config))
    test::expect_same_bits(r.trace, pair_collision(law, kind, dt, test::reference_config()).trace, config,
                           std::string(what) + " " + name(kind) + " dt=" + std::to_string(dt));
  return r;
}

std::string integrator_and_backend(
    const testing::TestParamInfo<std::tuple<IntegratorKind, test::BackendConfig>>& info) {
  return std::string(name(std::get<0>(info.param))) + "_" + test::config_name(std::get<1>(info.param));
}

std::string backend_name(const testing::TestParamInfo<test::BackendConfig>& info) {
  return test::config_name(info.param);
}

// ---- (a) linear momentum --------------------------------------------------------------

class MomentumPair : public test::OnEveryBackend<std::tuple<IntegratorKind, test::BackendConfig>> {};

TEST_P(MomentumPair, FrictionalObliqueImpactKeepsMomentumToRoundOff) {
  const auto [kind, config] = GetParam();
  const ContactParams law{};  // mu = 0.4, k_t = 0.1, eta_n = eta_t = 0.35
  const PairRun r = pair_collision_checked("momentum", law, kind, 0.022, config);
  const double dp = std::hypot(r.after.px - r.before.px, r.after.py - r.before.py);
  const double rel = dp / r.before.p_scale;
  std::printf(
      "[momentum] %s %-6s P (%.15f, %.15f) -> (%.15f, %.15f): |dP| = %.2e, relative "
      "%.2e; spin changes %.4f, %.4f; %d contact evals\n",
      test::describe(config).c_str(), name(kind), r.before.px, r.before.py, r.after.px, r.after.py, dp, rel, r.dw0,
      r.dw1, r.contact_evals);
  // The collision did something (friction spun both disks), and momentum is unchanged.
  ASSERT_GT(r.contact_evals, 10);
  EXPECT_GT(std::fabs(r.dw0), 1e-3);
  EXPECT_GT(std::fabs(r.dw1), 1e-3);
  EXPECT_LT(rel, 1e-13);
}

INSTANTIATE_TEST_SUITE_P(Conservation, MomentumPair,
                         ::testing::Combine(::testing::Values(IntegratorKind::Adams, IntegratorKind::Verlet),
                                            ::testing::ValuesIn(test::each_backend())),
                         integrator_and_backend);

// ---- (b) angular momentum, frictionless ------------------------------------------------

class AngularMomentum : public test::OnEveryBackend<test::BackendConfig> {};

TEST_P(AngularMomentum, FrictionlessVerletKeepsItToRoundOff) {
  const test::BackendConfig& config = GetParam();
  ContactParams law;
  law.mu = 0.0;
  const PairRun r = pair_collision_checked("frictionless", law, IntegratorKind::Verlet, 0.022, config);
  const double rel = std::fabs(r.after.l - r.before.l) / r.before.l_scale;
  std::printf("[angular momentum] %s frictionless Verlet: L %.15f -> %.15f, relative %.2e\n",
              test::describe(config).c_str(), r.before.l, r.after.l, rel);
  ASSERT_GT(r.contact_evals, 10);
  EXPECT_EQ(r.dw0, 0.0);  // no tangential force at mu = 0
  EXPECT_EQ(r.dw1, 0.0);
  EXPECT_LT(rel, 1e-13);
}

TEST_P(AngularMomentum, FrictionlessAdamsErrorShrinksWithDt) {
  const test::BackendConfig& config = GetParam();
  ContactParams law;
  law.mu = 0.0;
  const double dts[] = {0.022, 0.011, 0.0055};
  double rel[3];
  for (int k = 0; k < 3; ++k) {
    const PairRun r = pair_collision_checked("frictionless", law, IntegratorKind::Adams, dts[k], config);
    rel[k] = std::fabs(r.after.l - r.before.l) / r.before.l_scale;
    std::printf("[angular momentum] %s frictionless Adams dt=%-7g L %.15f -> %.15f, relative %.2e\n",
                test::describe(config).c_str(), dts[k], r.before.l, r.after.l, rel[k]);
    ASSERT_GT(r.contact_evals, 10);
  }
  // A truncation error, not round-off, and of high order: the jumps of the dashpot force
  // at contact start and end, which limit the restitution to first order, act along n and
  // so leave L alone to first order. Measured: 9.2e-9, 4.8e-10, 2.7e-11 (about dt^4.2).
  // We ask for a bound 100x the measured one at the paper's dt and at least second order
  // (4x smaller dt: 16x smaller error; asked: 8x).
  EXPECT_GT(rel[0], 1e-14);  // not round-off: Adams does not keep L exactly
  EXPECT_LT(rel[0], 1e-6);
  EXPECT_LT(rel[1], rel[0]);
  EXPECT_LT(rel[2], 0.125 * rel[0]);
}

// ---- (c) angular momentum with friction: torque arm -----------------------------------

TEST_P(AngularMomentum, ContactPointArmVerletKeepsItToRoundOff) {
  const test::BackendConfig& config = GetParam();
  ContactParams law;  // mu = 0.4
  law.torque_arm = TorqueArm::ContactPoint;
  const PairRun r = pair_collision_checked("contact-point arm", law, IntegratorKind::Verlet, 0.022, config);
  const double rel = std::fabs(r.after.l - r.before.l) / r.before.l_scale;
  std::printf(
      "[angular momentum] %s mu=0.4 contact-point arm Verlet: L %.15f -> %.15f, relative "
      "%.2e (for scale: sum dt delta F^t = %.3e)\n",
      test::describe(config).c_str(), r.before.l, r.after.l, rel, r.couple_sum);
  ASSERT_GT(r.contact_evals, 10);
  EXPECT_GT(std::fabs(r.dw0), 1e-3);  // friction acted
  EXPECT_LT(rel, 1e-13);
}

INSTANTIATE_TEST_SUITE_P(Conservation, AngularMomentum, ::testing::ValuesIn(test::each_backend()), backend_name);

class HalfDiameterArm : public test::OnEveryBackend<std::tuple<IntegratorKind, test::BackendConfig>> {};

TEST_P(HalfDiameterArm, AngularMomentumChangesByTheCouple) {
  const auto [kind, config] = GetParam();
  const ContactParams law{};  // the paper's law as printed: arm d/2
  const PairRun r = pair_collision_checked("half-diameter arm", law, kind, 0.022, config);
  const double dl = r.after.l - r.before.l;
  std::printf(
      "[angular momentum] %s mu=0.4 half-diameter arm %-6s: dL = %.12e, sum dt delta F^t "
      "= %.12e (ratio %.9f), |dL|/L_scale = %.2e\n",
      test::describe(config).c_str(), name(kind), dl, r.couple_sum, dl / r.couple_sum,
      std::fabs(dl) / r.before.l_scale);
  ASSERT_GT(r.contact_evals, 10);
  // Not conserved: far above round-off ...
  EXPECT_GT(std::fabs(dl), 1e-8 * r.before.l_scale);
  // ... and equal to the couple. Verlet applies each evaluation's forces for exactly dt, so
  // the agreement is to round-off; Adams mixes the forces of several evaluations (at
  // predicted states), so only to its truncation error.
  // Measured: Verlet ratio dL / couple = 1 - 2e-12, Adams 1 - 1.6e-5.
  const double tol = kind == IntegratorKind::Verlet ? 1e-9 : 1e-3;
  EXPECT_NEAR(dl, r.couple_sum, tol * std::fabs(r.couple_sum));
}

INSTANTIATE_TEST_SUITE_P(Conservation, HalfDiameterArm,
                         ::testing::Combine(::testing::Values(IntegratorKind::Adams, IntegratorKind::Verlet),
                                            ::testing::ValuesIn(test::each_backend())),
                         integrator_and_backend);

// ---- (d) energy of an elastic, frictionless gas ----------------------------------------

void check_energy_gas(IntegratorKind kind, std::uint64_t steps, double bound, const test::BackendConfig& config) {
  const char* integrator = kind == IntegratorKind::Adams ? "adams" : "verlet";
  const test::EnergyRun r = test::energy_gas(config, integrator, "0.022", steps);
  std::printf(
      "[energy] %s %-6s %llu steps: E0 = %.6f, max |E-E0|/E0 = %.3e, final (E-E0)/E0 = "
      "%+.3e, %.1f s\n",
      test::describe(config).c_str(), name(kind), static_cast<unsigned long long>(r.steps), r.e0, r.max_dev,
      r.final_dev, r.seconds);
  EXPECT_GT(r.e0, 0.0);
  EXPECT_LT(r.max_dev, bound);
  if (!test::is_reference(config)) {
    const test::EnergyRun ref = test::energy_gas(test::reference_config(), integrator, "0.022", steps);
    test::expect_same_bits(r.trace, ref.trace, config, std::string("the elastic gas, ") + name(kind));
    // The energies come from observe(), whose reductions have a fixed order: the same bits.
    EXPECT_EQ(r.e0, ref.e0);
    EXPECT_EQ(r.max_dev, ref.max_dev);
    EXPECT_EQ(r.final_dev, ref.final_dev);
  }
}

class Energy : public test::OnEveryBackend<test::BackendConfig> {};

}  // namespace

// E0 = 296.53 (sum m v^2 / 2 = total mass / 2 at speed 1; the initial state has no contact).
// 5e4 steps here (Verlet about 5 s, Adams about 11 s alone on one core, up to twice that
// under ctest -j2); the full 1e5 steps, and 2e5 steps at dt = 0.011, run in
// tests/long/test_energy_long.cpp. Measured (dt = 0.022, scalar backend, Release), max over
// samples every 100 steps of |E - E0|/E0:
//   Verlet: 2.79e-3 after 5e4 steps (final +2.70e-3), 7.32e-3 after 1e5 (final +6.21e-3):
//           no steady drift but a random walk of small jumps; at dt = 0.011 (2e5 steps,
//           same time span) 1.74e-3: second order.
//   Adams:  a steady loss, E/E0 - 1 = -4.03e-2 after 5e4 steps, -8.24e-2 after 1e5 (about
//           -3.7e-5 per unit time); at dt = 0.011 -8.17e-3 (order above 3). ABM in PEC mode
//           is not symplectic.
// At speed 1 the soft disks (k_n = 1) often interpenetrate almost completely: centre
// distances down to 3e-4 of d_i/2 + d_j/2 occur, and the force direction flips where the
// centres cross. Of the steps where E jumped by more than 5e-5 E0 (Verlet, first 2e4
// steps), 96% had a pair closer than 0.07 of its contact distance (73% of all steps do).
// Bounds: about twice the measured values.
TEST_P(Energy, ElasticGasVerlet5e4Steps) { check_energy_gas(IntegratorKind::Verlet, 50000, 6e-3, GetParam()); }
TEST_P(Energy, ElasticGasAdams5e4Steps) { check_energy_gas(IntegratorKind::Adams, 50000, 8e-2, GetParam()); }
INSTANTIATE_TEST_SUITE_P(Conservation, Energy, ::testing::ValuesIn(test::each_backend()), backend_name);
