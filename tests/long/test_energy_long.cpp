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
#include "driver/scene.hpp"
#include "driver/setup.hpp"

using namespace jamdem;

namespace {

struct EnergyRun {
  double e0 = 0, max_dev = 0, final_dev = 0, seconds = 0;
};

EnergyRun energy_gas(const char* integrator, const char* dt, std::uint64_t steps) {
  const std::string text = R"([particles]
count = 1000
phi = 0.5
speed = 1.0
seed = 7
[contact]
kn = 1.0
kt = 0.0
eta_n = 0.0
eta_t = 0.0
mu = 0.0
)";
  const Scene scene =
      parse_scene(text, "energy-gas-long",
                  {std::string("run.integrator=\"") + integrator + "\"", std::string("run.dt=") + dt});
  System s;
  build_system(scene, s);
  auto backend = make_backend("scalar", 1);
  const auto energy = [&] {
    const Observables o = backend->observe(s);
    return o.kinetic_energy + o.potential_energy;
  };
  EnergyRun r;
  r.e0 = energy();
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 1; k <= steps; ++k) {
    backend->step(s);
    if (k % 100 == 0 || k == steps) {
      const double dev = (energy() - r.e0) / r.e0;
      r.max_dev = std::max(r.max_dev, std::fabs(dev));
      if (k == steps) r.final_dev = dev;
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[energy long] %-6s dt=%s %llu steps: E0 = %.6f, max |E-E0|/E0 = %.3e, final "
              "(E-E0)/E0 = %+.3e, %.1f s\n",
              integrator, dt, static_cast<unsigned long long>(steps), r.e0, r.max_dev,
              r.final_dev, r.seconds);
  return r;
}

}  // namespace

TEST(EnergyLong, VerletErrorIsSecondOrder) {
  const EnergyRun a = energy_gas("verlet", "0.022", 100000);
  const EnergyRun b = energy_gas("verlet", "0.011", 200000);
  EXPECT_LT(a.max_dev, 1.5e-2);
  // Second order: halving dt quarters the error; asked: halves it.
  EXPECT_LT(b.max_dev, 0.5 * a.max_dev);
}

TEST(EnergyLong, AdamsDriftIsHighOrder) {
  const EnergyRun a = energy_gas("adams", "0.022", 100000);
  const EnergyRun b = energy_gas("adams", "0.011", 200000);
  EXPECT_LT(a.max_dev, 0.15);
  // Order above 3 was measured (ratio 0.10); asked: at least second order (ratio 1/4).
  EXPECT_LT(std::fabs(b.final_dev), 0.25 * std::fabs(a.final_dev));
  EXPECT_LT(b.max_dev, 0.25 * a.max_dev);
}
