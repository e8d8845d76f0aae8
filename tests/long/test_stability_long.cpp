// eta = 0 over 1e6 steps (docs/stability.md, "eta = 0"): the elastic, frictionless
// 1000-disk gas of tests/energy_gas.hpp at the paper's dt. Verlet keeps the energy
// bounded (no drift); Adams PEC m = 3 loses it steadily but stays stable (its stability
// region covers the imaginary axis near 0 inside the unit circle: the damping is
// numerical). About 1e9 particle-steps each.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../energy_gas.hpp"

using namespace jamdem;

TEST(StabilityLong, ElasticGasOverAMillionSteps) {
  const test::EnergyRun v = test::energy_gas("verlet", "0.022", 1000000);
  const test::EnergyRun a = test::energy_gas("adams", "0.022", 1000000);
  std::printf("[eta=0, 1e6 steps] verlet max |dE|/E %.3e final %+.3e (%.0f s); adams-3 max %.3e "
              "final %+.3e (%.0f s)\n",
              v.max_dev, v.final_dev, v.seconds, a.max_dev, a.final_dev, a.seconds);
  EXPECT_LT(v.max_dev, 2e-2);
  EXPECT_LT(std::fabs(v.final_dev), 2e-2);
  EXPECT_LT(a.final_dev, 0.0);
  EXPECT_GT(a.final_dev, -0.9) << "loses energy, but the gas is still moving";
}
