#include "backends/backend.hpp"

#include "backends/lanes/lane_kernels.hpp"

#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>

namespace jamdem {

std::unique_ptr<Backend> make_scalar_backend();
std::unique_ptr<Backend> make_parallel_backend(const std::string& name, const LaneKernels& k, int threads,
                                               const BackendOptions& options);

void Backend::rebuild(System& s) {
  s.integ.drop_prediction();  // storage may be reordered
  if (s.p.n == 0) {
    s.nl.i.clear();
    s.nl.j.clear();
    s.nl.ut.clear();
    s.nl.active.clear();
    ++s.nl.builds;
    return;
  }
  if (s.variant.periodic != s.box.periodic_any())
    throw std::logic_error("the kernel variant's periodic flag does not match the box (choose_variant sets it)");
  wrap_into_box(s);  // periodic axes: centres back into the box before the build
  build_list(s);
}

void Backend::ensure_list(System& s) {
  const double half = 0.5 * s.nl.skin;
  if (s.nl.builds == 0 || !(max_displacement2(s) <= half * half)) rebuild(s);
}

const char* phase_name(StepPhase p) {
  switch (p) {
    case StepPhase::Start:
      return "start";
    case StepPhase::Predict:
      return "predict";
    case StepPhase::KickDrift:
      return "kick-drift";
    case StepPhase::List:
      return "list";
    case StepPhase::Forces:
      return "forces";
    case StepPhase::Correct:
      return "correct";
    case StepPhase::Kick:
      return "kick";
  }
  return "?";
}

namespace {

AlignedVector<double>& quantity_array(Particles& p, int q) {
  AlignedVector<double>* a[kNumQuantities] = {&p.x, &p.y, &p.theta, &p.vx, &p.vy, &p.omega};
  return *a[q];
}
bool integrated(const System& s, int q) { return s.variant.rotation || !kQuantityArrays[q].rotational; }

// JAMDEM_VERIFY_PREDICTION set: every prediction a step takes over from the last one is
// first compared, bit for bit, with the predictor pass's result (the test suite runs the
// protocols so, to catch a writer of the state that does not drop the prediction).
bool& prediction_check() {
  static bool on = std::getenv("JAMDEM_VERIFY_PREDICTION") != nullptr;
  return on;
}
bool verify_predictions() { return prediction_check(); }
void check_prediction(System& s, int m) {
  const IntegratorState& in = s.integ;
  for (int q = 0; q < kNumQuantities; ++q) {
    if (!integrated(s, q)) continue;
    const AlignedVector<double>& y = quantity_array(s.p, q);
    for (std::size_t i = 0; i < s.p.n; ++i) {
      double f[kMaxAdamsOrder] = {};
      for (int j = 0; j < m; ++j) f[j] = in.hist[q][in.ring_slot(j)][i];
      const double want = adams_predict(m, in.dt, y[i], f);
      if (std::memcmp(&want, &in.pred[q][i], sizeof want) != 0)
        throw std::logic_error("stale Adams prediction at step " + std::to_string(s.step) + " (quantity " +
                               std::to_string(q) + ", slot " + std::to_string(i) +
                               "): the state was written between steps without IntegratorState::drop_prediction()");
    }
  }
}

// The prediction the last step made is this step's: nothing has dropped it, the step,
// dt and order are the ones it was made for, and its buffers can change places with the
// state's.
bool prediction_holds(System& s, int m) {
  const IntegratorState& in = s.integ;
  if (!in.pred_valid || in.pred_step != s.step || in.pred_dt != in.dt || in.pred_order != m || m != in.order)
    return false;
  for (int q = 0; q < kNumQuantities; ++q) {
    const std::size_t size = quantity_array(s.p, q).size();
    if (integrated(s, q) && (in.y0[q].size() != size || in.pred[q].size() != size)) return false;
  }
  return true;
}

}  // namespace

void set_prediction_check(bool on) { prediction_check() = on; }

void Backend::predict(System& s, int m) {
  IntegratorState& in = s.integ;
  if (prediction_holds(s, m)) {
    if (verify_predictions()) check_prediction(s, m);
    // y0 <- y_n, y <- y_p: the buffers change places (the third one is free until the next
    // correction writes the prediction after this step).
    for (int q = 0; q < kNumQuantities; ++q) {
      if (!integrated(s, q)) continue;
      AlignedVector<double>& y = quantity_array(s.p, q);
      std::swap(in.y0[q], y);
      std::swap(y, in.pred[q]);
    }
  } else {
    adams_predict(s, m);
  }
  in.drop_prediction();
}

void Backend::step(System& s) { step(s, nullptr); }

void Backend::step(System& s, StepObserver* observer) {
  auto seen = [&](StepPhase p) {
    if (observer) observer->after(p, s);
  };
  IntegratorState& in = s.integ;
  if (in.needs_start) {
    // Forces at the current state without advancing u^t: Verlet's first kick needs them,
    // Adams needs f_n to start its history.
    ensure_list(s);
    forces(s, false);
    if (in.kind == IntegratorKind::Adams) {
      in.head = 0;
      adams_store(s, 0);
      in.count = 1;
    }
    in.needs_start = false;
    seen(StepPhase::Start);
  }
  if (in.kind == IntegratorKind::Verlet) {
    in.drop_prediction();
    verlet_first(s);
    seen(StepPhase::KickDrift);
    ensure_list(s);
    seen(StepPhase::List);
    forces(s, true);
    seen(StepPhase::Forces);
    verlet_second(s);
    seen(StepPhase::Kick);
  } else {
    const int m = in.count < in.order ? in.count : in.order;
    predict(s, m);
    seen(StepPhase::Predict);
    ensure_list(s);
    seen(StepPhase::List);
    forces(s, true);
    seen(StepPhase::Forces);
    const int new_slot = (in.head + 1) % in.order;
    // At the full order the next step predicts with the same m from this ring: the corrector
    // makes that prediction too. Not with an observer, which may change the state after
    // this phase.
    const bool ahead = observer == nullptr && m == in.order;
    if (ahead) {
      for (int q = 0; q < kNumQuantities; ++q)  // sized at the first use (a loaded state has none)
        if (in.pred[q].size() != in.y0[q].size()) in.pred[q].assign(in.y0[q].size(), 0.0);
      adams_correct_predict(s, m, new_slot);
    } else {
      adams_correct(s, m, new_slot);
    }
    in.head = new_slot;
    if (in.count < in.order) ++in.count;
    if (ahead) {
      in.pred_valid = true;
      in.pred_step = s.step + 1;
      in.pred_dt = in.dt;
      in.pred_order = m;
    }
    seen(StepPhase::Correct);
  }
  ++s.step;
}

namespace {

#if JAMDEM_HAVE_SIMD
constexpr bool kHaveSimd = true;
#else
constexpr bool kHaveSimd = false;
const LaneKernels* lane_kernels_avx2() { return nullptr; }
const LaneKernels* lane_kernels_avx512() { return nullptr; }
#endif

bool cpu_has_avx512() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd");
}
bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}

// The lane kernels for an ISA request: "" (best this CPU runs), "avx2" or "avx512".
const LaneKernels& simd_lanes(const std::string& isa) {
  if (!kHaveSimd) throw std::invalid_argument("SIMD backends were not compiled in (configure with -DJAMDEM_SIMD=ON)");
  const bool a512 = cpu_has_avx512(), a2 = cpu_has_avx2();
  if (isa == "avx512" || (isa.empty() && a512)) {
    if (!a512) throw std::invalid_argument("this CPU lacks AVX-512 (F, DQ, BW, VL, CD); use simd:avx2");
    return *lane_kernels_avx512();
  }
  if (isa == "avx2" || isa.empty()) {
    if (!a2)
      throw std::invalid_argument("this CPU lacks AVX2; the simd backends need AVX2 or AVX-512; use scalar or omp");
    return *lane_kernels_avx2();
  }
  throw std::invalid_argument("unknown instruction set '" + isa + "'; use avx2 or avx512");
}

std::string cpu_simd_note() {
  if (!kHaveSimd) return "not in this build";
  if (cpu_has_avx512()) return "AVX-512, 8 lanes (also :avx2)";
  if (cpu_has_avx2()) return "AVX2, 4 lanes (this CPU lacks AVX-512)";
  return "compiled, but this CPU lacks AVX2";
}

}  // namespace

std::vector<BackendInfo> list_backends() {
  const std::string simd = cpu_simd_note();
  const bool simd_runs = kHaveSimd && (cpu_has_avx2() || cpu_has_avx512());
  return {
      {"auto", true, true,
       std::string("the fastest this CPU runs: ") +
           (simd_runs ? "simd (1 thread) or omp-simd" : "scalar (1 thread) or omp") + "; the same bits as any other"},
      {"scalar", true, true, "reference: one thread, plain loops (the oracle)"},
      {"simd", kHaveSimd, simd_runs, "one thread, xsimd lanes: " + simd},
      {"omp", true, true, "OpenMP threads over the scalar kernels"},
      {"omp-simd", kHaveSimd, simd_runs, "OpenMP threads over xsimd lanes: " + simd},
  };
}

std::unique_ptr<Backend> make_backend(const std::string& full_name, int threads, const BackendOptions& options) {
  if (threads < 1)
    throw std::invalid_argument("the thread count must be at least 1 (it is " + std::to_string(threads) + ")");
  const auto colon = full_name.find(':');
  const std::string name = full_name.substr(0, colon);
  const std::string isa = colon == std::string::npos ? "" : full_name.substr(colon + 1);
  auto one_thread = [&](const char* alt) {
    if (threads != 1)
      throw std::invalid_argument("backend '" + name + "' runs on one thread; for " + std::to_string(threads) +
                                  " threads use " + alt);
  };
  if (name == "auto" && isa.empty()) {
    const bool simd_runs = kHaveSimd && (cpu_has_avx2() || cpu_has_avx512());
    if (threads == 1) return make_backend(simd_runs ? "simd" : "scalar", 1, options);
    return make_backend(simd_runs ? "omp-simd" : "omp", threads, options);
  }
  if (name == "scalar" && isa.empty()) {
    one_thread("omp");
    return make_scalar_backend();
  }
  if (name == "omp" && isa.empty()) return make_parallel_backend(full_name, lane_kernels_scalar(), threads, options);
  if (name == "simd") {
    one_thread("omp-simd");
    const LaneKernels& k = simd_lanes(isa);
    return make_parallel_backend(std::string("simd:") + k.isa, k, 1, options);
  }
  if (name == "omp-simd") {
    const LaneKernels& k = simd_lanes(isa);
    return make_parallel_backend(std::string("omp-simd:") + k.isa, k, threads, options);
  }
  std::string known;
  for (const auto& b : list_backends()) known += "\n  " + b.name + (b.compiled ? "" : " (not compiled in)");
  throw std::invalid_argument("unknown backend '" + full_name + "'; backends:" + known +
                              "\n(simd and omp-simd take :avx2 or :avx512 to pick the instruction set)");
}

}  // namespace jamdem
