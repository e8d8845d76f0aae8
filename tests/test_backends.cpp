// Bit identity across backends and thread counts (the judge of docs/ARCHITECTURE.md):
// each test body runs for every backend configuration and compares the state_hash after
// many steps of a chaotic system with the scalar reference. Chaos amplifies any differing
// bit, so equal hashes after 20,000 steps mean equal arithmetic.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <ostream>
#include <string>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

// The backends of this build (test::backend_configs), threaded ones at 1, 2 and 3 threads;
// those this CPU does not run are skipped.
using test::BackendConfig;

std::string config_name(const testing::TestParamInfo<BackendConfig>& info) { return test::config_name(info.param); }

std::string gas_scene(std::size_t count, double mu, const char* integrator, std::uint64_t steps) {
  return "[particles]\ncount = " + std::to_string(count) +
         "\nphi = 0.5\nspeed = 1.0\nseed = 11\n[contact]\nmu = " + std::to_string(mu) + "\n[run]\nintegrator = \"" +
         integrator + "\"\nsteps = " + std::to_string(steps) + "\n";
}

// Runs the scene on a backend; returns the state hash (and the number of list builds, so a
// test can check that the run really rebuilt and reordered).
struct Outcome {
  std::uint64_t hash;
  std::uint64_t builds;
  std::size_t contacts;
};

Outcome run(const std::string& scene_text, const std::string& backend, int threads) {
  const Scene sc = parse_scene(scene_text, "<test scene>", {});
  System s;
  build_system(sc, s);
  auto b = test::backend_for({backend, threads});
  for (std::uint64_t k = 0; k < sc.steps; ++k) b->step(s);
  return {state_hash(s), s.nl.builds, b->observe(s).n_contacts()};
}

const Outcome& reference(const std::string& scene_text) {
  static std::map<std::string, Outcome> cache;
  auto it = cache.find(scene_text);
  if (it == cache.end()) it = cache.emplace(scene_text, run(scene_text, "scalar", 1)).first;
  return it->second;
}

class BackendBitIdentity : public test::OnEveryBackend<BackendConfig> {
 protected:
  void expect_same(const std::string& scene) {
    const Outcome& ref = reference(scene);
    const Outcome got = run(scene, GetParam().backend, GetParam().threads);
    EXPECT_EQ(hash_hex(got.hash), hash_hex(ref.hash))
        << GetParam().backend << " with " << GetParam().threads << " threads";
    EXPECT_EQ(got.builds, ref.builds);
    EXPECT_GT(ref.builds, 10u);  // the run rebuilt (and reordered) the list many times
  }
};

TEST_P(BackendBitIdentity, FrictionalGas20000StepsAdams) { expect_same(gas_scene(1000, 0.4, "adams", 20000)); }

TEST_P(BackendBitIdentity, FrictionlessGas20000StepsAdams) { expect_same(gas_scene(1000, 0.0, "adams", 20000)); }

TEST_P(BackendBitIdentity, FrictionalGas20000StepsVerlet) { expect_same(gas_scene(1000, 0.4, "verlet", 20000)); }

TEST_P(BackendBitIdentity, DenseLatticeWithWallsAndClamp) {
  // Overlapping start: many contacts, walls, truncated slip and clamped normal force.
  expect_same(
      "[particles]\ncount = 997\nphi = 0.84\nplacement = \"lattice\"\nseed = 5\n"
      "[contact]\nslip = \"truncate\"\nnormal_clamp = true\ntorque_arm = \"contact_point\"\n"
      "[run]\nsteps = 3000\nadams_order = 4\nskin = 0.1\n");
}

TEST_P(BackendBitIdentity, LargeSystem100kDisks200Steps) { expect_same(gas_scene(100000, 0.4, "adams", 200)); }

INSTANTIATE_TEST_SUITE_P(AllBackends, BackendBitIdentity, testing::ValuesIn(test::backend_configs({1, 2, 3}, true)),
                         config_name);

// The reference itself is sensitive: a one-ulp change of one velocity changes the hash
// after the chaotic run (so equal hashes above are not an accident of a weak hash).
TEST(BackendBitIdentityOracle, OneUlpChangesTheHash) {
  const std::string text = gas_scene(1000, 0.4, "adams", 2000);
  const Scene sc = parse_scene(text, "<test scene>", {});
  System a, b;
  build_system(sc, a);
  build_system(sc, b);
  b.p.vx[17] = std::nextafter(b.p.vx[17], 10.0);
  auto ba = make_backend("scalar", 1), bb = make_backend("scalar", 1);
  for (std::uint64_t k = 0; k < sc.steps; ++k) {
    ba->step(a);
    bb->step(b);
  }
  EXPECT_NE(state_hash(a), state_hash(b));
}

}  // namespace
