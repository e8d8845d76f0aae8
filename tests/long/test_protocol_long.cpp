// The frictionless p(phi) curve of the paper (Fig. 2 inset, mu = 0) over three samples with
// longer relaxations than the default suite's single-sample check (tests/test_cli.cpp):
// 1000 disks, strain rate 1.42e-3, 14 targets, at most 50,000 relaxation steps per fork.
// phi_c is asked to lie within 0.02 of the paper's 0.842 by both estimates, and the
// sample-to-sample spread to be below 0.01. Measured (scalar, seeds 1-3): fit 0.8422,
// 0.8421, 0.8419 -> 0.8421 +- 0.0002; threshold (p = 1e-4) 0.8402, 0.8413, 0.8383 ->
// 0.8399 +- 0.0015; every relaxation stopped by the 50,000-step guard. About 90 s of CPU.
#include <gtest/gtest.h>

#include <cstdio>

#include "backends/backend.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/setup.hpp"

using namespace jamdem;

TEST(ProtocolLong, FrictionlessPhiCOverThreeSamples) {
  const Scene sc = parse_scene(R"(
[particles]
count = 1000
seed = 1
[contact]
mu = 0.0
[protocol]
kind = "pressure_curve"
strain_rate = 1.42e-3
phi_targets = [0.80, 0.81, 0.82, 0.825, 0.83, 0.835, 0.84, 0.845, 0.85, 0.855, 0.86, 0.865, 0.87, 0.88]
max_relax_steps = 50000
samples = 3
)",
                               "long.toml", {});
  System s;
  build_system(sc, s);
  auto b = make_backend("scalar", 1);
  TimeSeries ts;
  const ProtocolResult r = run_protocol(sc, s, *b, ts, 1000, false);
  for (std::size_t k = 0; k < r.phi_c_samples.size(); ++k)
    std::printf("[phi_c long] sample %zu: fit %.4f +- %.4f, threshold %.4f +- %.4f\n", k, r.phi_c_samples[k].fit,
                r.phi_c_samples[k].fit_error, r.phi_c_samples[k].threshold, r.phi_c_samples[k].threshold_error);
  std::printf("[phi_c long] pooled: fit %.4f +- %.4f, threshold %.4f +- %.4f; %llu of %llu relaxations hit the guard\n",
              r.phi_c.fit, r.phi_c.fit_error, r.phi_c.threshold, r.phi_c.threshold_error,
              static_cast<unsigned long long>(r.relax_guard_hits), static_cast<unsigned long long>(r.relaxations));
  ASSERT_EQ(r.phi_c_samples.size(), 3u);
  EXPECT_NEAR(r.phi_c.fit, 0.842, 0.02);
  EXPECT_NEAR(r.phi_c.threshold, 0.842, 0.02);
  EXPECT_LT(r.phi_c.fit_error, 0.01);
  EXPECT_LT(r.phi_c.threshold_error, 0.01);
}
