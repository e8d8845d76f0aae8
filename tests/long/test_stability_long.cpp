// eta = 0 over 1e6 steps (docs/stability.md, "eta = 0"): the elastic, frictionless
// 1000-disk gas of tests/energy_gas.hpp at the paper's dt, about 1e9 particle-steps per
// method. Both stay stable (finite, the gas keeps moving), neither keeps the energy:
// measured (scalar backend, Release): Verlet +7.4e-2 (max = final: a steady drift of about
// 7e-8 per step, ten times its 1e5-step error of 7.3e-3; the contact force has a kink at
// zero overlap, so Verlet is not symplectic across contact events), adams-3 -0.459
// (the PEC damping of docs/accuracy.md, compounding). Run time here about 95 s per method
// (1e9 particle-steps each; over 500 s when the machine is loaded).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../energy_gas.hpp"

using namespace jamdem;

TEST(StabilityLong, ElasticGasOverAMillionSteps) {
  const test::EnergyRun v = test::energy_gas("verlet", "0.022", 1000000);
  const test::EnergyRun a = test::energy_gas("adams", "0.022", 1000000);
  std::printf(
      "[eta=0, 1e6 steps] verlet max |dE|/E %.3e final %+.3e (%.0f s); adams-3 max %.3e "
      "final %+.3e (%.0f s)\n",
      v.max_dev, v.final_dev, v.seconds, a.max_dev, a.final_dev, a.seconds);
  ASSERT_TRUE(std::isfinite(v.final_dev) && std::isfinite(a.final_dev));
  // Verlet: a drift, but bounded and far below the Adams loss.
  EXPECT_LT(v.max_dev, 0.15);
  EXPECT_LT(std::fabs(v.final_dev), 0.25 * std::fabs(a.final_dev));
  // Adams PEC: loses energy, steadily, and the gas is still moving.
  EXPECT_LT(a.final_dev, -0.1);
  EXPECT_GT(a.final_dev, -0.9);
}

// `jamdem accuracy --quick` end to end (about 20 s of CPU): the three tables, the horizon,
// the report with the recommendation, and the four plots through /usr/bin/python3.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../bin_util.hpp"

TEST(AccuracyLong, QuickWritesTablesAndPlots) {
  const test::TempDir d("accuracy_quick");
  const auto r = test::run_bin(d, "accuracy --quick --out acc");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto dir = d.path() / "acc";
  for (const char* f : {"collisions.csv", "trajectory.csv", "horizon.csv", "pressure.csv", "accuracy.md"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  if (std::filesystem::exists("/usr/bin/python3")) {
    for (const char* f : {"collisions.png", "trajectory.png", "pressure.png", "horizon.png"}) {
      EXPECT_GT(std::filesystem::exists(dir / f) ? std::filesystem::file_size(dir / f) : 0u, 10000u) << f;
    }
  }
  const std::string md = test::slurp(dir / "accuracy.md");
  for (const char* s : {"(a) binary collisions", "(b) dense-packing trajectory", "(c) relaxed pressure",
                        "## Recommended dt", "| adams-3 |"})
    EXPECT_NE(md.find(s), std::string::npos) << s;
}
