#pragma once
// The elastic, frictionless 1000-disk gas used by the energy tests (tests/test_conservation.cpp
// and tests/long/test_energy_long.cpp): 1000 bidisperse disks at phi = 0.5, speed 1, in the
// walled box; no dissipation, no friction, no tangential spring, so E = KE + PE is conserved
// up to the integrator's error.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "test_util.hpp"

namespace jamdem::test {

struct EnergyRun {
  double e0 = 0, max_dev = 0, final_dev = 0, seconds = 0;
  std::uint64_t steps = 0;
  HashTrace trace;  // state_hash at every energy sample (every 100 steps and the end)
};

// max_dev: largest |E - E0| / E0 over samples every 100 steps; final_dev: (E - E0)/E0 at the
// end. integrator: "adams" or "verlet"; dt as TOML text; extra: more --set overrides;
// config: the backend (scalar unless given).
inline EnergyRun energy_gas(const BackendConfig& config, const std::string& integrator, const std::string& dt,
                            std::uint64_t steps, std::vector<std::string> extra = {}) {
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
  // "adams" is adams-3 here (what these energy checks document), unless extra names an order
  if (integrator == "adams") extra.insert(extra.begin(), "run.adams_order=3");
  extra.push_back("run.integrator=\"" + integrator + "\"");
  extra.push_back("run.dt=" + dt);
  const Scene scene = parse_scene(text, "energy-gas", extra);
  System s;
  build_system(scene, s);
  auto backend = backend_for(config);
  const auto energy = [&] {
    const Observables o = backend->observe(s);
    return o.kinetic_energy + o.potential_energy;
  };
  EnergyRun r;
  r.e0 = energy();
  r.steps = steps;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 1; k <= steps; ++k) {
    backend->step(s);
    if (k % 100 == 0 || k == steps) {
      const double dev = (energy() - r.e0) / r.e0;
      r.max_dev = std::max(r.max_dev, std::fabs(dev));
      r.trace.record(s);
      if (k == steps) r.final_dev = dev;
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

inline EnergyRun energy_gas(const std::string& integrator, const std::string& dt, std::uint64_t steps,
                            std::vector<std::string> extra = {}) {
  return energy_gas(reference_config(), integrator, dt, steps, std::move(extra));
}

}  // namespace jamdem::test
