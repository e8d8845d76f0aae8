// Static packings (docs/scenes.md, [protocol] "Relaxation"; docs/stability.md): the
// stability limit that holds for the packings the protocol makes, the network criterion
// of a static state, the paper's literal criterion beside it, and the oscillation guard.
// One packing made by the engine's own compaction (300 of the paper's disks, the default
// job's law, rate and dt) serves every test. Its target, p = 0.06, is above the default
// job's 0.025 so that the small box (where walls lower the coordination) still gives a
// load-bearing z above 4, as the default job's 1000 disks do at 0.025.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include "backends/backend.hpp"
#include "driver/scene/check.hpp"
#include "driver/protocol/protocol.hpp"
#include "test_util.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/measure.hpp"
#include "kernels/stability.hpp"
#include "kernels/state_hash.hpp"
#include "tests/bin_util.hpp"

using namespace jamdem;
namespace fs = std::filesystem;

namespace {

// The default job's physics with 300 disks, a denser target and no biaxial test.
const char* kCompaction = R"(
[particles]
count = 300
phi = 0.5
diameters = [1.0, 0.7142857142857143]
fractions = [0.5, 0.5]
seed = 11
[contact]
mu = 0.4
[run]
dt = 0.022
[protocol]
kind = "compact"
strain_rate = 1.42e-3
pressure_target = 0.06
)";

struct Packing {
  System sys;
  ProtocolResult res;
  Scene scene;
};

Packing run(const std::vector<std::string>& overrides, const std::string& backend = "scalar", int threads = 1) {
  Packing p;
  p.scene = parse_scene(kCompaction, "compaction.toml", overrides);
  build_system(p.scene, p.sys);
  auto b = test::test_backend(backend, threads);
  TimeSeries ts;
  p.res = run_protocol(p.scene, p.sys, *b, ts, p.scene.sample_interval(), false);
  return p;
}

const Packing& packing() {
  static const Packing p = run({});
  return p;
}

// The packing as a particle CSV with the walls moved to 0, and a relax scene reading it.
std::string write_packing(const test::TempDir& d, const System& s, const std::string& extra = "") {
  std::ofstream csv(d.path() / "packing.csv");
  csv.precision(17);
  csv << "id,x,y,vx,vy,omega,diameter\n";
  for (std::size_t i = 0; i < s.p.n; ++i)
    csv << s.p.id[i] << "," << s.p.x[i] - s.box.xlo << "," << s.p.y[i] - s.box.ylo << "," << s.p.vx[i] << ","
        << s.p.vy[i] << "," << s.p.omega[i] << "," << s.p.diameter[i] << "\n";
  csv.close();
  char toml[512];
  std::snprintf(toml, sizeof toml,
                "[box]\nwidth = %.17g\nheight = %.17g\n[particles]\nfile = \"packing.csv\"\nallow_overlap = true\n"
                "[contact]\nmu = 0.4\n[protocol]\nkind = \"relax\"\n%s",
                s.box.width(), s.box.height(), extra.c_str());
  return d.file("packing.toml", toml);
}

// The limit of one method on the packing's own contacts and contact types.
double own_limit(const System& packed, const Scene& sc, IntegratorKind kind, int order) {
  System s = packed;
  make_backend("scalar", 1)->rebuild(s);
  const NetworkStiffness net = network_stiffness(s);
  return analyse_stability(sc.law, distinct_diameters(s), sc.density, kind, order, &net, true).scene.dt_crit;
}

}  // namespace

// The packing is what the test needs: jammed at the target, load-bearing z above 4, static.
TEST(Static, CompactionToTheTargetEndsInAStaticBalancedPacking) {
  const Packing& p = packing();
  ASSERT_TRUE(p.res.has_final);
  const Relaxed& f = p.res.final;
  std::printf(
      "[static] phi %.4f p %.4e z %.3f (%.3f without rattlers) steps %llu force %.2e torque %.2e KE_net %.2e "
      "KE_rattlers %.2e dt/limit %.3f\n",
      f.m.phi, f.pressure, f.m.z, f.m.z_no_rattlers, static_cast<unsigned long long>(f.relax.steps),
      f.relax.force_imbalance, f.relax.torque_imbalance, f.relax.ke_network, f.relax.ke_rattlers, f.dt_over_limit);
  EXPECT_GT(f.m.z_no_rattlers, 4.0);
  EXPECT_NEAR(f.pressure, 0.06, 0.01);
  // The probes that close the bracket end before the guard, static. The search's early
  // probes may be loose (unjammed: no load-bearing network, so no static pressure) or, in
  // this scene, the fork at jump 85 (phi 0.85, p 0.020): a corner of the packing creeps
  // there for more than 1.46e6 steps before it is static (docs/scenes.md, slow relaxation), so
  // that probe stops at the guard; it is counted as such.
  std::size_t unjammed = 0, guard = 0;
  const Probe* chosen = nullptr;
  for (const Probe& q : p.res.probes)
    if (q.r.hash == state_hash(p.sys)) chosen = &q;
  ASSERT_NE(chosen, nullptr);
  for (const Probe& q : p.res.probes) {
    const bool closes = q.jump + 1 >= chosen->jump && q.jump <= chosen->jump;
    if (closes) {
      EXPECT_TRUE(q.r.relax.reached) << "probe at jump " << q.jump;
      EXPECT_LT(q.r.relax.steps, p.scene.protocol.max_relax_steps);
    }
    if (!q.r.relax.reached && !q.r.relax.unjammed) {
      ++guard;
      EXPECT_LT(q.r.pressure, 0.5 * p.scene.protocol.pressure_target) << "probe at jump " << q.jump;
    }
    if (q.r.relax.unjammed) {
      ++unjammed;
      EXPECT_EQ(q.r.pressure, 0.0);
      EXPECT_LT(q.r.m.phi, 0.84) << "probe at jump " << q.jump;
      EXPECT_GE(q.r.relax.steps, 10000u);
    }
  }
  EXPECT_EQ(unjammed, p.res.unjammed);
  EXPECT_EQ(guard, p.res.relax_guard_hits);
  EXPECT_LE(guard, 1u);
  EXPECT_TRUE(f.relax.reached);
  EXPECT_LT(f.relax.force_imbalance, p.scene.protocol.force_tolerance);
  EXPECT_LT(f.relax.torque_imbalance, p.scene.protocol.force_tolerance);
  EXPECT_LT(f.relax.ke_network, p.scene.protocol.ke_threshold);
  EXPECT_LT(f.relax.pressure_drift, p.scene.protocol.drift_tolerance);
  // recomputed from the state: the same numbers
  const NetworkBalance nb = network_balance(p.sys, p.scene.measure);
  EXPECT_EQ(nb.force_imbalance, f.relax.force_imbalance);
  EXPECT_EQ(nb.ke_rattlers, f.relax.ke_rattlers);
  // the literal criterion is reported as what it is
  EXPECT_EQ(f.relax.literal_static, f.relax.kinetic_energy < p.scene.protocol.ke_threshold);
  EXPECT_EQ(p.res.relax_steps.size(), p.res.relaxations);
  // the stability of every measured packing is known and below 1 at the default dt
  EXPECT_GT(f.dt_crit, p.scene.dt);
  EXPECT_LT(p.res.dt_over_limit, 1.0);
  for (const Probe& q : p.res.probes) EXPECT_LE(q.r.dt_over_limit, p.res.dt_over_limit);
}

// The bound for any packing is at or below the limit of the real packing, for every
// method, and the default dt is below both; `jamdem check` on the packing accepts it.
TEST(Static, BoundIsSafeForThePackingTheProtocolMakes) {
  const Packing& p = packing();
  const NetworkStiffness bound = neighbourhood_bound(distinct_diameters(p.sys), p.scene.density);
  System s = p.sys;
  make_backend("scalar", 1)->rebuild(s);
  const NetworkStiffness own = network_stiffness(s);
  EXPECT_LE(own.lambda_n, bound.lambda_n);
  EXPECT_LE(own.lambda_t, bound.lambda_t);
  for (const auto& [kind, order] : std::vector<std::pair<IntegratorKind, int>>{{IntegratorKind::Verlet, 1},
                                                                               {IntegratorKind::Adams, 1},
                                                                               {IntegratorKind::Adams, 2},
                                                                               {IntegratorKind::Adams, 3}}) {
    const double b =
        analyse_stability(p.scene.law, distinct_diameters(s), p.scene.density, kind, order, &bound, true).scene.dt_crit;
    const double mine = own_limit(p.sys, p.scene, kind, order);
    EXPECT_LE(b, mine) << "order " << order;
  }
  // the default integrator: dt 0.022 below 0.7 of the bound
  Scene def = parse_scene("", "default", {});
  const double b1 =
      analyse_stability(def.law, distinct_diameters(s), def.density, def.integrator, def.adams_order, &bound, true)
          .scene.dt_crit;
  EXPECT_LT(def.dt, 0.7 * b1);
  EXPECT_LT(def.dt, own_limit(p.sys, p.scene, def.integrator, def.adams_order));
  // the command line on the packing written out
  const test::TempDir d("static_check");
  write_packing(d, p.sys);
  const auto r = test::run_bin(d, "check packing.toml --throughput 1e7");
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("stable"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("any packing of these disks"), std::string::npos) << r.out;
}

// The oscillation guard fires on the packing run at 1.1 x its own adams-3 limit (forced
// past the check) and stays silent at 0.7 x.
TEST(Static, OscillationGuardFiresPastTheLimitOnly) {
  const Packing& p = packing();
  const double lim = own_limit(p.sys, p.scene, IntegratorKind::Adams, 3);
  const test::TempDir d("static_osc");
  write_packing(d, p.sys, "max_relax_steps = 30000\n");
  auto at = [&](double f) {
    char dt[64];
    std::snprintf(dt, sizeof dt, "%.9g", f * lim);
    return test::run_bin(d, std::string("run packing.toml --force --quiet --set run.adams_order=3 --set run.dt=") + dt);
  };
  const auto past = at(1.1);
  EXPECT_EQ(past.rc, 3) << past.err;
  EXPECT_NE(past.err.find("period-2 oscillation"), std::string::npos) << past.err;
  EXPECT_NE(past.err.find("particle id"), std::string::npos) << past.err;
  const auto below = at(0.7);
  EXPECT_EQ(below.rc, 0) << below.err;
  EXPECT_EQ(below.err.find("oscillation"), std::string::npos) << below.err;
}

// Same bits on every backend, relaxation by relaxation.
TEST(Static, EveryBackendRelaxesToTheSameStaticPacking) {
  const Packing& ref = packing();
  for (const auto& [backend, threads] : std::vector<std::pair<std::string, int>>{{"simd", 1}, {"omp-simd", 2}}) {
    const Packing p = run({}, backend, threads);
    EXPECT_EQ(state_hash(p.sys), state_hash(ref.sys)) << backend;
    EXPECT_EQ(p.res.relax_steps, ref.res.relax_steps) << backend;
    EXPECT_EQ(p.res.relax_guard_hits, ref.res.relax_guard_hits) << backend;
  }
}

// rattlers = "zero": once the network is static the rattlers are stopped, and the paper's
// literal criterion holds; "keep" leaves their energy, reported apart.
TEST(Static, ZeroedRattlersMeetThePapersCriterion) {
  const Packing& p = packing();
  const test::TempDir d("static_zero");
  const std::string scene = write_packing(d, p.sys);
  auto ran = [&](const std::string& how) {
    const auto r = test::run_bin(d, "run packing.toml --json --quiet --set protocol.rattlers=" + how);
    EXPECT_EQ(r.rc, 0) << r.err;
    return r.out;
  };
  const std::string keep = ran("'\"keep\"'"), zero = ran("'\"zero\"'");
  const std::regex lit("\"static_literal\":(true|false)"), rat("\"kinetic_energy_rattlers\":([-+0-9.eE]+)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(zero, m, lit)) << zero;
  EXPECT_EQ(m[1], "true") << zero;
  ASSERT_TRUE(std::regex_search(zero, m, rat)) << zero;
  EXPECT_EQ(std::stod(m[1]), 0.0);
  ASSERT_TRUE(std::regex_search(keep, m, rat)) << keep;
  const double ke_r = std::stod(m[1]);
  ASSERT_TRUE(std::regex_search(keep, m, lit)) << keep;
  EXPECT_EQ(m[1] == "true", ke_r < 1e-14) << keep;  // with rattlers moving, literal static only if they are slow
}

// The default job itself (1000 disks, p = 0.025, biaxial test): every relaxation ends
// static before the guard, with the network balanced, every measured packing below its
// limit, and the same bits on the scalar reference, the SIMD lanes and two threads.
TEST(Static, DefaultJobRelaxationsEndStaticOnEveryBackend) {
  const test::TempDir d("static_default");
  std::string hash;
  for (const char* backend : {"scalar --threads 1", "simd --threads 1", "omp-simd --threads 2 --parallel-min 0"}) {
    const auto r = test::run_bin(d, std::string("run --quiet --json --out job.h5 --backend ") + backend);
    ASSERT_EQ(r.rc, 0) << r.err;
    auto num = [&](const std::string& key) {
      const std::regex re("\"" + key + "\":([-+0-9.eE]+|true|false|\"[0-9a-f]+\")");
      std::smatch m;
      EXPECT_TRUE(std::regex_search(r.out, m, re)) << key << " in " << r.out;
      return m.size() > 1 ? std::string(m[1]) : std::string();
    };
    EXPECT_EQ(num("relax_guard_hits"), "0") << backend;
    EXPECT_EQ(num("relax_unjammed"), "0") << backend;
    EXPECT_EQ(num("static"), "true") << backend;
    EXPECT_LT(std::stod(num("force_imbalance")), 1e-6) << backend;
    EXPECT_LT(std::stod(num("torque_imbalance")), 1e-6) << backend;
    EXPECT_LT(std::stod(num("kinetic_energy_network")), 1e-14) << backend;
    EXPECT_LT(std::stod(num("relax_steps_max")), 200000.0) << backend;
    EXPECT_LT(std::stod(num("dt_over_limit")), 1.0) << backend;
    EXPECT_EQ(num("relaxations"), "7") << backend;  // probes at jumps 161 (below) and 162, 5 biaxial increments
    if (hash.empty()) hash = num("state_hash");
    EXPECT_EQ(num("state_hash"), hash) << backend;
  }
}

// relaxation = "fire": the packing written out (its tangential springs u^t are not in the
// CSV, so it is out of balance and relaxes again) comes to rest in fewer steps than with
// plain dynamics, static by the same criterion, with the same bits on the scalar and the
// SIMD backend.
TEST(Static, FireRelaxesInFewerStepsWithTheSameBitsOnEveryBackend) {
  const Packing& p = packing();
  const test::TempDir d("static_fire");
  write_packing(d, p.sys);
  auto relax = [&](const std::string& how, const std::string& backend) {
    const auto r =
        test::run_bin(d, "run packing.toml --json --quiet --backend " + backend + " --set protocol.relaxation=" + how);
    EXPECT_EQ(r.rc, 0) << r.err;
    std::smatch m;
    std::map<std::string, std::string> v;
    for (const char* key : {"relax_steps", "static", "state_hash", "force_imbalance"}) {
      const std::regex re(std::string("\"") + key + "\":(\"[0-9a-f]+\"|[-+0-9.eE]+|true|false)");
      EXPECT_TRUE(std::regex_search(r.out, m, re)) << key << " in " << r.out;
      v[key] = m.size() > 1 ? std::string(m[1]) : "";
    }
    return v;
  };
  const auto plain = relax("'\"plain\"'", "scalar");
  const auto fire = relax("'\"fire\"'", "scalar");
  const auto fire_simd = relax("'\"fire\"'", "simd");
  EXPECT_EQ(plain.at("static"), "true");
  EXPECT_EQ(fire.at("static"), "true");
  EXPECT_LT(std::stod(fire.at("force_imbalance")), 1e-6);
  EXPECT_LT(std::stoull(fire.at("relax_steps")), std::stoull(plain.at("relax_steps")));
  EXPECT_EQ(fire.at("state_hash"), fire_simd.at("state_hash"));
  EXPECT_NE(fire.at("state_hash"), plain.at("state_hash"));
}
