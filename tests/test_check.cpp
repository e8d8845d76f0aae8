// The command line of the stability checks: `jamdem check`, the dt refusal of `jamdem run`, the guards
// and their aborted output, `jamdem accuracy` (docs/stability.md, docs/accuracy.md).
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "bin_util.hpp"
#include "driver/scene/check.hpp"
#include "driver/studies/accuracy_internal.hpp"

using namespace jamdem::test;

namespace {

void expect_has(const std::string& text, const std::vector<std::string>& parts) {
  for (const auto& p : parts) EXPECT_NE(text.find(p), std::string::npos) << "missing '" << p << "' in:\n" << text;
}

std::string hash_of(const std::string& out) {
  const auto k = out.find("\"state_hash\":\"");
  return k == std::string::npos ? "" : out.substr(k + 14, 16);
}

}  // namespace

TEST(Check, DefaultSceneReportsPhysicsAndLimits) {
  const TempDir d("check");
  const auto r = run_bin(d, "check '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml' --throughput 1e7");
  ASSERT_EQ(r.rc, 0) << r.err;
  expect_has(r.out, {"restitution", "contact time", "steps/contact", "1-1", "0.401", "0.7143-wall",
                     "any packing of these disks (bound", "reference packing", "verlet", "adams-1", "adams-5",
                     "<- this scene", "particle-steps", "2 s (stated; 1e+07 particle-steps/s)", "stable"});
  EXPECT_NE(r.out.find("tangential, collective   <- this scene"), std::string::npos) << r.out;
}

// check and run --json name the kernel variant; --kernel general forces the general one
// with the same state hash (docs/ARCHITECTURE.md, "Kernel variants").
// A protocol ignores run.steps: check projects its compaction and relaxations, measured with
// the backend `jamdem run` uses (auto), not run.steps with the scalar reference.
TEST(Check, ProjectsAProtocolsOwnStepsWithTheRunsBackend) {
  const TempDir d("check_protocol");
  const auto r = run_bin(d, "check");  // the default scene: a compaction with probes and a biaxial test
  ASSERT_EQ(r.rc, 0) << r.err;
  expect_has(r.out, {"projected   compact: compaction about", "of a dense packing of its disks"});
  EXPECT_EQ(r.out.find("backend scalar"), std::string::npos) << r.out;
  const auto k = r.out.find("relaxations about ");
  ASSERT_NE(k, std::string::npos);
  const double relax_steps = std::stod(r.out.substr(k + 18));
  EXPECT_GT(relax_steps, 1e5) << "7 relaxations of ~75,000 steps, not run.steps";
  const auto plain = run_bin(d, "check '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml'");
  ASSERT_EQ(plain.rc, 0) << plain.err;
  expect_has(plain.out, {"projected   20000 steps x 1000 particles"});
}

TEST(Check, ReportsTheKernelVariant) {
  const TempDir d("variant");
  const auto lean = run_bin(d, "check --throughput 1e7 --set contact.mu=0");
  ASSERT_EQ(lean.rc, 0) << lean.err;
  expect_has(lean.out, {"kernel variant frictionless-norotation"});
  const auto full = run_bin(d, "check --throughput 1e7 --set contact.mu=0 --set 'run.kernel=\"general\"'");
  ASSERT_EQ(full.rc, 0) << full.err;
  expect_has(full.out, {"kernel variant general"});
  const auto rl = run_bin(
      d, "run '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml' --set contact.mu=0 --set run.steps=2000 --json --quiet");
  const auto rg =
      run_bin(d, "run '" JAMDEM_SOURCE_DIR
                 "/driver/scenes/gas.toml' --set contact.mu=0 --set run.steps=2000 --json --quiet --kernel general");
  ASSERT_EQ(rl.rc, 0) << rl.err;
  ASSERT_EQ(rg.rc, 0) << rg.err;
  expect_has(rl.out, {"\"kernel\":\"frictionless-norotation\""});
  expect_has(rg.out, {"\"kernel\":\"general\""});
  EXPECT_EQ(hash_of(rl.out), hash_of(rg.out));
  EXPECT_FALSE(hash_of(rl.out).empty());
  // every part left out: no friction, spin, damping or per-disk diameter
  const std::string lean_all =
      "run '" JAMDEM_SOURCE_DIR
      "/driver/scenes/gas.toml' --set contact.mu=0 "
      "--set contact.eta_n=0 --set 'particles.diameters=[0.85]' --set 'particles.fractions=[1.0]' "
      "--set particles.speed=0.1 --set run.steps=2000 --set run.adams_order=2 --json --quiet";
  const auto ra = run_bin(d, lean_all);
  const auto rag = run_bin(d, lean_all + " --kernel general");
  ASSERT_EQ(ra.rc, 0) << ra.err;
  ASSERT_EQ(rag.rc, 0) << rag.err;
  expect_has(ra.out, {"\"kernel\":\"frictionless-norotation-undamped-monodisperse\""});
  expect_has(rag.out, {"\"kernel\":\"general\""});
  EXPECT_EQ(hash_of(ra.out), hash_of(rag.out));
  EXPECT_NE(hash_of(ra.out), hash_of(rl.out));
}

TEST(Check, RefusesDtAboveTheLimitUnlessForced) {
  const TempDir d("refuse");
  const auto c = run_bin(d, "check --throughput 1e7 --set run.adams_order=5");
  EXPECT_EQ(c.rc, 2);
  expect_has(c.err, {"run.dt", "0.022", "stability limit", "adams-5", "--force"});
  EXPECT_EQ(run_bin(d, "check --throughput 1e7 --set run.adams_order=5 --force").rc, 0);
  const auto r = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                            "/driver/scenes/gas.toml' --set run.adams_order=5 --set run.steps=10 --out x.h5 --quiet");
  EXPECT_EQ(r.rc, 2);
  expect_has(r.err, {"stability limit", "adams-5"});
  EXPECT_FALSE(fs::exists(d.path() / "x.h5"));
  const auto f = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                            "/driver/scenes/gas.toml' --set run.adams_order=5 --set run.steps=10 --quiet --force");
  EXPECT_EQ(f.rc, 0) << f.err;
  expect_has(f.err, {"warning", "stability limit"});
  // a dt just below the enforced adams-1 limit (0.0474, the bound for any packing) runs, just above is refused
  EXPECT_EQ(
      run_bin(d, "run '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml' --set run.dt=0.0470 --set run.steps=10 --quiet")
          .rc,
      0);
  EXPECT_EQ(
      run_bin(d, "run '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml' --set run.dt=0.0478 --set run.steps=10 --quiet")
          .rc,
      2);
}

TEST(Check, GuardsDoNotChangeTheBits) {
  const TempDir d("guardbits");
  const std::string scene =
      "run '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml' --set particles.count=200 --set run.steps=600 --json --quiet";
  const auto a = run_bin(d, scene);
  const auto b = run_bin(d, scene + " --no-guards");
  const auto c = run_bin(d, scene + " --guard-every 1");
  ASSERT_EQ(a.rc, 0) << a.err;
  ASSERT_EQ(b.rc, 0) << b.err;
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_EQ(hash_of(a.out), hash_of(b.out));
  EXPECT_EQ(hash_of(a.out), hash_of(c.out));
  EXPECT_EQ(hash_of(a.out).size(), 16u);
}

// A guard stops the run: exit 3, a message naming step, particle and limit, and the last
// good state in the output file marked aborted.
TEST(Check, GuardWritesTheLastGoodStateMarkedAborted) {
  const TempDir d("aborted");
  const auto r = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                            "/driver/scenes/gas.toml' --set particles.count=400 --set particles.phi=0.95 "
                            "--set 'particles.placement=\"lattice\"' --set run.steps=100 "
                            "--max-overlap 0.2 --out dense.h5 --quiet");
  EXPECT_EQ(r.rc, 3);
  expect_has(r.err, {"overlap guard", "step 0", "particles id", "more than 0.2 x the smaller radius"});
  // at step 0 nothing passed: no file
  EXPECT_FALSE(fs::exists(d.path() / "dense.h5"));
  // a lone disk flying at a wall faster than the tunnelling speed, with the guard at 1 radius
  d.file("fast.csv", "id,x,y,vx,vy,omega,diameter\n0,5,0.8,0,-0.9,0,1\n");
  d.file("fast.toml", "[box]\nwidth = 10\n[particles]\nfile = \"fast.csv\"\n[run]\nsteps = 400\noutput_every = 5\n");
  const auto w = run_bin(d, "run fast.toml --max-overlap 1 --out fast.h5 --quiet");
  EXPECT_EQ(w.rc, 3) << w.err;
  expect_has(w.err, {"overlap guard", "particle id 0 overlaps the bottom wall", "aborted"});
  ASSERT_TRUE(fs::exists(d.path() / "fast.h5"));
  EXPECT_EQ(root_attr(d.path() / "fast.h5", "status"), "aborted");
  EXPECT_EQ(root_attr(d.path() / "fast.h5", "abort_kind"), "overlap");
  expect_has(root_attr(d.path() / "fast.h5", "abort_reason"), {"bottom wall"});
  // below the tunnelling speed (0.744 for d = 1 at a wall) the same run completes
  d.file("slow.csv", "id,x,y,vx,vy,omega,diameter\n0,5,0.8,0,-0.7,0,1\n");
  d.file("slow.toml", "[box]\nwidth = 10\n[particles]\nfile = \"slow.csv\"\n[run]\nsteps = 400\n");
  const auto s = run_bin(d, "run slow.toml --max-overlap 1 --out slow.h5 --quiet");
  EXPECT_EQ(s.rc, 0) << s.err;
  EXPECT_EQ(root_attr(d.path() / "slow.h5", "status"), "complete");
}

// The guards run inside the protocols' step loop too: a compaction stopped by the overlap
// guard writes its last good sample marked aborted.
TEST(Check, GuardStopsACompactionAndWritesItsLastGoodState) {
  const TempDir d("protoguard");
  const auto r = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                            "/driver/scenes/compact_phi.toml' --set particles.count=200 "
                            "--set protocol.strain_rate=1e-2 --max-overlap 0.02 --out c.h5 --quiet");
  EXPECT_EQ(r.rc, 3) << r.err;
  expect_has(r.err, {"overlap guard", "more than 0.02 x the smaller radius", "marked aborted"});
  ASSERT_TRUE(fs::exists(d.path() / "c.h5"));
  EXPECT_EQ(root_attr(d.path() / "c.h5", "status"), "aborted");
  // with the default limit the same compaction runs to its end
  const auto ok = run_bin(d, "run '" JAMDEM_SOURCE_DIR
                             "/driver/scenes/compact_phi.toml' --set particles.count=200 "
                             "--set protocol.strain_rate=1e-2 --set protocol.max_relax_steps=2000 --quiet");
  EXPECT_EQ(ok.rc, 0) << ok.err;
}

TEST(Check, WallsBelowADiameterAndCoincidentCentresAreRefused) {
  const TempDir d("boxguard");
  d.file("narrow.csv", "id,x,y,vx,vy,omega,diameter\n0,0.45,0.45,0,0,0,1\n");
  d.file("narrow.toml", "[box]\nwidth = 0.9\n[particles]\nfile = \"narrow.csv\"\nallow_overlap = true\n");
  const auto r = run_bin(d, "run narrow.toml --quiet");
  EXPECT_EQ(r.rc, 3);
  expect_has(r.err, {"box guard", "below a diameter"});
  d.file("same.csv", "id,x,y,vx,vy,omega,diameter\n4,5,5,0,0,0,1\n9,5,5,0,0,0,1\n");
  d.file("same.toml", "[box]\nwidth = 10\n[particles]\nfile = \"same.csv\"\nallow_overlap = true\n");
  const auto c = run_bin(d, "run same.toml --quiet");
  EXPECT_EQ(c.rc, 3);
  expect_has(c.err, {"overlap guard", "particles id 4 and 9"});
}

TEST(Check, NoParticlesAndOneParticle) {
  const TempDir d("n01");
  for (const char* n : {"0", "1"}) {
    const auto c = run_bin(
        d, std::string("check '" JAMDEM_SOURCE_DIR "/driver/scenes/gas.toml' --throughput 1e7 --set particles.count=") +
               n);
    EXPECT_EQ(c.rc, 0) << c.err;
    const auto r =
        run_bin(d, std::string("run '" JAMDEM_SOURCE_DIR
                               "/driver/scenes/gas.toml' --quiet --set run.steps=50 --set particles.count=") +
                       n);
    EXPECT_EQ(r.rc, 0) << r.err;
  }
  // a compaction of nothing is refused as input, not run forever
  const auto e = run_bin(d, "run --quiet --set particles.count=0");
  EXPECT_EQ(e.rc, 2) << e.err;
  expect_has(e.err, {"particles.count", "needs at least one particle"});
}

// The collisions problem of `jamdem accuracy --quick` (a few seconds): every method and
// time step is in the table, and the error shrinks with dt.
TEST(Accuracy, QuickCollisionsTableConverges) {
  const TempDir d("accuracy");
  const auto r = run_bin(d, "accuracy --quick --only collisions --no-plot --out acc");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::ifstream in(d.path() / "acc" / "collisions.csv");
  std::string line;
  std::getline(in, line);  // jamdem's first line: a comment to the tools that read the table
  EXPECT_EQ(line.rfind("# written by jamdem accuracy", 0), 0u) << line;
  std::getline(in, line);
  EXPECT_EQ(line, "method,dt,dt_label,dt_over_limit,e_err_max,e_err_mean,tc_err_max,seconds,status");
  std::map<std::string, std::vector<std::pair<double, double>>> err;  // method -> (dt, e_err_mean)
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<std::string> f;
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    ASSERT_EQ(f.size(), 9u) << line;
    if (f[8] == "ok" && std::stod(f[3]) < 1.0) err[f[0]].push_back({std::stod(f[1]), std::stod(f[5])});
  }
  ASSERT_EQ(err.size(), 6u);
  for (const auto& [m, v] : err) {
    ASSERT_GE(v.size(), 3u) << m;  // adams-5's bound limit 0.0042 leaves dt0/16, dt0/8 and 0.9 x limit
    // at least first-order convergence (the law is not smooth), over the dt range there is
    const double span = v.front().first / v.back().first;
    EXPECT_LT(v.front().second, std::max(0.25, 1.5 * span) * v.back().second) << m << ": smallest dt first";
  }
  EXPECT_TRUE(fs::exists(d.path() / "acc" / "accuracy.md"));
  // the result on stdout: the recommended dt of each method, one row each, as in accuracy.md
  ASSERT_NE(r.out.find("recommended dt per method"), std::string::npos) << r.out;
  for (const auto& [m, v] : err) {
    const auto at = r.out.find("\n  " + m + " ");
    ASSERT_NE(at, std::string::npos) << m << " has no row in\n" << r.out;
    std::istringstream row(r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1));
    std::string name, collisions, recommended, within;
    row >> name >> collisions >> recommended >> within;
    EXPECT_EQ(collisions, recommended) << "one criterion: its dt is the recommendation (" << m << ")";
    EXPECT_TRUE(within == "yes" || within == "no") << within;
  }
  // its plot is fit to print: the dt labels of the old plot overlapped where the curves
  // meet, its legend covered data, its title belongs in the caption (tests/figure_checks.py)
  if (!jamdem::test::python_imports("matplotlib")) GTEST_SKIP() << "no matplotlib for /usr/bin/python3";
  const auto c =
      jamdem::test::figure_checks(d, {"--", JAMDEM_SOURCE_DIR "/bench/plot_accuracy.py", (d.path() / "acc").string()});
  EXPECT_EQ(c.rc, 0) << c.out << c.err;
  EXPECT_NE(c.out.find("1 figures checked, 0 problems"), std::string::npos) << c.out;
}

// The horizon plot draws the limit the study uses (it once said "limit 1e3" where the code
// took 10).
TEST(Accuracy, HorizonPlotDrawsTheStudysLimit) {
  std::ifstream in(JAMDEM_SOURCE_DIR "/bench/plot_accuracy.py");
  std::stringstream text;
  text << in.rdbuf();
  std::smatch m;
  const std::string s = text.str();
  ASSERT_TRUE(std::regex_search(s, m, std::regex(R"(\nHORIZON_AMPLIFICATION = ([0-9.eE+-]+)\n)"))) << "no limit";
  EXPECT_EQ(std::stod(m[1]), jamdem::accuracy_study::kHorizonAmplification);
}
