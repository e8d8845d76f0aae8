// Kernel variants (kernels/variant.hpp): the choice made from the scene, what a lean variant
// leaves unallocated, and bit identity with the general kernels on every backend.
#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <string>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

struct Config {
  std::string backend;
  int threads;
};

// gtest prints the parameter (failure messages, the ctest names): "omp-simd:avx2 x3".
void PrintTo(const Config& c, std::ostream* os) { *os << c.backend << " x" << c.threads; }

std::vector<Config> configs() {
  std::vector<Config> out{{"scalar", 1}, {"omp", 2}};
  for (const auto& b : list_backends()) {
    if (!b.runs) continue;
    if (b.name == "simd")
      for (const char* isa : {"simd:avx2", "simd:avx512"}) out.push_back({isa, 1});
    if (b.name == "omp-simd")
      for (const char* isa : {"omp-simd:avx2", "omp-simd:avx512"})
        for (int t : {1, 3}) out.push_back({isa, t});
  }
  // drop instruction sets this CPU lacks
  std::vector<Config> ok;
  for (const auto& c : out) {
    try {
      make_backend(c.backend, c.threads);
      ok.push_back(c);
    } catch (const std::invalid_argument&) {
    }
  }
  return ok;
}

// `particles` and `contact` are extra lines for those sections (e.g. one diameter, eta_n).
std::string gas(double mu, const char* integrator, std::uint64_t steps, const char* kernel,
                const std::string& particles = "", const std::string& contact = "") {
  return "[particles]\ncount = 1000\nphi = 0.5\nspeed = 1.0\nseed = 5\n" + particles +
         "[contact]\nmu = " + std::to_string(mu) + "\n" + contact + "[run]\nintegrator = \"" + integrator +
         "\"\nsteps = " + std::to_string(steps) + "\nkernel = \"" + kernel + "\"\n";
}

std::string dense(const char* kernel, const std::string& particles = "", const std::string& contact = "") {
  return "[box]\nwidth = 26.0\n[particles]\ncount = 900\nplacement = \"lattice\"\nallow_overlap = true\n"
         "seed = 3\nspeed = 0.2\n" +
         particles + "[contact]\nmu = 0.0\n" + contact + "[run]\nsteps = 1500\nkernel = \"" + std::string(kernel) +
         "\"\n";
}

const std::string kOneSize = "diameters = [0.85]\n";
const std::string kNoDamping = "eta_n = 0.0\n";

// Builds the scene; `spin` gives every disk an initial spin (after the build, then the
// variant is chosen again, as build_system would for such a state).
struct VariantRun {
  System s;
  std::uint64_t hash = 0;
};

void run(const std::string& text, const Config& c, bool spin, VariantRun& out) {
  const Scene sc = parse_scene(text, "<variant test>", {});
  System& s = out.s;
  build_system(sc, s);
  if (spin) {
    for (std::size_t i = 0; i < s.p.n; ++i) s.p.omega[i] = 0.3 * std::sin(1.0 + static_cast<double>(i));
    apply_variant(s, choose_variant(s, sc.kernel == "general"));
  }
  auto b = test::test_backend(c.backend, c.threads);
  for (std::uint64_t k = 0; k < sc.steps; ++k) b->step(s);
  out.hash = state_hash(s);
}

}  // namespace

TEST(KernelVariant, ChosenFromTheScene) {
  System s;
  build_system(parse_scene(gas(0.4, "adams", 0, "auto"), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "general");
  EXPECT_GT(s.history.capacity(), 0u);
  build_system(parse_scene(gas(0.0, "adams", 0, "auto"), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "frictionless-norotation");
  build_system(parse_scene(gas(0.0, "adams", 0, "general"), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "general");
  // a spinning disk keeps rotation; a theta of -0 too (the general kernel would make it +0)
  build_system(parse_scene(gas(0.0, "adams", 0, "auto"), "t", {}), s);
  s.p.omega[17] = 1e-300;
  EXPECT_EQ(choose_variant(s, false).name(), "frictionless");
  s.p.omega[17] = 0.0;
  s.p.theta[3] = -0.0;
  EXPECT_EQ(choose_variant(s, false).name(), "frictionless");
  s.p.theta[3] = 0.0;
  s.p.omega[5] = -0.0;
  EXPECT_EQ(choose_variant(s, false).name(), "frictionless");
}

// Damping and polydispersity: each left out only where the general law gives the same bits.
TEST(KernelVariant, UndampedAndMonodisperseChosenFromTheScene) {
  System s;
  build_system(parse_scene(gas(0.0, "adams", 0, "auto", "", kNoDamping), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "frictionless-norotation-undamped");
  // with friction the relative velocity is needed for u^t, whatever eta is
  build_system(parse_scene(gas(0.4, "adams", 0, "auto", "", kNoDamping + "eta_t = 0.0\n"), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "general");
  build_system(parse_scene(gas(0.4, "adams", 0, "auto", kOneSize), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "monodisperse");
  EXPECT_EQ(s.variant.diameter, 0.85);
  build_system(parse_scene(gas(0.0, "adams", 0, "auto", kOneSize, kNoDamping), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "frictionless-norotation-undamped-monodisperse");
  build_system(parse_scene(gas(0.0, "adams", 0, "general", kOneSize, kNoDamping), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "general");
  // one disk of another size (by one ulp) makes the scene polydisperse
  build_system(parse_scene(gas(0.4, "adams", 0, "auto", kOneSize), "t", {}), s);
  s.p.diameter[321] = std::nextafter(s.p.diameter[321], 2.0);
  EXPECT_EQ(choose_variant(s, false).name(), "general");
  // a little damping keeps the velocity terms
  build_system(parse_scene(gas(0.0, "adams", 0, "auto", "", "eta_n = 1e-300\n"), "t", {}), s);
  EXPECT_EQ(s.variant.name(), "frictionless-norotation");
}

TEST(KernelVariant, FrictionlessKeepsNoTangentialHistory) {
  VariantRun r;
  run(dense("auto"), {"scalar", 1}, false, r);
  ASSERT_EQ(r.s.variant.name(), "frictionless-norotation");
  EXPECT_GT(r.s.nl.builds, 1u) << "the run should have rebuilt its list";
  EXPECT_EQ(r.s.history.capacity(), 0u) << "no hash is allocated without friction";
  EXPECT_TRUE(r.s.nl.ut.empty());
  for (const auto& a : r.s.wall.ut) EXPECT_TRUE(a.empty());
  std::size_t flagged = 0;
  for (auto a : r.s.nl.active) flagged += a;
  EXPECT_GT(flagged, 100u) << "contact flags are still kept (measurements use them)";
  for (std::size_t i = 0; i < r.s.p.n; ++i) {
    ASSERT_EQ(r.s.p.omega[i], 0.0);
    ASSERT_EQ(r.s.p.theta[i], 0.0);
  }
}

class VariantBitIdentity : public testing::TestWithParam<Config> {};

// mu = 0, Adams and Verlet: the frictionless, non-rotating kernels give the general bits.
TEST_P(VariantBitIdentity, FrictionlessGasEqualsGeneral) {
  for (const char* integ : {"adams", "verlet"}) {
    VariantRun lean, full;
    run(gas(0.0, integ, 4000, "auto"), GetParam(), false, lean);
    run(gas(0.0, integ, 4000, "general"), GetParam(), false, full);
    EXPECT_EQ(lean.s.variant.name(), "frictionless-norotation");
    EXPECT_EQ(full.s.variant.name(), "general");
    EXPECT_EQ(lean.hash, full.hash) << integ;
  }
}

// mu = 0 with spinning disks: friction is left out, rotation is integrated.
TEST_P(VariantBitIdentity, FrictionlessSpinningGasEqualsGeneral) {
  VariantRun lean, full;
  run(gas(0.0, "adams", 3000, "auto"), GetParam(), true, lean);
  run(gas(0.0, "adams", 3000, "general"), GetParam(), true, full);
  EXPECT_EQ(lean.s.variant.name(), "frictionless");
  EXPECT_EQ(lean.hash, full.hash);
  EXPECT_NE(lean.s.p.theta[7], 0.0) << "theta should have turned";
}

// A dense overlapping start with walls (wall contacts, many list builds).
TEST_P(VariantBitIdentity, DenseFrictionlessWithWallsEqualsGeneral) {
  VariantRun lean, full;
  run(dense("auto"), GetParam(), false, lean);
  run(dense("general"), GetParam(), false, full);
  EXPECT_EQ(lean.hash, full.hash);
}

// eta_n = 0 and mu = 0: no velocity is read in the contact kernels (pairs and walls).
TEST_P(VariantBitIdentity, UndampedEqualsGeneral) {
  VariantRun lean, full;
  run(dense("auto", "", kNoDamping), GetParam(), false, lean);
  run(dense("general", "", kNoDamping), GetParam(), false, full);
  EXPECT_EQ(lean.s.variant.name(), "frictionless-norotation-undamped");
  EXPECT_EQ(lean.hash, full.hash);
  VariantRun damped;
  run(dense("auto"), GetParam(), false, damped);
  EXPECT_NE(lean.hash, damped.hash) << "eta_n = 0 should change the trajectory";
}

// One diameter, with friction (Adams and Verlet) and with every other feature left out.
TEST_P(VariantBitIdentity, MonodisperseEqualsGeneral) {
  for (const char* integ : {"adams", "verlet"}) {
    VariantRun lean, full;
    run(gas(0.4, integ, 3000, "auto", kOneSize), GetParam(), false, lean);
    run(gas(0.4, integ, 3000, "general", kOneSize), GetParam(), false, full);
    EXPECT_EQ(lean.s.variant.name(), "monodisperse");
    EXPECT_EQ(lean.hash, full.hash) << integ;
  }
  VariantRun lean, full;
  run(dense("auto", kOneSize, kNoDamping), GetParam(), false, lean);
  run(dense("general", kOneSize, kNoDamping), GetParam(), false, full);
  EXPECT_EQ(lean.s.variant.name(), "frictionless-norotation-undamped-monodisperse");
  EXPECT_EQ(lean.hash, full.hash);
  EXPECT_GT(lean.s.nl.builds, 1u);
}

// Both axes periodic: the wall kernel is left out (nowalls); the general kernel runs it and
// finds no wall. Frictional gas (Adams, Verlet) and the dense frictionless start.
TEST_P(VariantBitIdentity, PeriodicNowallsEqualsGeneral) {
  const std::string box = "[box]\nboundary = \"periodic\"\n";
  for (const char* integ : {"adams", "verlet"}) {
    VariantRun lean, full;
    run(box + gas(0.4, integ, 3000, "auto"), GetParam(), false, lean);
    run(box + gas(0.4, integ, 3000, "general"), GetParam(), false, full);
    EXPECT_EQ(lean.s.variant.name(), "nowalls");
    EXPECT_EQ(full.s.variant.name(), "general");
    EXPECT_EQ(lean.hash, full.hash) << integ;
  }
  VariantRun lean, full;
  run("[box]\nboundary = \"periodic\"\n" + dense("auto").substr(std::string("[box]\n").size()), GetParam(), false,
      lean);
  run("[box]\nboundary = \"periodic\"\n" + dense("general").substr(std::string("[box]\n").size()), GetParam(), false,
      full);
  EXPECT_EQ(lean.s.variant.name(), "frictionless-norotation-nowalls");
  EXPECT_EQ(lean.hash, full.hash);
  EXPECT_GT(lean.s.nl.builds, 1u);
  // one periodic axis keeps the walls of the other
  VariantRun one;
  run("[box]\nboundary = [\"periodic\", \"walls\"]\n" + gas(0.4, "adams", 100, "auto"), GetParam(), false, one);
  EXPECT_EQ(one.s.variant.name(), "general");
}

// The lean hash is also the scalar reference's: variants and backends agree together.
TEST_P(VariantBitIdentity, FrictionlessMatchesTheScalarGeneralReference) {
  static const std::uint64_t ref = [] {
    VariantRun r;
    run(gas(0.0, "adams", 4000, "general"), {"scalar", 1}, false, r);
    return r.hash;
  }();
  VariantRun lean;
  run(gas(0.0, "adams", 4000, "auto"), GetParam(), false, lean);
  EXPECT_EQ(lean.hash, ref);
}

INSTANTIATE_TEST_SUITE_P(AllBackends, VariantBitIdentity, testing::ValuesIn(configs()),
                         [](const testing::TestParamInfo<Config>& info) {
                           std::string n = info.param.backend + "_t" + std::to_string(info.param.threads);
                           for (auto& c : n)
                             if (c == ':' || c == '-') c = '_';
                           return n;
                         });
