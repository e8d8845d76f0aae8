// jamdem_bench: Google Benchmark timings of the step, its phases and the reference kernels,
// on a dense frictional packing (phi = 0.84, mu = 0.4, contacts with tangential history).
//
// Benchmark names (filter with --benchmark_filter=REGEX; /N:1000/ selects one size):
//   <backend>/<phase>/N:<n>  one phase of Backend::step, or the whole step, for every
//                            backend that list_backends() reports as compiled. A new
//                            backend needs no change here (see register_backend).
//   ref/<kernel>/N:<n>       the reference per-range kernels (kernels/*.hpp) over the full
//                            range, as the scalar backend runs them: the time breakdown.
//   history/<design>/N:<n>   the tangential-history design choice (docs/performance.md):
//                            (a) u^t beside the list, migrated through the hash at rebuilds;
//                            (b) every active contact looked up in the hash every step.
// Every benchmark reports items_per_second and particle_steps_per_second (particles handled
// per second: for a phase, the throughput the step would have if it were only that phase),
// except history/b_*, whose items are hash lookups (one per active contact).
//
// The dense state: a scene with particles.placement = "lattice" at phi = 0.84 (overlapping
// square lattice, bidisperse 1 : 1/1.4), relaxed for kRelaxSteps steps of the Adams method
// with the scalar backend, so that contacts and their u^t exist. It is prepared once per N,
// cached, and copied (untimed) before each benchmark run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <type_traits>
#include <vector>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/step_kernels.hpp"
#include "kernels/system.hpp"

namespace {

using namespace jamdem;

constexpr std::uint64_t kRelaxSteps = 400;
constexpr std::int64_t kSizes[] = {1000, 10000, 100000, 1000000};

// Every benchmark: real time (a threaded backend's work is wall-clock), microseconds, one
// argument N, and a "min" aggregate beside mean/median/stddev (the least disturbed run on a
// shared machine).
void configure(benchmark::internal::Benchmark* bm) {
  bm->ArgName("N")->UseRealTime()->Unit(benchmark::kMicrosecond);
  bm->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
  for (auto n : kSizes) bm->Arg(n);
}

// ---- the prepared dense state ----

// The paper's bidisperse disks, or one size (the monodisperse kernel variant).
std::string dense_scene_toml(std::size_t n, std::uint64_t seed, bool one_size = false) {
  return "[particles]\n"
         "count = " +
         std::to_string(n) +
         "\n"
         "phi = 0.84\n"
         "placement = \"lattice\"\n" +
         std::string(one_size ? "diameters = [1.0]\n"
                              : "diameters = [1.0, 0.7142857142857143]\nfractions = [0.5, 0.5]\n") +
         "seed = " + std::to_string(seed) +
         "\n"
         "speed = 0.0\n"
         "\n[contact]\n"
         "kn = 1.0\nkt = 0.1\neta_n = 0.35\neta_t = 0.35\nmu = 0.4\nslip = \"literal\"\n"
         "\n[run]\n"
         "dt = 0.022\nintegrator = \"adams\"\nadams_order = 3\nskin = 0.3\nreorder_every = 1\n";
}

// System is copyable (ContactHistory copies its live entries).
template <class S>
void copy_state(const S& src, S& dst) {
  dst = src;
}

std::size_t count_active_pairs(const System& s) {
  std::size_t c = 0;
  for (auto a : s.nl.active) c += a;
  return c;
}

std::size_t count_wall_contacts(const System& s) {
  std::size_t c = 0;
  for (const auto& w : s.wall.active)
    for (std::size_t i = 0; i < s.p.n; ++i) c += w[i];
  return c;
}

const System& prepared(std::size_t n, std::uint64_t seed = 1, bool one_size = false) {
  static std::map<std::tuple<std::size_t, std::uint64_t, bool>, std::unique_ptr<System>> cache;
  auto& slot = cache[{n, seed, one_size}];
  if (!slot) {
    slot = std::make_unique<System>();
    const Scene sc = parse_scene(
        dense_scene_toml(n, seed, one_size),
        "<bench dense N=" + std::to_string(n) + " seed=" + std::to_string(seed) + (one_size ? " one size" : "") + ">",
        {});
    build_system(sc, *slot);
    auto b = make_backend("scalar", 1);
    for (std::uint64_t k = 0; k < kRelaxSteps; ++k) b->step(*slot);
    const System& s = *slot;
    const auto contacts = count_active_pairs(s);
    std::fprintf(stderr,
                 "jamdem_bench: dense state N=%zu seed=%llu: box %.3f, %llu steps, %zu list pairs, "
                 "%zu pair contacts (z = %.2f), %zu wall contacts, %llu list builds\n",
                 s.p.n, static_cast<unsigned long long>(seed), s.box.width(), static_cast<unsigned long long>(s.step),
                 s.nl.size(), contacts, 2.0 * static_cast<double>(contacts) / static_cast<double>(s.p.n),
                 count_wall_contacts(s), static_cast<unsigned long long>(s.nl.builds));
  }
  return *slot;
}

// Context counters and throughput, common to every benchmark.
void report(benchmark::State& st, const System& s, std::int64_t items_per_iteration) {
  const auto items = static_cast<std::int64_t>(st.iterations()) * items_per_iteration;
  st.SetItemsProcessed(items);
  st.counters["particle_steps_per_second"] = benchmark::Counter(
      static_cast<double>(st.iterations()) * static_cast<double>(s.p.n), benchmark::Counter::kIsRate);
  st.counters["list_pairs"] = static_cast<double>(s.nl.size());
  st.counters["contacts"] = static_cast<double>(count_active_pairs(s));
}

// ---- phases of a backend ----
// Backend's phases are protected (step() fixes their order). A pointer to an inherited
// protected member formed through a derived class is well-formed C++ and may be applied to
// any Backend, which lets the benchmark time each phase of every backend as it is
// implemented there, without widening the engine's interface.
struct Phases : Backend {
  static void run_forces(Backend& b, System& s, bool advance) { (b.*(&Phases::forces))(s, advance); }
  static void run_build_list(Backend& b, System& s) { (b.*(&Phases::build_list))(s); }
  static double run_max_displacement2(Backend& b, const System& s) { return (b.*(&Phases::max_displacement2))(s); }
  static void run_adams_predict(Backend& b, System& s, int m) { (b.*(&Phases::adams_predict))(s, m); }
  static void run_adams_correct(Backend& b, System& s, int m, int slot) { (b.*(&Phases::adams_correct))(s, m, slot); }
  static void run_adams_correct_predict(Backend& b, System& s, int m, int slot) {
    (b.*(&Phases::adams_correct_predict))(s, m, slot);
  }
  static void run_verlet_first(Backend& b, System& s) { (b.*(&Phases::verlet_first))(s); }
  static void run_verlet_second(Backend& b, System& s) { (b.*(&Phases::verlet_second))(s); }
};

enum class Phase {
  StepAdams,
  StepVerlet,
  StepDefault,
  Rebuild,
  Forces,
  AdamsPredictCorrect,
  AdamsAhead,
  VerletKicks,
  MaxDisplacement
};

void BM_backend(benchmark::State& st, std::string name, int threads, Phase phase) {
  const auto n = static_cast<std::size_t>(st.range(0));
  System s;
  copy_state(prepared(n), s);
  auto b = make_backend(name, threads);
  const std::uint64_t builds0 = s.nl.builds;
  switch (phase) {
    case Phase::StepAdams:
      for (auto _ : st) b->step(s);
      break;
    case Phase::StepVerlet:
      // The same state integrated by velocity Verlet (LAMMPS's integrator): one untimed
      // start-up step evaluates the forces Verlet's first kick needs.
      s.integ.kind = IntegratorKind::Verlet;
      s.integ.restart();
      b->step(s);
      for (auto _ : st) b->step(s);
      break;
    case Phase::StepDefault: {
      // The same state integrated as the default scene integrates (the default job's step:
      // Adams of its order, adams-1 today); one untimed step restarts the history.
      const Scene def = load_scene_or_default("", {});
      s.integ.kind = def.integrator;
      s.integ.order = def.adams_order;
      s.integ.resize(s.p.n);
      b->step(s);
      for (auto _ : st) b->step(s);
      break;
    }
    case Phase::Rebuild:
      // One untimed build first: the backends keep their buffers between builds, and the
      // first one pays for allocating and paging them in (at N = 1e6, most of a 1 s call).
      b->rebuild(s);
      for (auto _ : st) b->rebuild(s);
      break;
    case Phase::Forces:
      for (auto _ : st) Phases::run_forces(*b, s, true);
      break;
    case Phase::AdamsPredictCorrect: {
      // Forces are left as they are: the integrator's cost does not depend on them.
      const int m = s.integ.order;
      for (auto _ : st) {
        Phases::run_adams_predict(*b, s, m);
        const int new_slot = (s.integ.head + 1) % s.integ.order;
        Phases::run_adams_correct(*b, s, m, new_slot);
        s.integ.head = new_slot;
      }
      break;
    }
    case Phase::AdamsAhead: {
      // What a step of Adams at its full order costs in the integrator: the corrector that
      // also predicts the next step (the next step's predictor phase exchanges buffers).
      const int m = s.integ.order;
      for (auto _ : st) {
        const int new_slot = (s.integ.head + 1) % s.integ.order;
        Phases::run_adams_correct_predict(*b, s, m, new_slot);
        s.integ.head = new_slot;
      }
      break;
    }
    case Phase::VerletKicks:
      for (auto _ : st) {
        Phases::run_verlet_first(*b, s);
        Phases::run_verlet_second(*b, s);
      }
      break;
    case Phase::MaxDisplacement:
      for (auto _ : st) benchmark::DoNotOptimize(Phases::run_max_displacement2(*b, s));
      break;
  }
  report(st, s, static_cast<std::int64_t>(n));
  if (phase == Phase::StepAdams || phase == Phase::StepVerlet || phase == Phase::StepDefault)
    st.counters["list_builds_per_step"] =
        static_cast<double>(s.nl.builds - builds0) / static_cast<double>(st.iterations());
}

// One registration per compiled backend: adding "simd" or "omp" to list_backends() and
// make_backend() is all it takes to benchmark it.
void register_backend(const std::string& name, int threads) {
  const struct {
    const char* label;
    Phase phase;
  } phases[] = {
      {"step", Phase::StepAdams},
      {"step_verlet", Phase::StepVerlet},
      {"step_default", Phase::StepDefault},
      {"rebuild", Phase::Rebuild},
      {"forces", Phase::Forces},
      {"adams_predict_correct", Phase::AdamsPredictCorrect},
      {"adams_ahead", Phase::AdamsAhead},
      {"verlet_kicks", Phase::VerletKicks},
      {"max_displacement", Phase::MaxDisplacement},
  };
  for (const auto& ph : phases) {
    const std::string label = name + "/t" + std::to_string(threads) + "/" + ph.label;
    configure(benchmark::RegisterBenchmark(label.c_str(), BM_backend, name, threads, ph.phase));
  }
}

// ---- reference kernels (the scalar backend's phases, split further) ----

enum class Kernel {
  CellGridBuild,
  ReorderByCell,
  CollectHistory,
  BuildPairs,
  RestoreHistory,
  ZeroForces,
  PairForces,
  WallForces,
  ContactForces,
  AdamsPredict,
  AdamsCorrect,
  AdamsPredictLiteralM,
  AdamsCorrectLiteralM,
  VerletKickDrift,
  VerletKick,
  MaxDisplacement,
};

// The same Adams kernels called with the order as a compile-time constant (the prepared
// state uses order 3). Before the kernels dispatched on m (with_order) this was the what-if
// that exposed the cost of a run-time m; now it checks that the dispatch costs nothing
// (these rows should equal ref/adams_predict and ref/adams_correct).
template <int M>
[[gnu::noinline]] void adams_predict_literal(System& s) {
  kernels::adams_predict_range(s, 0, s.p.n, M);
}
template <int M>
[[gnu::noinline]] void adams_correct_literal(System& s, int new_slot) {
  kernels::adams_correct_range(s, 0, s.p.n, M, new_slot);
}

void BM_kernel(benchmark::State& st, Kernel kernel) {
  const auto n = static_cast<std::size_t>(st.range(0));
  System s;
  copy_state(prepared(n), s);
  const int m = s.integ.order;
  const std::size_t np = s.nl.size();
  switch (kernel) {
    case Kernel::CellGridBuild:
      for (auto _ : st) {
        s.grid.build(s.p, s.box, s.list_cutoff());
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::ReorderByCell:
      // The storage is already in cell order (the last build reordered it), as at a real
      // rebuild where few particles changed cell: the permutation is close to identity.
      for (auto _ : st) {
        reorder_by_cell(s);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::CollectHistory:
      for (auto _ : st) {
        collect_history(s);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::BuildPairs:
      for (auto _ : st) {
        build_pairs(s);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::RestoreHistory:
      collect_history(s);
      for (auto _ : st) {
        restore_history(s);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::ZeroForces:
      for (auto _ : st) {
        kernels::zero_forces(s, 0, s.p.n);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::PairForces:
      for (auto _ : st) {
        kernels::pair_forces_scatter<true>(s, 0, np);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::WallForces:
      for (auto _ : st) {
        kernels::wall_forces<true>(s, 0, s.p.n);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::ContactForces:
      for (auto _ : st) {
        kernels::zero_forces(s, 0, s.p.n);
        kernels::pair_forces_scatter<true>(s, 0, np);
        kernels::wall_forces<true>(s, 0, s.p.n);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::AdamsPredict:
      // Repeated prediction (y0 <- y, y <- AB prediction): the state drifts, the cost does not.
      for (auto _ : st) {
        kernels::adams_predict_range(s, 0, s.p.n, m);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::AdamsCorrect: {
      const int new_slot = (s.integ.head + 1) % s.integ.order;
      kernels::adams_predict_range(s, 0, s.p.n, m);
      for (auto _ : st) {
        kernels::adams_correct_range(s, 0, s.p.n, m, new_slot);
        benchmark::ClobberMemory();
      }
      break;
    }
    case Kernel::AdamsPredictLiteralM:
      if (m != 3) st.SkipWithError("the prepared state is not of Adams order 3");
      for (auto _ : st) {
        adams_predict_literal<3>(s);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::AdamsCorrectLiteralM: {
      if (m != 3) st.SkipWithError("the prepared state is not of Adams order 3");
      const int new_slot = (s.integ.head + 1) % s.integ.order;
      adams_predict_literal<3>(s);
      for (auto _ : st) {
        adams_correct_literal<3>(s, new_slot);
        benchmark::ClobberMemory();
      }
      break;
    }
    case Kernel::VerletKickDrift:
      for (auto _ : st) {
        kernels::verlet_kick_drift(s, 0, s.p.n);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::VerletKick:
      for (auto _ : st) {
        kernels::verlet_kick(s, 0, s.p.n);
        benchmark::ClobberMemory();
      }
      break;
    case Kernel::MaxDisplacement:
      for (auto _ : st) benchmark::DoNotOptimize(max_displacement2(s));
      break;
  }
  report(st, s, static_cast<std::int64_t>(n));
}

// The list build over kStates different dense states in turn (seeds 1..kStates). With one
// small state repeated, the branch predictor learns the outcome of every distance test and
// ref/build_pairs at N = 1000 looks several times faster than it is at a real rebuild, which
// meets a state it has not seen; this variant shows the size of that effect.
constexpr std::uint64_t kStates = 8;
void BM_build_pairs_rotating(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0));
  std::vector<std::unique_ptr<System>> v;
  for (std::uint64_t seed = 1; seed <= kStates; ++seed) {
    v.push_back(std::make_unique<System>());
    copy_state(prepared(n, seed), *v.back());
  }
  std::size_t k = 0;
  for (auto _ : st) {
    build_pairs(*v[k]);
    benchmark::ClobberMemory();
    k = (k + 1) % v.size();
  }
  report(st, *v[0], static_cast<std::int64_t>(n));
}

// ---- the history design choice ----
// (b) as the design would run it: before the pair kernel, every active contact's u^t is
// read from the hash by its id key; the kernel then uses it. The lookup is ContactHistory::
// find in list order, the value lands beside the list (standing in for the kernel's use).
// ContactHistory has no in-place update, so the write-back that (b) also needs is not
// timed: it would store into the slot the find just loaded (same cache line), so this is a
// lower bound on what (b) adds per step. The hash holds exactly the active contacts
// (collect_history just before), at the load factor the engine sizes it to.
void BM_history_lookup(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0));
  System s;
  copy_state(prepared(n), s);
  collect_history(s);
  const std::size_t np = s.nl.size();
  std::size_t found = 0;
  for (auto _ : st) {
    found = 0;
    for (std::size_t k = 0; k < np; ++k) {
      if (!s.nl.active[k]) continue;
      double u;
      if (s.history.find(pair_key(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]), u)) {
        s.nl.ut[k] = u;
        ++found;
      }
    }
    benchmark::ClobberMemory();
  }
  const auto contacts = static_cast<std::int64_t>(count_active_pairs(s));
  if (found != static_cast<std::size_t>(contacts)) st.SkipWithError("history lookup missed a contact");
  report(st, s, contacts);
  st.counters["hash_capacity"] = static_cast<double>(s.history.capacity());
  st.counters["hash_load"] = static_cast<double>(s.history.size()) / static_cast<double>(s.history.capacity());
}

// (a) what the current design pays, once per list build: active u^t into the hash and back
// out beside the new list (collect_history + restore_history; the list build itself is
// common to both designs).
void BM_history_migrate(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0));
  System s;
  copy_state(prepared(n), s);
  for (auto _ : st) {
    collect_history(s);
    restore_history(s);
    benchmark::ClobberMemory();
  }
  report(st, s, static_cast<std::int64_t>(n));
}

void register_reference() {
  const struct {
    const char* label;
    Kernel kernel;
  } kernels_[] = {
      {"cell_grid_build", Kernel::CellGridBuild},
      {"reorder_by_cell", Kernel::ReorderByCell},
      {"collect_history", Kernel::CollectHistory},
      {"build_pairs", Kernel::BuildPairs},
      {"restore_history", Kernel::RestoreHistory},
      {"zero_forces", Kernel::ZeroForces},
      {"pair_forces", Kernel::PairForces},
      {"wall_forces", Kernel::WallForces},
      {"contact_forces", Kernel::ContactForces},
      {"adams_predict", Kernel::AdamsPredict},
      {"adams_correct", Kernel::AdamsCorrect},
      {"adams_predict_literal_m3", Kernel::AdamsPredictLiteralM},
      {"adams_correct_literal_m3", Kernel::AdamsCorrectLiteralM},
      {"verlet_kick_drift", Kernel::VerletKickDrift},
      {"verlet_kick", Kernel::VerletKick},
      {"max_displacement", Kernel::MaxDisplacement},
  };
  for (const auto& k : kernels_) {
    configure(benchmark::RegisterBenchmark((std::string("ref/") + k.label).c_str(), BM_kernel, k.kernel));
  }
  auto* rot = benchmark::RegisterBenchmark("ref/build_pairs_8_states", BM_build_pairs_rotating);
  rot->ArgName("N")->UseRealTime()->Unit(benchmark::kMicrosecond)->Arg(1000);
  rot->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
  configure(benchmark::RegisterBenchmark("history/a_migrate_per_build", BM_history_migrate));
  configure(benchmark::RegisterBenchmark("history/b_lookup_per_step", BM_history_lookup));
}

}  // namespace

// ---- kernel variants (kernels/variant.hpp) ----
// A relaxed dense state with a changed law, stepped by one backend with the kernel variant
// named `mode`: the leanest variant for the state (choose_variant) with the features the
// name does not leave out switched back on, so one state is timed with each feature left
// out in turn (switching a feature on is always valid: general is every feature). Scenes:
//   mu0           bidisperse, mu = 0, spins stopped (a scene started at rest)
//   mu0_eta0      the same with eta_n = 0 (no velocity in the contact kernels)
//   mono          one size, mu = 0.4, spins kept (no diameter fetch)
//   mono_mu0_eta0 one size, mu = 0, eta_n = 0, spins stopped: every feature can go
KernelVariant variant_named(const System& s, const std::string& mode) {
  KernelVariant v = choose_variant(s, mode == "general");
  auto leaves_out = [&mode](const char* part) { return mode.find(part) != std::string::npos; };
  if (!leaves_out("frictionless")) v.friction = true;
  if (!leaves_out("norotation")) v.rotation = true;
  if (!leaves_out("undamped")) v.damping = true;
  if (!leaves_out("monodisperse")) v.polydisperse = true;
  return v;
}

void BM_variant(benchmark::State& st, std::string backend, int threads, std::string scene, std::string mode) {
  const auto n = static_cast<std::size_t>(st.range(0));
  const bool one_size = scene.rfind("mono", 0) == 0;
  System s;
  copy_state(prepared(n, 1, one_size), s);
  if (scene != "mono") {
    s.law.mu = 0.0;
    for (std::size_t i = 0; i < s.p.n; ++i) s.p.omega[i] = 0.0;
    s.integ.drop_prediction();  // the spins were written between steps
  }
  if (scene.ends_with("eta0")) s.law.eta_n = 0.0;
  apply_variant(s, variant_named(s, mode));
  if (s.variant.name() != mode) {
    st.SkipWithError(("variant " + s.variant.name() + " instead of " + mode).c_str());
    return;
  }
  auto b = make_backend(backend, threads);
  b->step(s);  // untimed: the first step after the change of law
  for (auto _ : st) b->step(s);
  report(st, s, static_cast<std::int64_t>(n));
}

void register_variants() {
  const std::vector<std::pair<std::string, std::vector<std::string>>> scenes{
      {"mu0", {"general", "frictionless", "frictionless-norotation"}},
      {"mu0_eta0", {"general", "frictionless-norotation", "frictionless-norotation-undamped"}},
      {"mono", {"general", "monodisperse"}},
      {"mono_mu0_eta0",
       {"general", "frictionless-norotation", "frictionless-norotation-undamped",
        "frictionless-norotation-undamped-monodisperse"}}};
  for (const auto& [name, threads] : std::vector<std::pair<std::string, int>>{
           {"scalar", 1}, {"simd:avx512", 1}, {"omp-simd:avx512", 2}, {"simd:avx2", 1}}) {
    try {
      (void)make_backend(name, threads);
    } catch (const std::exception&) {
      continue;
    }
    for (const auto& [scene, modes] : scenes)
      for (const auto& mode : modes) {
        const std::string label = "variant/" + name + "/t" + std::to_string(threads) + "/" + scene + "_" + mode;
        auto* bm = benchmark::RegisterBenchmark(label.c_str(), BM_variant, name, threads, scene, mode);
        bm->ArgName("N")->UseRealTime()->Unit(benchmark::kMicrosecond)->Arg(1000)->Arg(100000);
        bm->ComputeStatistics("min",
                              [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
      }
  }
}

int main(int argc, char** argv) {
  const unsigned hw = std::thread::hardware_concurrency();
  // Every compiled backend at 1 thread and at all hardware threads where it takes them, and
  // both instruction sets of the SIMD backends; what this CPU or build cannot run is skipped.
  for (const auto& info : list_backends()) {
    if (!info.compiled || info.name == "auto") continue;  // auto is one of the others
    std::vector<std::string> names{info.name};
    if (info.name == "simd" || info.name == "omp-simd") names = {info.name + ":avx512", info.name + ":avx2"};
    for (const auto& name : names) {
      std::vector<int> counts{1};
      if (hw > 1) counts.push_back(static_cast<int>(hw));
      for (int threads : counts) {
        try {
          (void)make_backend(name, threads);
        } catch (const std::exception& e) {
          if (threads == 1)  // (one-thread backends refusing more threads are expected)
            std::fprintf(stderr, "jamdem_bench: skipping %s: %s\n", name.c_str(), e.what());
          continue;
        }
        register_backend(name, threads);
      }
    }
  }
  register_reference();
  register_variants();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
