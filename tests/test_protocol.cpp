// The paper's protocol (driver/protocol/protocol.hpp): the affine jump, forks against separate runs,
// wall against virial pressure, the biaxial moduli of a triangular crystal, phi_c.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>

#include "backends/backend.hpp"
#include "bin_util.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

struct Ran {
  System sys;
  ProtocolResult res;
};

Ran run_scene(const std::string& toml, const std::vector<std::string>& overrides = {},
              const std::string& backend = "scalar", int threads = 1, const std::string& dir = ".") {
  const Scene sc = parse_scene(toml, "test.toml", overrides, dir);
  Ran r;
  build_system(sc, r.sys);
  auto b = test::test_backend(backend, threads);
  TimeSeries ts;
  r.res = run_protocol(sc, r.sys, *b, ts, sc.sample_interval(), false);
  return r;
}

// A small frictional compaction: 300 disks, a fast rate, short relaxations; the target
// (and the kind) come as overrides.
const char* kSmall = R"(
[particles]
count = 300
seed = 5
[protocol]
kind = "compact"
strain_rate = 1e-2
max_relax_steps = 3000
)";

TEST(Protocol, AffineJumpScalesWallsAndCentresKeepsVelocitiesAndHistory) {
  System s;
  test::make_system(s, {{0, 3.0, 4.0, 0.1, -0.2, 0.3, 1.0}, {1, 3.9, 4.0, 0, 0, 0, 1.0}}, {.width = 10.0});
  auto b = make_backend("scalar", 1);
  for (int k = 0; k < 5; ++k) b->step(s);
  const System before = s;
  ASSERT_FALSE(s.integ.needs_start);
  affine_jump(s, 0.9, 0.8);
  EXPECT_DOUBLE_EQ(s.box.xlo, 5.0 - 5.0 * 0.9);
  EXPECT_DOUBLE_EQ(s.box.xhi, 5.0 + 5.0 * 0.9);
  EXPECT_DOUBLE_EQ(s.box.ylo, 5.0 - 5.0 * 0.8);
  for (std::size_t i = 0; i < s.p.n; ++i) {
    EXPECT_DOUBLE_EQ(s.p.x[i], 5.0 + (before.p.x[i] - 5.0) * 0.9);
    EXPECT_DOUBLE_EQ(s.p.y[i], 5.0 + (before.p.y[i] - 5.0) * 0.8);
    EXPECT_EQ(s.p.vx[i], before.p.vx[i]);
    EXPECT_EQ(s.p.omega[i], before.p.omega[i]);
  }
  EXPECT_EQ(s.nl.ut, before.nl.ut);
  EXPECT_TRUE(s.integ.needs_start);  // the Adams history restarts
  EXPECT_EQ(s.integ.count, 0);
}

// Through many jumps the neighbour list stays complete: after every step, every pair that
// overlaps (brute force) has its force in the list; rebuilds come from the displacement
// criterion alone.
TEST(Protocol, NeighbourListStaysCompleteThroughJumps) {
  Scene sc = parse_scene(kSmall, "t.toml", {"protocol.phi_target=0.8"});
  System s;
  build_system(sc, s);
  auto b = make_backend("scalar", 1);
  std::size_t checked = 0;
  for (int jump = 0; jump < 120; ++jump) {
    for (int k = 0; k < 7; ++k) b->step(s);
    const double f = (s.box.width() - 0.05) / s.box.width();
    affine_jump(s, f, f);
    b->step(s);
    std::set<std::pair<std::uint32_t, std::uint32_t>> listed;
    for (std::size_t k = 0; k < s.nl.size(); ++k) listed.insert(std::minmax(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]));
    for (std::size_t i = 0; i < s.p.n; ++i)
      for (std::size_t j = i + 1; j < s.p.n; ++j) {
        const double dx = s.p.x[i] - s.p.x[j], dy = s.p.y[i] - s.p.y[j];
        const double rs = 0.5 * (s.p.diameter[i] + s.p.diameter[j]);
        if (dx * dx + dy * dy < rs * rs) {
          ++checked;
          ASSERT_TRUE(listed.count(std::minmax(s.p.id[i], s.p.id[j]))) << "jump " << jump;
        }
      }
  }
  EXPECT_GT(checked, 1000u);  // the packing is dense enough that the check means something
}

// docs/model.md, choice 9: a fork of the one compaction path, relaxed, has the same bits as a
// separate run stopped at that target; on every backend and thread count.
TEST(Protocol, ForkEqualsSeparateRunStoppedAtTheTarget) {
  const Ran c = run_scene(kSmall, {"protocol.kind=\"pressure_curve\"", "protocol.phi_targets=[0.72, 0.78]"});
  ASSERT_EQ(c.res.curve.size(), 2u);
  const Ran sep = run_scene(kSmall, {"protocol.phi_target=0.72"});
  EXPECT_EQ(hash_hex(c.res.curve[0].r.hash), hash_hex(state_hash(sep.sys)));
  EXPECT_EQ(sep.res.final.m.phi, c.res.curve[0].r.m.phi);
  EXPECT_EQ(sep.res.final.m.pressure_wall, c.res.curve[0].r.m.pressure_wall);
  EXPECT_EQ(sep.res.final.relax.steps, c.res.curve[0].r.relax.steps);
  const Ran sep2 = run_scene(kSmall, {"protocol.phi_target=0.78"});
  EXPECT_EQ(hash_hex(c.res.curve[1].r.hash), hash_hex(state_hash(sep2.sys)));
  EXPECT_EQ(hash_hex(state_hash(c.sys)), hash_hex(state_hash(sep2.sys)));  // the run ends on the last fork
  EXPECT_NE(hash_hex(c.res.curve[0].r.hash), hash_hex(c.res.curve[1].r.hash));
  // forking did not disturb the path: the compaction samples agree up to the first target
  ASSERT_LE(sep.res.compaction.size(), c.res.compaction.size());
  for (std::size_t k = 0; k < sep.res.compaction.size(); ++k)
    EXPECT_EQ(sep.res.compaction[k].phi, c.res.compaction[k].phi) << k;
  // every backend gives the same bits
  for (const char* name : {"omp", "simd", "omp-simd"})
    for (int threads : {1, 2}) {
      Ran o;
      try {
        o = run_scene(kSmall, {"protocol.phi_target=0.78"}, name, threads);
      } catch (const std::invalid_argument&) {
        continue;  // not in this build or CPU, or one thread only
      }
      EXPECT_EQ(hash_hex(state_hash(o.sys)), hash_hex(state_hash(sep2.sys))) << name << " " << threads;
      EXPECT_EQ(o.res.final.m.z, sep2.res.final.m.z) << name;
    }
}

// docs/model.md, choice 7: the stop at a static pressure is the first stored jump whose relaxed
// fork reaches the target; the jump before it, relaxed, stays below (the bisection closes
// the bracket to one jump), and the run's state is that fork.
TEST(Protocol, PressureTargetStopsAtTheFirstJumpWhoseRelaxedPressureReachesIt) {
  const Ran r =
      run_scene(kSmall, {"protocol.pressure_target=0.01", "protocol.probe_every=4", "protocol.max_relax_steps=2000"});
  const double target = 0.01;
  ASSERT_TRUE(r.res.pressure_bracketed);
  ASSERT_GE(r.res.probes.size(), 2u);
  const Probe* chosen = nullptr;
  for (const auto& p : r.res.probes)
    if (p.r.hash == state_hash(r.sys)) chosen = &p;
  ASSERT_NE(chosen, nullptr) << "the run's state is not one of the relaxed probes";
  EXPECT_GE(chosen->r.pressure, target);
  EXPECT_EQ(r.res.final.pressure, chosen->r.pressure);
  bool below_next_to_it = false;
  for (const auto& p : r.res.probes) {
    if (p.jump < chosen->jump) {
      EXPECT_LT(p.r.pressure, target) << "jump " << p.jump;  // monotone here
    }
    if (p.jump + 1 == chosen->jump) below_next_to_it = p.r.pressure < target;
  }
  EXPECT_TRUE(below_next_to_it);
  std::printf("[pressure stop] %zu probes, stop at jump %llu: p %.4e (target %.2e)\n", r.res.probes.size(),
              static_cast<unsigned long long>(chosen->jump), chosen->r.pressure, target);
}

// The probe search (the next probe where the dynamic pressure says the target is, then
// interpolation inside the bracket) stops at the jump that probing every jump finds, with
// fewer probes than that scan and no more than probing every 8 jumps with bisection would
// take (2 + log2 8).
TEST(Protocol, PressureProbeSearchFindsTheJumpThatProbingEveryJumpFinds) {
  const std::vector<std::string> base{"protocol.pressure_target=0.01", "protocol.max_relax_steps=2000"};
  auto with = [&](const char* every) {
    auto o = base;
    o.push_back(std::string("protocol.probe_every=") + every);
    return run_scene(kSmall, o);
  };
  const Ran scan = with("1"), search = with("8");
  ASSERT_TRUE(scan.res.pressure_bracketed);
  ASSERT_TRUE(search.res.pressure_bracketed);
  EXPECT_EQ(hash_hex(state_hash(scan.sys)), hash_hex(state_hash(search.sys)));
  EXPECT_EQ(scan.res.final.pressure, search.res.final.pressure);
  EXPECT_LE(search.res.probes.size(), 5u);
  std::printf("[probe search] every jump: %zu probes; search (probe_every 8): %zu probes\n", scan.res.probes.size(),
              search.res.probes.size());
}

// At a slow rate the dynamic pressure is close to the static one, so the first probe is
// above the target already: the search looks back 1, 3, 7, ... jumps for one below and
// closes the bracket to one jump, without probing the oldest stored state.
TEST(Protocol, PressureProbeSearchLooksBackWhenTheFirstProbeIsAbove) {
  const Ran r = run_scene(
      kSmall, {"protocol.pressure_target=0.01", "protocol.strain_rate=3.56e-4", "protocol.max_relax_steps=3000"});
  ASSERT_TRUE(r.res.pressure_bracketed);
  ASSERT_GE(r.res.probes.size(), 2u);
  const Probe& first = r.res.probes.front();
  EXPECT_GE(first.r.pressure, 0.01) << "the first probe is below: this scene does not test the look-back";
  const Probe* chosen = nullptr;
  for (const auto& p : r.res.probes)
    if (p.r.hash == state_hash(r.sys)) chosen = &p;
  ASSERT_NE(chosen, nullptr);
  EXPECT_GE(chosen->r.pressure, 0.01);
  bool below_next_to_it = false;
  for (const auto& p : r.res.probes) {
    EXPECT_LE(p.jump, first.jump);  // nothing probed after the compaction stopped
    EXPECT_GT(p.jump + 16, first.jump) << "probed far back: " << p.jump;
    if (p.jump + 1 == chosen->jump) below_next_to_it = p.r.pressure < 0.01;
  }
  EXPECT_TRUE(below_next_to_it);
  std::printf("[look-back] %zu probes, first at jump %llu, stop at jump %llu\n", r.res.probes.size(),
              static_cast<unsigned long long>(first.jump), static_cast<unsigned long long>(chosen->jump));
}

// docs/model.md, choice 6: on a relaxed packing the mean wall pressure and the interior virial
// pressure agree. 1000 frictional disks compacted at 1e-2 to phi 0.86 (p about 0.023).
// Measured: the virial is 1.9% higher (3.9% on the default job's packing; LAMMPS on the
// same scene, docs/model.md: a few percent); asked: within 8%.
TEST(Protocol, WallPressureEqualsInteriorVirialOnARelaxedPacking) {
  const Ran r = run_scene(R"(
[particles]
count = 1000
seed = 2
[protocol]
kind = "compact"
strain_rate = 1e-2
phi_target = 0.86
max_relax_steps = 20000
)");
  const Measurement& m = r.res.final.m;
  std::printf("[wall vs virial] phi %.4f p_wall %.5e p_virial %.5e (walls %.4e %.4e %.4e %.4e) KE %.2e\n", m.phi,
              m.pressure_wall, m.pressure_virial, m.wall_pressure[0], m.wall_pressure[1], m.wall_pressure[2],
              m.wall_pressure[3], m.kinetic_energy);
  ASSERT_GT(m.pressure_wall, 1e-3);  // jammed
  EXPECT_NEAR(m.pressure_virial / m.pressure_wall, 1.0, 0.08);
  // the shear stress of an isotropically compressed packing is small
  EXPECT_LT(std::fabs(m.sigma_xy) / m.pressure_virial, 0.1);
}

// A triangular crystal of equal frictionless disks, spacing a = 1 - delta0 (every bond
// compressed by delta0), in a rectangular box whose walls touch alternate rows. The 2D
// lattice of springs k_n has lambda = mu = sqrt(3) k_n / 4: nu = 1/3 and
// E = 2 k_n / sqrt(3) = 1.1547 at small pressure, whatever a. The walls touch alternate
// rows, so the layers at the walls are softer than the bulk and take more than their share
// of the box strain: with the box strain (strain_measure = "box") this crystal gives
// E = 1.062, nu = 0.289. With the strain fitted to the interior disks ("interior", e_yy =
// 0.933 of the box strain and a small e_xx) and the interior virial stress, measured:
// E = 1.120 (3% low), nu = 0.340; asked: E within 5%, nu within 0.03 of 1/3.
TEST(Protocol, BiaxialModuliOfATriangularCrystal) {
  const int nx = 20, ny = 24;
  const double delta0 = 0.004, a = 1.0 - delta0, h = a * std::sqrt(3.0) / 2.0;
  const test::TempDir d("crystal");
  std::ofstream csv(d.path() / "crystal.csv");
  csv << "id,x,y,vx,vy,omega,diameter\n";
  csv.precision(17);
  int id = 0;
  const double x0 = 0.5 * a, y0 = 0.5 * a;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      csv << id++ << "," << x0 + a * (i + 0.5 * (j % 2)) << "," << y0 + h * j << ",0,0,0,1\n";
  csv.close();
  const double width = x0 + a * (nx - 0.5) + 0.5 * a, height = y0 + h * (ny - 1) + 0.5 * a;
  char toml[1024];
  std::snprintf(toml, sizeof toml, R"(
[box]
width = %.17g
height = %.17g
[particles]
file = "crystal.csv"
allow_overlap = true
[contact]
mu = 0.0
[protocol]
kind = "relax"
max_relax_steps = 200000
[biaxial]
enabled = true
strain = 0.002
increments = 4
strain_measure = "interior"
)",
                width, height);
  const Ran r = run_scene(toml, {}, "scalar", 1, d.path().string());
  ASSERT_EQ(r.res.biaxial.size(), 5u);
  for (const auto& bp : r.res.biaxial) {
    std::printf("[crystal] interior eps_xx %.3e eps_yy %.3e\n", bp.eps_xx_interior, bp.eps_yy_interior);
    std::printf("[crystal] eps_yy %.5f sigma_xx %.6e sigma_yy %.6e KE %.1e static %d steps %llu psi6 %.6f\n", bp.eps_yy,
                bp.sigma_xx, bp.sigma_yy, bp.r.m.kinetic_energy, bp.r.relax.reached ? 1 : 0,
                static_cast<unsigned long long>(bp.r.relax.steps), bp.r.m.psi6);
    std::printf("[crystal] network force imbalance %.2e, torque %.2e, KE %.2e, rattlers' KE %.2e, drift %.2e\n",
                bp.r.relax.force_imbalance, bp.r.relax.torque_imbalance, bp.r.relax.ke_network, bp.r.relax.ke_rattlers,
                bp.r.relax.pressure_drift);
    EXPECT_TRUE(bp.r.relax.reached);  // a crystal has no rattlers: it comes to rest
    EXPECT_LT(bp.r.relax.force_imbalance, 1e-6);
    EXPECT_EQ(bp.r.relax.ke_rattlers, 0.0);
    EXPECT_TRUE(bp.r.relax.literal_static);  // no rattlers: the paper's criterion is met too
    EXPECT_NEAR(bp.r.m.psi6, 1.0, 1e-3);
  }
  std::printf("[crystal] E %.5f (lattice %.5f), nu %.5f (lattice 0.33333)\n", r.res.E, 2.0 / std::sqrt(3.0), r.res.nu);
  EXPECT_NEAR(r.res.nu, 1.0 / 3.0, 0.03);
  EXPECT_NEAR(r.res.E / (2.0 / std::sqrt(3.0)), 1.0, 0.05);
}

TEST(Protocol, PhiCEstimatesOnAKnownCurve) {
  // p = 0.5 (phi - 0.84) above 0.84, 0 below: the fit and the threshold recover it.
  std::vector<double> phi, p;
  for (int k = 0; k <= 10; ++k) {
    phi.push_back(0.80 + 0.01 * k);
    p.push_back(std::max(0.0, 0.5 * (phi.back() - 0.84)));
  }
  const PhiC c = estimate_phi_c(phi, p, 1e-4, 0.05);
  EXPECT_NEAR(c.fit, 0.84, 1e-12);
  EXPECT_NEAR(c.fit_error, 0.0, 1e-9);
  EXPECT_EQ(c.fit_points, 6u);
  EXPECT_NEAR(c.slope, 0.5, 1e-12);
  // the first sample above 1e-4 is phi = 0.85 (p = 0.005), the last below 0.84 (p = 0):
  // linear interpolation gives 0.84 + 0.01 * 1e-4 / 5e-3
  EXPECT_NEAR(c.threshold, 0.84 + 0.01 * 1e-4 / 5e-3, 1e-12);
  EXPECT_NEAR(c.threshold_error, 0.005, 1e-12);
}

// Several samples: mean and sample standard deviation of the finite per-sample estimates.
TEST(Protocol, PhiCPooledOverSamplesIsMeanAndSpread) {
  std::vector<PhiC> per(3);
  per[0].fit = 0.83;
  per[1].fit = 0.84;
  per[2].fit = 0.85;
  per[0].threshold = 0.835;
  per[2].threshold = 0.845;  // sample 1 has no threshold crossing (NaN): left out
  for (auto& q : per) q.fit_points = 4;
  const PhiC c = pool_phi_c(per);
  EXPECT_NEAR(c.fit, 0.84, 1e-14);
  EXPECT_NEAR(c.fit_error, 0.01, 1e-14);
  EXPECT_NEAR(c.threshold, 0.84, 1e-14);
  EXPECT_NEAR(c.threshold_error, std::sqrt(2 * 0.005 * 0.005), 1e-14);
  EXPECT_EQ(c.fit_points, 12u);
  EXPECT_EQ(pool_phi_c({per[1]}).fit, 0.84);  // one sample: its own estimate and errors
}

}  // namespace
