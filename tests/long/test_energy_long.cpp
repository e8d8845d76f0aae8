// Energy of the elastic, frictionless 1000-disk gas of tests/test_conservation.cpp (which
// runs 5e4 steps): here the full 1e5 steps at dt = 0.022, and the same time span at
// dt = 0.011 (2e5 steps), to check that the energy error is a truncation error of the
// integrator's order.
// Measured (scalar backend, Release, one core; seed 7, phi 0.5, speed 1):
//   Verlet: max |E - E0|/E0 = 7.32e-3 at dt = 0.022, 1.74e-3 at dt = 0.011 (ratio 0.24)
//   Adams:  final (E - E0)/E0 = -8.24e-2 at dt = 0.022, -8.17e-3 at dt = 0.011 (ratio 0.10)
// Run time about 90 s in all (Adams 2e5 steps is about 42 s).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "../energy_gas.hpp"

using namespace jamdem;

namespace {

test::EnergyRun energy_gas(const char* integrator, const char* dt, std::uint64_t steps) {
  const test::EnergyRun r = test::energy_gas(integrator, dt, steps);
  std::printf(
      "[energy long] %-6s dt=%s %llu steps: E0 = %.6f, max |E-E0|/E0 = %.3e, final "
      "(E-E0)/E0 = %+.3e, %.1f s\n",
      integrator, dt, static_cast<unsigned long long>(steps), r.e0, r.max_dev, r.final_dev, r.seconds);
  return r;
}

}  // namespace

TEST(EnergyLong, VerletErrorIsSecondOrder) {
  const test::EnergyRun a = energy_gas("verlet", "0.022", 100000);
  const test::EnergyRun b = energy_gas("verlet", "0.011", 200000);
  EXPECT_LT(a.max_dev, 1.5e-2);
  // Second order: halving dt quarters the error; asked: halves it.
  EXPECT_LT(b.max_dev, 0.5 * a.max_dev);
}

TEST(EnergyLong, AdamsDriftIsHighOrder) {
  const test::EnergyRun a = energy_gas("adams", "0.022", 100000);
  const test::EnergyRun b = energy_gas("adams", "0.011", 200000);
  EXPECT_LT(a.max_dev, 0.15);
  // Order above 3 was measured (ratio 0.10); asked: at least second order (ratio 1/4).
  EXPECT_LT(std::fabs(b.final_dev), 0.25 * std::fabs(a.final_dev));
  EXPECT_LT(b.max_dev, 0.25 * a.max_dev);
}
