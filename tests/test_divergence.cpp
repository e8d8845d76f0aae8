// The first-divergence tool (driver/studies/divergence.hpp, bench jamdem_divergence): backends that
// agree give no divergence and the same state_hash as plain runs; a one-ulp change planted
// in copy b (std::nextafter, through DivergenceOptions::perturb_b) is named exactly: its
// step, phase, particle id and field.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "backends/backend.hpp"
#include "driver/studies/divergence.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "driver/base/spawn.hpp"
#include "kernels/state_hash.hpp"
#include "bin_util.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

constexpr std::uint64_t kSteps = 300;

// A small frictional gas that collides from the start: 300 disks at phi = 0.5, speed 1,
// mu = 0.4, walls; the list is rebuilt (and storage reordered) many times in 300 steps.
std::string small_scene(const char* integrator = "adams") {
  return std::string(
             "[particles]\ncount = 300\nphi = 0.5\nspeed = 1.0\nseed = 3\n"
             "[contact]\nmu = 0.4\n[run]\nadams_order = 3\nintegrator = \"") +
         integrator + "\"\nsteps = 300\n";
}

Scene scene_of(const std::string& text) { return parse_scene(text, "<divergence test>", {}); }

std::uint64_t plain_hash(const Scene& sc, const std::string& backend, int threads, std::uint64_t steps) {
  System s;
  build_system(sc, s);
  auto b = test::test_backend(backend, threads);
  for (std::uint64_t k = 0; k < steps; ++k) b->step(s);
  return state_hash(s);
}

bool runs(const std::string& backend, int threads) {
  try {
    make_backend(backend, threads);
    return true;
  } catch (const std::invalid_argument&) {
    return false;
  }
}

// The second backend of the planted tests: simd where this CPU runs it, else omp.
BackendSpec other_backend() { return runs("simd", 1) ? BackendSpec{"simd", 1} : BackendSpec{"omp", 2, 0}; }

// True when storage is no longer in id order (the list rebuilds reordered it), so a
// comparison by slot would name the wrong particle.
bool permuted(const System& s) {
  for (std::size_t i = 0; i < s.p.n; ++i)
    if (s.p.id[i] != i) return true;
  return false;
}

}  // namespace

TEST(Divergence, AgreeingBackendsGiveNoneAndThePlainHash) {
  const Scene sc = scene_of(small_scene());
  const std::uint64_t ref = plain_hash(sc, "scalar", 1, kSteps);
  std::vector<std::pair<BackendSpec, BackendSpec>> pairs = {{{"scalar", 1}, {"omp", 2, 0}}};
  if (runs("simd", 1)) pairs.push_back({{"scalar", 1}, {"simd", 1}});
  if (runs("omp-simd", 3)) pairs.push_back({{"simd", 1}, {"omp-simd", 3, 0}});
  for (const auto& [a, b] : pairs) {
    const Divergence d = find_divergence(sc, a, b, kSteps);
    EXPECT_FALSE(d.found) << format_divergence(d);
    EXPECT_EQ(d.steps_done, kSteps);
    // Stepping with an observer changes no bit: both copies hash as a plain scalar run.
    EXPECT_EQ(hash_hex(d.hash_a), hash_hex(ref)) << a.label();
    EXPECT_EQ(hash_hex(d.hash_b), hash_hex(ref)) << b.label();
    EXPECT_NE(format_divergence(d).find("no divergence in 300 steps"), std::string::npos) << format_divergence(d);
  }
}

TEST(Divergence, AgreeingBackendsVerlet) {
  const Scene sc = scene_of(small_scene("verlet"));
  const Divergence d = find_divergence(sc, {"scalar", 1}, {"omp", 3, 0}, kSteps);
  EXPECT_FALSE(d.found) << format_divergence(d);
  EXPECT_EQ(hash_hex(d.hash_b), hash_hex(plain_hash(sc, "scalar", 1, kSteps)));
}

TEST(Divergence, SceneCollidesRebuildsAndReorders) {
  // The planted tests below rely on this: contacts with u^t, and storage out of id order.
  System s;
  build_system(scene_of(small_scene()), s);
  auto b = make_backend("scalar", 1);
  for (std::uint64_t k = 0; k < 150; ++k) b->step(s);
  EXPECT_GT(s.nl.builds, 5u);
  EXPECT_TRUE(permuted(s));
  std::size_t touching = 0, sliding = 0;
  for (std::size_t k = 0; k < s.nl.size(); ++k) {
    touching += s.nl.active[k];
    sliding += s.nl.active[k] && s.nl.ut[k] != 0.0;
  }
  EXPECT_GT(touching, 20u);
  EXPECT_GT(sliding, 20u);
}

// One ulp up in `field` of particle `id` of copy b after `phase` of `step`; records the
// value before and whether the storage was permuted then.
struct Plant {
  std::uint64_t step;
  StepPhase phase;
  std::uint32_t id;
  std::string field;
  double before = 0, after = 0;
  bool done = false, was_permuted = false;

  DivergenceOptions options(bool every_phase = true) {
    DivergenceOptions o;
    o.every_phase = every_phase;
    o.perturb_b = [this](System& s, std::uint64_t k, StepPhase p) {
      if (k != step || p != phase) return;
      const std::size_t slot = test::slot_of(s, id);
      ASSERT_LT(slot, s.p.n);
      auto& f = *particle_field(s.p, field);
      before = f[slot];
      after = f[slot] = std::nextafter(f[slot], HUGE_VAL);
      was_permuted = permuted(s);
      done = true;
    };
    return o;
  }
};

TEST(Divergence, PlantedUlpInAPositionIsNamedExactly) {
  const Scene sc = scene_of(small_scene());
  for (bool every_phase : {true, false}) {
    Plant pl{150, StepPhase::Correct, 123, "x"};
    const Divergence d = find_divergence(sc, {"scalar", 1}, other_backend(), kSteps, pl.options(every_phase));
    ASSERT_TRUE(pl.done);
    EXPECT_TRUE(pl.was_permuted);  // found by id, not by slot
    ASSERT_TRUE(d.found) << format_divergence(d);
    EXPECT_EQ(d.step, 150u);
    EXPECT_EQ(d.system_step, 149u);
    EXPECT_EQ(d.phase, "correct");
    EXPECT_EQ(d.count, 1u) << format_divergence(d);
    EXPECT_EQ(d.first().field, "x");
    EXPECT_EQ(d.first().id, 123u);
    EXPECT_EQ(d.first().where, "particle 123");
    EXPECT_EQ(d.first().a_bits, std::bit_cast<std::uint64_t>(pl.before));
    EXPECT_EQ(d.first().b_bits, std::bit_cast<std::uint64_t>(pl.after));
    EXPECT_EQ(d.steps_done, 150u);  // stops after the divergent step
    EXPECT_NE(d.hash_a, d.hash_b);
    const std::string text = format_divergence(d);
    EXPECT_NE(text.find("first divergence at step 150"), std::string::npos) << text;
    EXPECT_NE(text.find("particle 123, field x"), std::string::npos) << text;
    char hex[32];
    std::snprintf(hex, sizeof hex, "0x%016llx", static_cast<unsigned long long>(d.first().b_bits));
    EXPECT_NE(text.find(hex), std::string::npos) << text;
  }
}

TEST(Divergence, PlantedUlpInAForceShowsAtTheForcesPhase) {
  const Scene sc = scene_of(small_scene());
  // The particle: the lowest id with a non-zero force at that phase (one in contact).
  std::optional<std::uint32_t> chosen;
  Plant pl{200, StepPhase::Forces, 0, "fx"};
  DivergenceOptions o = pl.options();
  auto plant = o.perturb_b;
  o.perturb_b = [&](System& s, std::uint64_t k, StepPhase p) {
    if (k == pl.step && p == pl.phase) {
      std::uint32_t best = ~0u;
      for (std::size_t i = 0; i < s.p.n; ++i)
        if (s.p.fx[i] != 0.0 && s.p.id[i] < best) best = s.p.id[i];
      chosen = best;
      pl.id = best;
    }
    plant(s, k, p);
  };
  const Divergence d = find_divergence(sc, {"scalar", 1}, other_backend(), kSteps, o);
  ASSERT_TRUE(chosen.has_value());
  ASSERT_TRUE(d.found) << format_divergence(d);
  EXPECT_EQ(d.step, 200u);
  EXPECT_EQ(d.phase, "forces");
  EXPECT_EQ(d.count, 1u) << format_divergence(d);
  EXPECT_EQ(d.first().field, "fx");
  EXPECT_EQ(d.first().id, *chosen);
  EXPECT_EQ(d.first().a_bits, std::bit_cast<std::uint64_t>(pl.before));
  EXPECT_EQ(d.first().b_bits, std::bit_cast<std::uint64_t>(pl.after));

  // Compared only at step ends, the same change is seen after the corrector of that step,
  // in that particle only: its fx, and at most what the corrector made of it (vx, f[n].vx).
  Plant late{200, StepPhase::Forces, *chosen, "fx"};
  const Divergence e = find_divergence(sc, {"scalar", 1}, other_backend(), kSteps, late.options(false));
  ASSERT_TRUE(e.found) << format_divergence(e);
  EXPECT_EQ(e.step, 200u);
  EXPECT_EQ(e.phase, "correct");
  EXPECT_LE(e.count, 3u) << format_divergence(e);
  bool has_fx = false;
  for (const auto& x : e.listed) {
    EXPECT_EQ(x.id, *chosen) << format_divergence(e);
    EXPECT_TRUE(x.field == "fx" || x.field == "vx" || x.field == "f[n].vx") << x.field;
    has_fx = has_fx || x.field == "fx";
  }
  EXPECT_TRUE(has_fx) << format_divergence(e);
}

TEST(Divergence, AForcePlantedBeforeTheEvaluationIsWipedByIt) {
  // The force phase zeroes and recomputes every force: a change made after the list phase
  // is seen there when every phase is compared, and leaves no trace at the step's end.
  const Scene sc = scene_of(small_scene());
  Plant pl{200, StepPhase::List, 42, "fx"};
  const Divergence d = find_divergence(sc, {"scalar", 1}, {"scalar", 1}, kSteps, pl.options(true));
  ASSERT_TRUE(d.found) << format_divergence(d);
  EXPECT_EQ(d.step, 200u);
  EXPECT_EQ(d.phase, "list");
  EXPECT_EQ(d.first().field, "fx");
  EXPECT_EQ(d.first().id, 42u);
  EXPECT_EQ(d.count, 1u);

  Plant quiet{200, StepPhase::List, 42, "fx"};
  const Divergence e = find_divergence(sc, {"scalar", 1}, {"scalar", 1}, kSteps, quiet.options(false));
  EXPECT_TRUE(quiet.done);
  EXPECT_FALSE(e.found) << format_divergence(e);
  EXPECT_EQ(e.hash_a, e.hash_b);
}

TEST(Divergence, PlantedUlpInAPairHistoryIsNamedByItsKey) {
  const Scene sc = scene_of(small_scene());
  std::uint64_t key = 0;
  double before = 0;
  DivergenceOptions o;
  o.perturb_b = [&](System& s, std::uint64_t k, StepPhase p) {
    if (k != 120 || p != StepPhase::Forces) return;
    // the sliding contact with the smallest key
    std::size_t best = s.nl.size();
    for (std::size_t e = 0; e < s.nl.size(); ++e) {
      if (!s.nl.active[e] || s.nl.ut[e] == 0.0) continue;
      const auto ke = pair_key(s.p.id[s.nl.i[e]], s.p.id[s.nl.j[e]]);
      if (best == s.nl.size() || ke < key) best = e, key = ke;
    }
    ASSERT_LT(best, s.nl.size());
    before = s.nl.ut[best];
    s.nl.ut[best] = std::nextafter(before, HUGE_VAL);
  };
  const Divergence d = find_divergence(sc, {"scalar", 1}, other_backend(), kSteps, o);
  ASSERT_TRUE(d.found) << format_divergence(d);
  EXPECT_EQ(d.step, 120u);
  EXPECT_EQ(d.phase, "forces");
  EXPECT_EQ(d.count, 1u) << format_divergence(d);
  EXPECT_EQ(d.first().field, "ut");
  EXPECT_EQ(d.first().key, key);
  EXPECT_EQ(d.first().id, static_cast<std::uint32_t>(key >> 32));
  EXPECT_EQ(d.first().where,
            "pair " + std::to_string(key >> 32) + "-" + std::to_string(static_cast<std::uint32_t>(key)));
  EXPECT_EQ(d.first().a, before);
  EXPECT_EQ(d.first().b_bits, std::bit_cast<std::uint64_t>(before) + (before > 0 ? 1 : -1));
}

TEST(Divergence, PlantedUlpInTheStartEvaluationAndInVerlet) {
  // Step 1 begins with the start-up evaluation; Verlet has its own phase names.
  const Scene adams = scene_of(small_scene());
  Plant st{1, StepPhase::Start, 7, "tq"};
  const Divergence d = find_divergence(adams, {"scalar", 1}, {"omp", 2, 0}, 20, st.options());
  ASSERT_TRUE(d.found) << format_divergence(d);
  EXPECT_EQ(d.step, 1u);
  EXPECT_EQ(d.phase, "start");
  EXPECT_EQ(d.first().field, "tq");
  EXPECT_EQ(d.first().id, 7u);

  const Scene verlet = scene_of(small_scene("verlet"));
  Plant kd{60, StepPhase::KickDrift, 250, "vy"};
  const Divergence e = find_divergence(verlet, {"scalar", 1}, {"omp", 2, 0}, kSteps, kd.options());
  ASSERT_TRUE(e.found) << format_divergence(e);
  EXPECT_EQ(e.step, 60u);
  EXPECT_EQ(e.phase, "kick-drift");
  EXPECT_EQ(e.count, 1u);
  EXPECT_EQ(e.first().field, "vy");
  EXPECT_EQ(e.first().id, 250u);
}

TEST(Divergence, CompareStatesMatchesById) {
  // The same state in another storage order is no difference of any value, only of "slot".
  System a;
  build_system(scene_of(small_scene()), a);
  auto b = make_backend("scalar", 1);
  for (int k = 0; k < 50; ++k) b->step(a);
  System c = a;
  EXPECT_TRUE(compare_states(a, c, 8).empty());
  std::swap(c.p.x[3], c.p.x[4]);
  std::size_t count = 0;
  auto diffs = compare_states(a, c, 8, &count);
  ASSERT_EQ(count, 2u);
  EXPECT_EQ(diffs[0].field, "x");
  EXPECT_EQ(diffs[0].id, std::min(a.p.id[3], a.p.id[4]));
}

TEST(Divergence, BackendSpecs) {
  auto spec = [](const char* t) { return parse_backend_spec(t); };
  EXPECT_EQ(spec("scalar").name, "scalar");
  EXPECT_EQ(spec("scalar").threads, 1);
  EXPECT_EQ(spec("omp:2").name, "omp");
  EXPECT_EQ(spec("omp:2").threads, 2);
  EXPECT_EQ(spec("simd:avx2").name, "simd:avx2");
  EXPECT_EQ(spec("simd:avx2").threads, 1);
  EXPECT_EQ(spec("omp-simd:avx512:3").name, "omp-simd:avx512");
  EXPECT_EQ(spec("omp-simd:avx512:3").threads, 3);
  EXPECT_EQ(spec("omp:2").label(), "omp x2");
  EXPECT_THROW(spec(""), InputError);
  EXPECT_THROW(spec(":2"), InputError);
  EXPECT_THROW(spec("omp:0"), InputError);
  EXPECT_THROW(spec("omp:99999"), InputError);
  EXPECT_THROW(find_divergence(scene_of(small_scene()), spec("nonesuch"), spec("scalar"), 1), std::invalid_argument);
}

TEST(Divergence, CommandLine) {
  test::TempDir dir("divergence");
  const std::string scene = dir.file("gas.toml", small_scene());
  auto run = [&](std::vector<std::string> args) {
    args.insert(args.begin(), JAMDEM_DIVERGENCE_BIN);
    args.insert(args.end(), {"--parallel-min", "0"});  // small systems through the threaded code too
    const auto c =
        run_child(args, {dir.path().string(), (dir.path() / "out.txt").string(), (dir.path() / "err.txt").string()});
    test::Result r;
    r.rc = c.started && c.signal == 0 ? c.exit_code : -1;
    r.out = test::slurp(dir.path() / "out.txt");
    r.err = test::slurp(dir.path() / "err.txt");
    return r;
  };
  auto none = run({scene, "--a", "scalar", "--b", "omp:2", "--steps", "100"});
  EXPECT_EQ(none.rc, 0) << none.out << none.err;
  EXPECT_NE(none.out.find("no divergence in 100 steps"), std::string::npos) << none.out;

  auto planted = run({scene, "--a", "scalar", "--b", "omp:2", "--plant-ulp", "80:forces:17:fy"});
  EXPECT_EQ(planted.rc, 1) << planted.out << planted.err;
  EXPECT_NE(planted.out.find(
                "first divergence at step 80 (System::step 79 -> 80), after phase forces: particle 17, field fy"),
            std::string::npos)
      << planted.out;

  auto end_only = run({scene, "--a", "scalar", "--b", "scalar", "--end-of-step", "--plant-ulp", "80:forces:17:fy"});
  EXPECT_EQ(end_only.rc, 1) << end_only.out << end_only.err;
  EXPECT_NE(end_only.out.find("first divergence at step 80"), std::string::npos) << end_only.out;
  EXPECT_NE(end_only.out.find("after phase correct"), std::string::npos) << end_only.out;

  for (const std::vector<std::string>& bad : std::vector<std::vector<std::string>>{
           {scene, "--a", "nonesuch", "--b", "scalar"},
           {scene, "--a", "scalar", "--b", "scalar:2"},  // scalar runs on one thread
           {scene, "--a", "scalar"},
           {scene, "--a", "scalar", "--b", "omp:0"},
           {scene, "--a", "scalar", "--b", "scalar", "--steps", "0"},
           {scene, "--a", "scalar", "--b", "scalar", "--plant-ulp", "10:forces:17:diameter"},
           {scene, "--a", "scalar", "--b", "scalar", "--plant-ulp", "10:kick:17:x"},
           {scene, "--a", "scalar", "--b", "scalar", "--plant-ulp", "10:forces:5000:x"},
           {scene, "--a", "scalar", "--b", "scalar", "--steps", "5", "--plant-ulp", "10:forces:1:x"},
           {(dir.path() / "missing.toml").string(), "--a", "scalar", "--b", "scalar"},
           {scene, "--a", "scalar", "--b", "scalar", "--set", "contact.mu=-1"}}) {
    auto r = run(bad);
    std::string line;
    for (const auto& w : bad) line += w + " ";
    EXPECT_EQ(r.rc, 2) << line << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find("error"), std::string::npos) << line << "\n" << r.err;
  }
}
