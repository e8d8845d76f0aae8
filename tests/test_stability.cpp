// The stability analysis against the engine, and the stiff and extreme cases of
// docs/stability.md (each asserts its outcome: stable and accurate, or a clear refusal).
//
// The squeezed disk: one disk of diameter d between the left and right walls at
// W = d - 2 delta0 (the top and bottom walls far away) has three decoupled linear modes
// about its rest position (m its mass, I = m d^2/8, so (d/2)^2/I = 2/m):
//   x translation   normal springs of both walls:      k/m = 2 k_n/m, c/m = 2 eta_n/m
//   y translation   tangential springs u^t_L - u^t_R:   k/m = 2 k_t/m, c/m = 2 eta_t/m
//   rotation        tangential springs u^t_L + u^t_R:   k/m = 4 k_t/m, c/m = 4 eta_t/m
// (the tangential ones with the spring advanced by the force kernel, u^t += dt v^t).
// With mu large nothing slips, so the engine is exactly linear there: its growth rate per
// step must be log(rho) of kernels/stability.hpp, and just above the critical dt it grows.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <chrono>
#include <limits>
#include <numbers>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "driver/studies/accuracy.hpp"
#include "driver/scene/check.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/guards.hpp"
#include "kernels/stability.hpp"
#include "energy_gas.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace jamdem {
// In the namespace of Method, where gtest's printer finds it (ADL); static: this file's own.
static void PrintTo(const Method& me, std::ostream* os) { *os << me.name(); }
}  // namespace jamdem

namespace {

constexpr double kSmall = 1.0 / 1.4;

std::vector<Method> methods() {
  std::vector<Method> m{{IntegratorKind::Verlet, 1}};
  for (int k = 1; k <= kMaxAdamsOrder; ++k) m.push_back({IntegratorKind::Adams, k});
  return m;
}

enum class Mode { Normal, NormalOverdamped, Rotation };

const char* mode_name(Mode mode) {
  switch (mode) {
    case Mode::Normal:
      return "normal";
    case Mode::NormalOverdamped:
      return "overdamped";
    default:
      return "rotation";
  }
}

// gtest prints the parameters (failure messages, the ctest names): "(adams-3, overdamped)".
void PrintTo(Mode mode, std::ostream* os) { *os << mode_name(mode); }

struct Squeezed {
  ContactParams law;
  ModeModel model;
};

Squeezed squeezed(Mode mode) {
  const double m = test::disk_mass(kSmall);
  Squeezed s;
  s.law.kn = 1.0;
  s.law.eta_n = mode == Mode::NormalOverdamped ? 3.0 : 0.35;
  if (mode == Mode::Rotation) {
    s.law.kt = 1.0;  // k_t = k_n
    s.law.eta_t = 0.35;
    s.law.mu = 10.0;
    s.model = {4.0 * s.law.kt / m, 4.0 * s.law.eta_t / m, true};
  } else {
    s.law.mu = 0.0;
    s.model = {2.0 * s.law.kn / m, 2.0 * s.law.eta_n / m, false};
  }
  return s;
}

// Growth rate per step of the perturbed mode: log of the envelope ratio over windows of
// 5 steps over the second half of the record (the dominant mode), while the contact is
// linear and the amplitude is well above round-off.
struct Growth {
  double rate = 0;
  double final_amp = 0;
};
Growth measure(Mode mode, const Method& me, double dt, double amp0) {
  const Squeezed sq = squeezed(mode);
  const double delta0 = 0.02, w = kSmall - 2 * delta0;
  test::Setup st;
  st.law = sq.law;
  st.integrator = me.kind;
  st.order = me.kind == IntegratorKind::Adams ? me.order : 1;
  st.dt = dt;
  std::vector<test::Disk> disks{
      {0, 0.5 * w + (mode == Mode::Rotation ? 0.0 : amp0), 10.0, 0, 0, mode == Mode::Rotation ? amp0 : 0.0, kSmall}};
  System s;
  test::make_system(s, disks, st);
  s.box = Box{0.0, w, 0.0, 20.0};
  auto b = make_backend("scalar", 1);
  // Velocities, not positions: x - W/2 cannot resolve below an ulp of W/2.
  auto amp = [&] { return mode == Mode::Rotation ? std::fabs(s.p.omega[0]) : std::fabs(s.p.vx[0]); };
  const int window = 5;
  std::vector<double> env;
  for (int win = 0; win < 4000; ++win) {
    double mx = 0;
    for (int k = 0; k < window; ++k) {
      b->step(s);
      mx = std::max(mx, amp());
    }
    env.push_back(mx);
    // Stop while linear (delta0 = 0.02); a decay also while above round-off (a growth may
    // dip first: the growing mode starts with a small share of the perturbation).
    if (mx > 1e-3 || (amp0 > 1e-8 && mx < 1e-14)) break;
  }
  // The rate over the second half of the record, where the dominant mode has taken over.
  Growth g;
  g.final_amp = env.back();
  const int last = static_cast<int>(env.size()) - 1, from = last / 2;
  if (last - from >= 4) g.rate = std::log(env[last] / env[from]) / ((last - from) * window);
  return g;
}

}  // namespace

TEST(StabilityAnalysis, VerletUndampedLimitIsTwoOverOmega) {
  for (double k : {0.5, 1.0, 5.0, 1e4}) {
    const ModeModel m{k, 0.0, false};
    EXPECT_NEAR(critical_dt({IntegratorKind::Verlet, 1}, m) * std::sqrt(k), 2.0, 1e-6) << "k/m " << k;
  }
}

TEST(StabilityAnalysis, PaperSceneIsLimitedByTheSmallTangentialMode) {
  const SceneStability st = analyse_stability(ContactParams{}, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 3);
  ASSERT_EQ(st.limits.size(), 6u);
  for (std::size_t k = 0; k < st.limits.size(); ++k) {
    EXPECT_EQ(st.limits[k].mode, "tangential 0.7143-0.7143") << st.limits[k].method.name();
    if (k >= 2) {
      EXPECT_LT(st.limits[k].dt_crit, st.limits[k - 1].dt_crit) << "Adams limits shrink with order";
    }
  }
  EXPECT_GT(st.limits[0].dt_crit, st.limits[1].dt_crit) << "Verlet beats every Adams order";
  EXPECT_GT(st.scene.dt_crit, 0.022);      // adams-3: the paper's dt is stable
  EXPECT_LT(st.limits[5].dt_crit, 0.022);  // adams-5: it is not
  Scene sc;
  sc.adams_order = 5;
  EXPECT_TRUE(dt_refusal(sc, analyse_stability(sc.law, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 5)));
  EXPECT_FALSE(dt_refusal(sc, st));
}

class EngineLimit : public ::testing::TestWithParam<std::tuple<Method, Mode>> {};

// Just below the critical dt the mode decays, just above it grows, and the engine's rate
// is the analysis' log(rho) on both sides.
TEST_P(EngineLimit, GrowthRateMatchesSpectralRadius) {
  const auto [me, mode] = GetParam();
  const ModeModel model = squeezed(mode).model;
  const double dc = critical_dt(me, model);
  ASSERT_GT(dc, 0.0);
  for (double f : {0.97, 1.03}) {
    const double dt = f * dc;
    const double predicted = std::log(spectral_radius(me, dt, model));
    const Growth g = measure(mode, me, dt, f < 1 ? 1e-5 : 1e-12);  // e^20 of room either way
    std::printf("[limit] %-8s mode %d dt_c %.6g x %.2f: rate %.5g predicted %.5g\n", me.name().c_str(),
                static_cast<int>(mode), dc, f, g.rate, predicted);
    const double tol = 0.1 * std::fabs(predicted) + 2e-4;
    if (f < 1) {
      // The slowest mode may not dominate yet within the record: it decays at least as
      // fast as the spectral radius allows.
      EXPECT_LT(g.rate, 0.0) << "decays below the limit";
      EXPECT_LT(g.rate, predicted + tol);
    } else {
      EXPECT_GT(g.rate, 0.0) << "grows above the limit";
      EXPECT_GT(g.final_amp, 1e-4) << "grown by 1e8 at least";
      EXPECT_NEAR(g.rate, predicted, tol);
    }
  }
}

// "adams3_overdamped": the method's name without its '-', then the mode.
std::string limit_name(const ::testing::TestParamInfo<std::tuple<Method, Mode>>& info) {
  std::string method = std::get<0>(info.param).name();
  std::erase(method, '-');
  return method + "_" + mode_name(std::get<1>(info.param));
}

INSTANTIATE_TEST_SUITE_P(AllMethods, EngineLimit,
                         ::testing::Combine(::testing::ValuesIn(methods()),
                                            ::testing::Values(Mode::Normal, Mode::NormalOverdamped, Mode::Rotation)),
                         limit_name);

// ---------------------------------------------------------------- the catalogue

namespace {

double closed_e(const ContactParams& law, double di, double dj) {
  const double mi = test::disk_mass(di);
  const double meff = dj > 0 ? mi * test::disk_mass(dj) / (mi + test::disk_mass(dj)) : mi;
  return test::closed_form(law.kn, law.eta_n, meff).e;
}

// The fraction of its limit that the paper's dt is for adams-3 (0.387): "the same
// distance from the limit" when a case changes the limit.
double paper_fraction() {
  return 0.022 / analyse_stability(ContactParams{}, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 3).scene.dt_crit;
}

System from_scene(const std::string& text, const std::vector<std::string>& overrides = {}) {
  const Scene sc = parse_scene(text, "case", overrides);
  System s;
  build_system(sc, s);
  return s;
}

// Steps with the guards checked every 10 steps; the first failure, if any.
std::optional<GuardFailure> run_guarded(System& s, std::uint64_t steps, const GuardLimits& lim = {}) {
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  if (auto f = check_guards(s, lim)) return f;
  for (std::uint64_t k = 1; k <= steps; ++k) {
    b->step(s);
    if (k % 10 == 0)
      if (auto f = check_guards(s, lim)) return f;
  }
  return std::nullopt;
}

double total_energy(const System& s) {
  const Observables o = make_backend("scalar", 1)->observe(s);
  return o.kinetic_energy + o.potential_energy;
}

const Method kAdams3{IntegratorKind::Adams, 3};
const Method kVerlet{IntegratorKind::Verlet, 1};

}  // namespace

// k_n = 1e4: the limit shrinks as 1/sqrt(k_n) (the normal mode is now the stiffest); the
// paper's dt is refused, and at the paper's fraction of the new limit the collisions are
// as accurate as the paper's are at its dt.
TEST(Extreme, StiffKn1e4WithDtScaledToTheLimit) {
  ContactParams law;
  law.kn = 1e4;
  for (const Method& me : {kAdams3, kVerlet}) {
    const SceneStability st = analyse_stability(law, {kSmall, 1.0}, 1.0, me.kind, me.order);
    EXPECT_EQ(st.scene.mode.rfind("normal", 0), 0u) << st.scene.mode;
    Scene sc;
    sc.law = law;
    sc.integrator = me.kind;
    EXPECT_TRUE(dt_refusal(sc, st)) << "dt 0.022 with kn 1e4 must be refused";
    const double dt = paper_fraction() * st.scene.dt_crit;
    for (auto [di, dj] : {std::pair{1.0, 1.0}, std::pair{kSmall, kSmall}, std::pair{1.0, 0.0}}) {
      const CollisionResult r = head_on(law, me, dt, di, dj, 0.5);
      ASSERT_TRUE(r.ended);
      EXPECT_NEAR(r.restitution / closed_e(law, di, dj), 1.0, 0.03)
          << me.name() << " " << di << "-" << dj << " dt " << dt;
    }
  }
}

// Size ratio 1:10: the small disks' tangential mode sets a limit about 50 times smaller
// and the paper's dt is refused. With the paper's eta_n every contact of a small disk is
// overdamped (meff 100 times smaller): it does not rebound but is captured, without being
// swallowed. Below the limit large-large collisions stay accurate and a mixed gas behaves.
TEST(Extreme, SizeRatio1To10) {
  const ContactParams law;
  const SceneStability st = analyse_stability(law, {0.1, 1.0}, 1.0, IntegratorKind::Adams, 3);
  EXPECT_EQ(st.scene.mode, "tangential 0.1-0.1");
  for (const auto& p : st.pairs) EXPECT_EQ(p.overdamped, p.name() != "1-1" && p.name() != "1-wall") << p.name();
  Scene sc;
  sc.diameters = {1.0, 0.1};
  EXPECT_TRUE(dt_refusal(sc, st));
  const double dt = paper_fraction() * st.scene.dt_crit;
  const CollisionResult ll = head_on(law, kAdams3, dt, 1.0, 1.0, 0.5);
  EXPECT_NEAR(ll.restitution / closed_e(law, 1.0, 1.0), 1.0, 0.01);
  // At relative speed 0.25 the captured pair drifts at 0.12 and stays clear of the walls for
  // the 60 time units head_on follows it (at speed 1 it reaches the right wall, which
  // squeezes the small disk into the large one whatever dt). The overlap of the capture is
  // the one a 16 times smaller step gives.
  const CollisionResult r = head_on(law, kAdams3, dt, 1.0, 0.1, 0.5, "scalar", 0.25);
  const CollisionResult fine = head_on(law, kAdams3, dt / 16, 1.0, 0.1, 0.5, "scalar", 0.25);
  EXPECT_GT(r.max_overlap, 0.0);
  EXPECT_NEAR(r.max_overlap, fine.max_overlap, 1e-3 * fine.max_overlap);
  EXPECT_LT(r.max_overlap, 0.1) << "captured, not swallowed";
  System s = from_scene("[particles]\ncount = 200\nphi = 0.3\ndiameters = [1.0, 0.1]\nspeed = 0.5\n",
                        {"run.dt=" + std::to_string(dt)});
  const double e0 = total_energy(s);
  EXPECT_FALSE(run_guarded(s, 3000));
  EXPECT_LT(total_energy(s), e0);
}

// eta = 0: no dissipation but the integrator's. Verlet keeps the energy; Adams PEC (m = 3)
// loses it; Adams m = 1 (Heun) gains it: its stability region misses the imaginary axis
// near 0, so the check's limit for it (growth below 1e-6 per period) is tiny and the
// paper's dt is refused (1e6 steps: tests/long).
TEST(Extreme, ElasticGasEnergyFollowsTheStabilityRegion) {
  const auto v = test::energy_gas("verlet", "0.022", 20000);
  const auto a3 = test::energy_gas("adams", "0.022", 20000);
  const auto a1 = test::energy_gas("adams", "0.022", 20000, {"run.adams_order=1"});
  std::printf("[elastic] verlet max %.3e, adams-3 final %+.3e, adams-1 final %+.3e\n", v.max_dev, a3.final_dev,
              a1.final_dev);
  EXPECT_LT(v.max_dev, 1e-2);
  EXPECT_LT(a3.final_dev, 0.0);
  EXPECT_GT(a1.final_dev, 0.0);
  ContactParams law;
  law.eta_n = law.eta_t = law.kt = law.mu = 0.0;
  const SceneStability st1 = analyse_stability(law, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 1);
  EXPECT_LT(st1.scene.dt_crit, 0.01);
  EXPECT_LT(st1.scene.dt_crit,
            0.1 * analyse_stability(law, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 3).scene.dt_crit);
  Scene sc;
  sc.law = law;
  sc.adams_order = 1;
  const auto msg = dt_refusal(sc, st1);
  ASSERT_TRUE(msg);
  EXPECT_NE(msg->find("stability limit"), std::string::npos) << *msg;
  EXPECT_FALSE(dt_refusal(sc, analyse_stability(law, {kSmall, 1.0}, 1.0, IntegratorKind::Verlet, 1)));
}

// Damping ratio > 1: no rebound (e = 0 by the closed form); the engine agrees and the
// overlap relaxes without blowing up at the paper's fraction of the (overdamped) limit.
TEST(Extreme, OverdampedContactsDoNotRebound) {
  ContactParams law;
  law.eta_n = 3.0;
  const SceneStability st = analyse_stability(law, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 3);
  for (const auto& p : st.pairs) {
    EXPECT_TRUE(p.overdamped) << p.name();
    EXPECT_EQ(p.restitution, 0.0);
  }
  const double dt = paper_fraction() * st.scene.dt_crit;
  const CollisionResult r = head_on(law, kAdams3, dt, 1.0, 1.0, 0.5);
  EXPECT_GT(r.max_overlap, 0.0);
  EXPECT_LT(std::fabs(r.restitution), 0.01) << "the disks do not come apart";
  EXPECT_TRUE(std::isfinite(r.restitution));
}

// mu = 0: no tangential force, so no torque at all, bit for bit. mu = 10 (always sticking) with the
// contact-point torque arm: angular momentum is conserved to the integrator's error and
// the collision dissipates.
TEST(Extreme, MuZeroAndMuTenObliqueCollision) {
  for (double mu : {0.0, 10.0}) {
    test::Setup st;
    st.law.mu = mu;
    st.law.torque_arm = TorqueArm::ContactPoint;
    System s;
    test::make_system(s, {{0, 9.0, 10.0, 0.5, 0.0, 0.0, 1.0}, {1, 11.0, 10.5, -0.5, 0.0, 0.0, 1.0}}, st);
    auto angular = [&] {
      double l = 0;
      for (std::size_t i = 0; i < s.p.n; ++i)
        l += (s.p.x[i] * s.p.vy[i] - s.p.y[i] * s.p.vx[i]) / s.p.inv_mass[i] + s.p.omega[i] / s.p.inv_inertia[i];
      return l;
    };
    const double l0 = angular(), e0 = total_energy(s);
    auto b = make_backend("scalar", 1);
    for (int k = 0; k < 400; ++k) b->step(s);
    ASSERT_GT(std::hypot(s.p.x[0] - s.p.x[1], s.p.y[0] - s.p.y[1]), 1.0) << "separated";
    if (mu == 0.0) {
      for (std::size_t i = 0; i < s.p.n; ++i) EXPECT_EQ(s.p.omega[i], 0.0) << "no torque without friction";
    } else {
      EXPECT_NE(s.p.omega[0], 0.0);
    }
    // Adams PEC conserves it only to its truncation error (with or without friction).
    EXPECT_NEAR(angular(), l0, 1e-5 * std::fabs(l0));
    EXPECT_LT(total_energy(s), e0);
  }
}

// k_t = k_n with mu = 10: the tangential mode with rotation is stiffer than the normal one
// and sets the pair limit. In a dense packing the collective tangential mode is stiffer
// still: at 0.9 of the pair limit the packing blows up, at 0.9 of the dense-packing limit
// (what jamdem check enforces) it is stable.
TEST(Extreme, KtEqualsKnTangentialModeSetsTheLimit) {
  ContactParams law;
  law.kt = law.kn;
  law.mu = 10.0;
  const SceneStability st = analyse_stability(law, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 3);
  EXPECT_EQ(st.scene.mode.rfind("tangential", 0), 0u) << st.scene.mode;
  double normal_only = 1e300;
  for (const auto& p : st.pairs) normal_only = std::min(normal_only, critical_dt(kAdams3, p.normal));
  EXPECT_LT(st.scene.dt_crit, normal_only);
  const std::string text =
      "[particles]\ncount = 256\nphi = 0.85\nplacement = \"lattice\"\n[contact]\nkt = 1.0\nmu = 10.0\n"
      "[run]\nadams_order = 3\n";
  System pair = from_scene(text, {"run.dt=" + std::to_string(0.9 * st.scene.dt_crit)});
  EXPECT_TRUE(run_guarded(pair, 3000)) << "0.9 x the pair limit: the collective mode grows";
  const Scene sc = parse_scene(text, "case", {});
  System s0;
  build_system(sc, s0);
  const SceneStability dense = scene_stability(sc, s0);
  EXPECT_EQ(dense.scene.mode, "tangential, collective");
  EXPECT_LT(dense.scene.dt_crit, 0.8 * st.scene.dt_crit);
  System s = from_scene(text, {"run.dt=" + std::to_string(0.9 * dense.scene.dt_crit)});
  auto b = make_backend("scalar", 1);
  double ke_max = 0;
  for (int chunk = 0; chunk < 30; ++chunk) {
    ASSERT_FALSE(run_guarded(s, 100)) << "chunk " << chunk;
    ke_max = std::max(ke_max, b->observe(s).kinetic_energy);
  }
  EXPECT_LT(b->observe(s).kinetic_energy, 0.05 * ke_max) << "the motion dies out";
}

// Two coincident centres: the geometry picks n = (1, 0) so forces stay finite (the disks
// are pushed apart along x), but the overlap guard refuses the state at once.
TEST(Extreme, CoincidentCentres) {
  test::Setup st;
  System s;
  test::make_system(s, {{3, 10.0, 10.0, 0, 0, 0, 1.0}, {8, 10.0, 10.0, 0, 0, 0, kSmall}}, st);
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  const auto f = check_guards(s, GuardLimits{});
  ASSERT_TRUE(f);
  EXPECT_EQ(f->kind, "overlap");
  EXPECT_EQ(f->id, 3);
  EXPECT_NE(f->message.find("id 3 and 8"), std::string::npos) << f->message;
  for (int k = 0; k < 200; ++k) b->step(s);
  EXPECT_TRUE(std::isfinite(s.p.x[0]) && std::isfinite(s.p.x[1]));
  EXPECT_GT(std::fabs(s.p.x[0] - s.p.x[1]), 0.5) << "pushed apart along x";
  EXPECT_EQ(s.p.y[0], 10.0);
}

// N = 0 and N = 1: nothing to do, and a lone disk bounces off a wall as the closed form says.
TEST(Extreme, NoParticlesAndOneParticle) {
  System none = from_scene("[particles]\ncount = 0\n");
  EXPECT_FALSE(run_guarded(none, 100));
  EXPECT_EQ(make_backend("scalar", 1)->observe(none).kinetic_energy, 0.0);
  const SceneStability st0 =
      analyse_stability(ContactParams{}, distinct_diameters(none), 1.0, IntegratorKind::Adams, 3);
  EXPECT_TRUE(st0.pairs.empty());
  EXPECT_FALSE(dt_refusal(Scene{}, st0));
  System rest = from_scene("[particles]\ncount = 1\n");
  const double x0 = rest.p.x[0], y0 = rest.p.y[0];
  EXPECT_FALSE(run_guarded(rest, 100));
  EXPECT_EQ(rest.p.x[0], x0);
  EXPECT_EQ(rest.p.y[0], y0);
  const CollisionResult r = head_on(ContactParams{}, kAdams3, 0.022, 1.0, 0.0, 0.5);
  EXPECT_NEAR(r.restitution / closed_e(ContactParams{}, 1.0, 0.0), 1.0, 0.02);
}

// A start at phi = 0.95 on a lattice: overlaps of about 40% of a radius. The stored
// elastic energy drives the disks apart; the run stays finite, the guards stay quiet and
// the motion dies out (kinetic energy; the potential energy is no judge under the literal
// slip rule, whose u^t keeps growing while a contact slides). A tight overlap guard
// refuses the start instead.
TEST(Extreme, DenseStartAtPhi095) {
  const std::string text = "[particles]\ncount = 400\nphi = 0.95\nplacement = \"lattice\"\n";
  System s = from_scene(text);
  auto b = make_backend("scalar", 1);
  EXPECT_GT(b->observe(s).potential_energy, 0.1) << "the lattice start stores elastic energy";
  double ke_max = 0;
  for (int chunk = 0; chunk < 30; ++chunk) {
    ASSERT_FALSE(run_guarded(s, 100)) << "chunk " << chunk;
    ke_max = std::max(ke_max, b->observe(s).kinetic_energy);
  }
  EXPECT_GT(ke_max, 0.0);
  EXPECT_LT(b->observe(s).kinetic_energy, 0.05 * ke_max);
  System t = from_scene(text);
  GuardLimits tight;
  tight.max_overlap_fraction = 0.2;
  const auto f = run_guarded(t, 10, tight);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->kind, "overlap");
  EXPECT_EQ(f->step, 0u);
}

// Wall tunnelling: the check's speed at which a head-on disk's centre reaches the wall.
// Just below it the centre stays inside; just above it the centre crosses (the linear law
// still returns the disk, with the same restitution): the guard at --max-overlap 1 stops that.
// Pairs: the speed at which the centres would meet; the default guard (1.9) stops a pair first.
TEST(Extreme, SpeedsNearTheTunnellingLimit) {
  const ContactParams law;
  const SceneStability st = analyse_stability(law, {kSmall, 1.0}, 1.0, IntegratorKind::Adams, 3);
  const PairPhysics* wall = nullptr;
  const PairPhysics* pair = nullptr;
  for (const auto& p : st.pairs) {
    if (p.di == 1.0 && p.dj == 0.0) wall = &p;
    if (p.di == kSmall && p.dj == kSmall) pair = &p;
  }
  ASSERT_TRUE(wall && pair);
  const double dt = 0.022;
  const auto below = head_on(law, kAdams3, dt, 1.0, 0.0, 0.5, "scalar", 0.97 * wall->tunnel_speed);
  const auto above = head_on(law, kAdams3, dt, 1.0, 0.0, 0.5, "scalar", 1.03 * wall->tunnel_speed);
  EXPECT_GT(below.max_overlap, 0.9 * 0.5);
  EXPECT_LT(below.max_overlap, 0.5);
  EXPECT_GT(above.max_overlap, 0.5);
  EXPECT_NEAR(above.restitution / closed_e(law, 1.0, 0.0), 1.0, 0.02);
  const auto p_below = head_on(law, kAdams3, dt, kSmall, kSmall, 0.5, "scalar", 0.9 * pair->tunnel_speed);
  EXPECT_TRUE(p_below.ended);
  EXPECT_LT(p_below.max_overlap, 1.9 * 0.5 * kSmall);
  EXPECT_NEAR(p_below.restitution / closed_e(law, kSmall, kSmall), 1.0, 0.03);
}

// Walls compressed below a diameter: refused by the box guard.
TEST(Extreme, WallsCompressedBelowADiameter) {
  test::Setup st;
  st.width = 0.9;
  System s;
  test::make_system(s, {{0, 0.45, 0.45, 0, 0, 0, 1.0}}, st);
  const auto f = check_guards(s, GuardLimits{});
  ASSERT_TRUE(f);
  EXPECT_EQ(f->kind, "box");
  EXPECT_NE(f->message.find("below a diameter"), std::string::npos) << f->message;
}

// A box far wider than memory allows a cell grid for ((1e12 / 1.3)^2 cells): the grid is
// capped at 4 n + 64 cells by widening them, and a collision in it is the usual one.
TEST(Extreme, BoxWiderThanMemoryAllowsACellGrid) {
  test::Setup st;
  st.width = 1e12;
  System s;
  test::make_system(s, {{0, 4.0, 5.0, 0.5, 0, 0, 1.0}, {1, 6.0, 5.0, -0.5, 0, 0, 1.0}, {2, 9.0, 9.0, 0, 0, 0, 1.0}},
                    st);
  auto b = make_backend("scalar", 1);
  for (int k = 0; k < 400; ++k) b->step(s);
  EXPECT_LE(s.grid.num_cells(), CellGrid::kMaxCellsPerParticle * 3 + 64);
  EXPECT_FALSE(check_guards(s, GuardLimits{}));
  const std::size_t a = test::slot_of(s, 0), c = test::slot_of(s, 1);
  EXPECT_NEAR((s.p.vx[c] - s.p.vx[a]) / 1.0, closed_e(st.law, 1.0, 1.0), 0.02 * closed_e(st.law, 1.0, 1.0));
}

// The other guards: non-finite (particle and quantity named), displacement per step,
// history capacity.
TEST(Guards, NonFiniteStepAndHistory) {
  System s = from_scene("[particles]\ncount = 50\nphi = 0.5\nspeed = 1.0\n");
  auto b = make_backend("scalar", 1);
  for (int k = 0; k < 50; ++k) b->step(s);
  EXPECT_FALSE(check_guards(s, GuardLimits{}));
  {
    System t = s;
    t.p.vx[test::slot_of(t, 7)] = std::numeric_limits<double>::quiet_NaN();
    const auto f = check_guards(t, GuardLimits{});
    ASSERT_TRUE(f);
    EXPECT_EQ(f->kind, "non-finite");
    EXPECT_EQ(f->id, 7);
    EXPECT_EQ(f->quantity, "vx");
  }
  {
    System t = s;
    t.p.vy[test::slot_of(t, 11)] = 100.0;
    const auto f = check_guards(t, GuardLimits{});
    ASSERT_TRUE(f);
    EXPECT_EQ(f->kind, "step");
    EXPECT_EQ(f->id, 11);
  }
  {
    GuardLimits tiny;
    tiny.max_history_bytes = 64;
    const auto f = check_guards(s, tiny);
    ASSERT_TRUE(f);
    EXPECT_EQ(f->kind, "history");
  }
  GuardLimits off;
  off.enabled = false;
  System t = s;
  t.p.x[0] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(check_guards(t, off));
}

// critical_dt answers for every value a scene may hold: stiffness over mass from 1e-12 to
// beyond the largest double (a kn of 1e308 over a small disk's mass is +inf), with and
// without damping, for every integrator; each answer is a number >= 0 or +inf (no limit),
// found quickly. (A stiffness over mass of +inf once made the scan multiply dt = 0 forever.)
TEST(StabilityAnalysis, CriticalDtTerminatesOverTheWholeAcceptedRange) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Method> methods{{IntegratorKind::Verlet, 1}};
  for (int m = 1; m <= 5; ++m) methods.push_back({IntegratorKind::Adams, m});
  for (const Method& me : methods)
    for (double k : {0.0, 1e-12, 1e-6, 1.0, 1e8, 1e100, 1e300, 1e308 / 0.1, inf})
      for (double c : {0.0, 0.35, 1e6})
        for (bool spring : {false, true}) {
          const auto t0 = std::chrono::steady_clock::now();
          const double dc = critical_dt(me, {k, c, spring});
          const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          EXPECT_FALSE(std::isnan(dc)) << me.name() << " k/m " << k << " c/m " << c;
          EXPECT_GE(dc, 0.0) << me.name() << " k/m " << k << " c/m " << c;
          EXPECT_LT(took, 2.0) << me.name() << " k/m " << k << " c/m " << c;
        }
  // The ends that have a plain answer: no motion, no limit; infinitely stiff, no stable step.
  EXPECT_EQ(critical_dt(methods[0], {0.0, 0.0, false}), inf);
  EXPECT_EQ(critical_dt(methods[0], {inf, 0.0, false}), 0.0);
  // Undamped Verlet keeps its closed form 2 / omega_0 far from k/m = 1.
  for (double k : {1e-6, 1e-2, 1e8, 1e12})
    EXPECT_NEAR(critical_dt(methods[0], {k, 0.0, false}) * std::sqrt(k), 2.0, 1e-6) << "k/m " << k;
}

TEST(StabilityAnalysis, OverdampedModesHaveTheirDashpotLimit) {
  // A heavily overdamped contact (eta = 1e6) is limited by its dashpot, not its spring: for
  // Verlet the half-kicked velocity is multiplied by 1 - (c/m) dt each step, so the limit
  // tends to 2 m / c as c/m outgrows omega_0 (the scan used to start at 1e-4 / omega_0,
  // already unstable there, and answered "no stable step").
  const Method verlet{IntegratorKind::Verlet, 1};
  for (double k : {1e-6, 1.0, 1e4})
    for (double c : {1e5, 1e6, 1e9}) {
      if (k > 1e-6 * c * c) continue;
      EXPECT_NEAR(critical_dt(verlet, {k, c, false}) * c, 2.0, 1e-4) << "k/m " << k << " c/m " << c;
    }
  // Every method, from underdamped to overdamped: a positive step, on the scale of the
  // mode's fastest rate, stable below it and not above.
  std::vector<Method> methods{verlet};
  for (int m = 1; m <= 5; ++m) methods.push_back({IntegratorKind::Adams, m});
  for (const Method& me : methods)
    for (double zeta : {0.01, 0.5, 1.0, 3.0, 1e2, 1e4, 1e6})
      for (bool spring : {false, true}) {
        const ModeModel mode{1.0, 2.0 * zeta, spring};
        const double dc = critical_dt(me, mode), rate = std::max(1.0, 2.0 * zeta);
        EXPECT_GT(dc * rate, 1e-3) << me.name() << " zeta " << zeta << (spring ? " tangential" : "");
        EXPECT_LT(dc * rate, 10.0) << me.name() << " zeta " << zeta << (spring ? " tangential" : "");
        EXPECT_TRUE(mode_stable(me, 0.999 * dc, mode)) << me.name() << " zeta " << zeta;
        EXPECT_FALSE(mode_stable(me, 1.001 * dc, mode)) << me.name() << " zeta " << zeta;
      }
}

// The oscillation guard follows the particles when the storage is permuted inside its
// window (a list build reorders by cell): disk 2's vx and disk 1's vy flip sign at every step
// without decaying, disk 0's vx flips but decays by 2 % a step. Both runs stop at the same
// step and name disk 1's vy, and two components flip.
TEST(Guards, OscillationWatchFollowsAPermutedStorage) {
  auto run = [](bool permute) {
    System s;
    test::make_system(s, {{0, 2, 2, 0, 0, 0, 1}, {1, 5, 5, 0, 0, 0, 1}, {2, 8, 8, 0, 0, 0, 1}}, {.width = 10.0});
    OscillationWatch w;
    for (std::uint64_t k = 1; k < kOscillationWindow; ++k) {
      if (permute && k == 20) s.p.permute({2, 0, 1});
      if (permute && k == 33) s.p.permute({1, 2, 0});
      s.step = 3 * kOscillationEvery + k;
      const double sign = k % 2 ? 1.0 : -1.0;
      for (std::size_t i = 0; i < s.p.n; ++i) {
        const std::uint32_t id = s.p.id[i];
        s.p.vx[i] = id == 2 ? 0.1 * sign : id == 0 ? 0.3 * sign * std::pow(0.98, static_cast<double>(k)) : 0.0;
        s.p.vy[i] = id == 1 ? 0.2 * sign : 0.0;
      }
      if (auto f = w.observe(s)) return *f;
    }
    return GuardFailure{};
  };
  const GuardFailure plain = run(false), permuted = run(true);
  EXPECT_EQ(plain.kind, "oscillation");
  EXPECT_EQ(plain.step, 3 * kOscillationEvery + kOscillationSteps + 1);
  EXPECT_EQ(plain.id, 1);
  EXPECT_EQ(plain.quantity, "vy");
  EXPECT_NE(plain.message.find(": 2 velocity components"), std::string::npos) << plain.message;
  EXPECT_EQ(permuted.step, plain.step);
  EXPECT_EQ(permuted.id, plain.id);
  EXPECT_EQ(permuted.quantity, plain.quantity);
  EXPECT_EQ(permuted.message, plain.message);
}
