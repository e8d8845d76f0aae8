// Bit identity across backends and thread counts (the judge of docs/ARCHITECTURE.md):
// each test body runs for every backend configuration and compares the state_hash after
// many steps of a chaotic system with the scalar reference. Chaos amplifies any differing
// bit, so equal hashes after 20,000 steps mean equal arithmetic.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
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

// Periodic boxes (docs/ARCHITECTURE.md, "Periodic boxes"): both axes (the nowalls
// variant) and one axis (walls along the other); disks cross the boundary, and the dense
// frictional starts have many contacts across it whose u^t is carried through rebuilds.
std::string periodic(const char* boundary, const std::string& scene) {
  return std::string("[box]\nboundary = ") + boundary + "\n" + scene;
}
const char* const kDenseFrictional =
    "[particles]\ncount = 997\nphi = 0.84\nplacement = \"lattice\"\nseed = 5\nspeed = 0.3\n"
    "[contact]\nmu = 0.5\n[run]\nsteps = 3000\nadams_order = 3\nskin = 0.1\n";

TEST_P(BackendBitIdentity, PeriodicFrictionalGasAdams) {
  expect_same(periodic("\"periodic\"", gas_scene(1000, 0.4, "adams", 10000)));
}
TEST_P(BackendBitIdentity, PeriodicXFrictionalGasVerlet) {
  expect_same(periodic("[\"periodic\", \"walls\"]", gas_scene(1000, 0.4, "verlet", 10000)));
}
TEST_P(BackendBitIdentity, PeriodicDenseFrictional) { expect_same(periodic("\"periodic\"", kDenseFrictional)); }
TEST_P(BackendBitIdentity, PeriodicYDenseFrictional) {
  expect_same(periodic("[\"walls\", \"periodic\"]", kDenseFrictional));
}

TEST_P(BackendBitIdentity, LargeSystem100kDisks200Steps) { expect_same(gas_scene(100000, 0.4, "adams", 200)); }

// Adams at its full order predicts the next step inside the corrector (Backend::step). A
// step with an observer does not: it runs the predictor pass. Both give the same bits, on
// every backend, from the start-up through list rebuilds and reorders.
class Watching final : public StepObserver {
 public:
  void after(StepPhase, System&) override { ++phases; }
  std::uint64_t phases = 0;
};

TEST_P(BackendBitIdentity, PredictionMadeAheadGivesThePredictorPassBits) {
  for (const int order : {1, 3}) {
    const std::string text = gas_scene(1000, 0.4, "adams", 3000) + "adams_order = " + std::to_string(order) + "\n";
    const Scene sc = parse_scene(text, "<test scene>", {});
    System ahead, pass;
    build_system(sc, ahead);
    build_system(sc, pass);
    auto b = test::backend_for({GetParam().backend, GetParam().threads});
    Watching w;
    std::uint64_t taken = 0;  // steps that began from the prediction made ahead
    for (std::uint64_t k = 0; k < sc.steps; ++k) {
      taken += ahead.integ.pred_valid;
      b->step(ahead);
      b->step(pass, &w);
      ASSERT_FALSE(pass.integ.pred_valid);
    }
    EXPECT_EQ(hash_hex(state_hash(ahead)), hash_hex(state_hash(pass))) << "order " << order;
    for (int q = 0; q < kNumQuantities; ++q)
      EXPECT_EQ(0, std::memcmp(ahead.integ.y0[q].data(), pass.integ.y0[q].data(), 8 * ahead.p.n)) << q;
    EXPECT_GT(ahead.nl.builds, 10u);
    EXPECT_EQ(taken, sc.steps - static_cast<std::uint64_t>(order));  // all but the start-up steps
    EXPECT_EQ(w.phases, 4 * sc.steps + 1);                           // start, then predict, list, forces, correct
  }
}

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

// A write into the state between steps must drop the prediction made ahead; with the
// check on (JAMDEM_VERIFY_PREDICTION, set_prediction_check) a write that does not is
// caught at the next step, and one that does gives the predictor pass's bits.
TEST(PredictionAhead, AWriteBetweenStepsWithoutDropIsCaught) {
  const Scene sc = parse_scene(gas_scene(200, 0.4, "adams", 50), "<test scene>", {});
  System a, b;
  build_system(sc, a);
  build_system(sc, b);
  auto ba = make_backend("scalar", 1), bb = make_backend("scalar", 1);
  for (int k = 0; k < 20; ++k) {
    ba->step(a);
    bb->step(b);
  }
  ASSERT_TRUE(a.integ.pred_valid);
  a.p.vx[3] += 1e-3;
  b.p.vx[3] += 1e-3;
  b.integ.drop_prediction();
  set_prediction_check(true);
  EXPECT_THROW(ba->step(a), std::logic_error);
  EXPECT_NO_THROW(bb->step(b));
  set_prediction_check(false);
  System c;  // the same write, stepped without any prediction made ahead
  build_system(sc, c);
  Watching w;
  for (int k = 0; k < 20; ++k) ba->step(c, &w);
  c.p.vx[3] += 1e-3;
  ba->step(c, &w);
  EXPECT_EQ(hash_hex(state_hash(b)), hash_hex(state_hash(c)));
}

}  // namespace
