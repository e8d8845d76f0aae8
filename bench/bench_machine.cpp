// Machine peaks for the roofline table (docs/performance.md, "Roofline"; bench/roofline.py):
//   machine/clock               the core's clock: a chain of dependent integer adds, one
//                               cycle each (the clock Google Benchmark reports, mhz_per_cpu,
//                               is the nominal one; the core may run faster)
//   machine/fp/mul_add          independent vmulpd and vaddpd on zmm, half each (the kernels
//                               multiply and add separately: -ffp-contract=off, no FMA)
//   machine/fp/sqrt, /div       vsqrtpd, vdivpd on zmm (one of each per contact in the law)
//   machine/bw/read/KB:<s>      sum of an array of s KB (512-bit loads)
//   machine/bw/triad/KB:<s>     a = b + s c over three arrays of s/3 KB each (2 loads, 1 store)
// The sizes stand for L1 (16 KB), L2 (512 KB), L3 (8 MB) and DRAM (256 MB). Counters:
// cycles_per_second (clock), flops_per_second (fp: 8 per vector operation), lane_ops_per_second (sqrt, div: one per
// lane), bytes_per_second (bw: bytes named by the loads and stores; the triad's store also
// costs a line read for ownership in DRAM, which is not counted, as in STREAM).
// One thread, real time. On a CPU without AVX-512F every one is skipped.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <vector>

#include "bench/machine_kernels.hpp"

namespace {

using namespace jamdem;

bool have_avx512() { return __builtin_cpu_supports("avx512f"); }

void BM_clock(benchmark::State& st) {
  constexpr std::int64_t kReps = 10000, kAdds = 16;
  std::uint64_t x = 0;
  for (auto _ : st) {
    for (std::int64_t r = 0; r < kReps; ++r)
      asm volatile(
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\t"
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\t"
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\t"
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0"
          : "+r"(x));
    benchmark::DoNotOptimize(x);
  }
  st.counters["cycles_per_second"] =
      benchmark::Counter(static_cast<double>(st.iterations()) * kReps * kAdds, benchmark::Counter::kIsRate);
}

void BM_mul_add(benchmark::State& st) {
  if (!have_avx512()) return st.SkipWithError("no AVX-512F");
  constexpr std::int64_t kReps = 10000;
  double m = 1.0 + 0x1p-40, a = 0x1p-40;  // values stay near their start
  for (auto _ : st) {
    benchmark::DoNotOptimize(m);
    benchmark::DoNotOptimize(machine::mul_add_zmm(kReps, m, a));
  }
  st.counters["flops_per_second"] = benchmark::Counter(
      static_cast<double>(st.iterations()) * kReps * machine::kMulAddOps * 8, benchmark::Counter::kIsRate);
}

// sqrt (div = false) or division: one result per lane.
void BM_root_div(benchmark::State& st, bool div) {
  if (!have_avx512()) return st.SkipWithError("no AVX-512F");
  constexpr std::int64_t kReps = 1000;
  double a = 1.5;
  for (auto _ : st) {
    benchmark::DoNotOptimize(a);
    benchmark::DoNotOptimize(div ? machine::div_zmm(kReps, a) : machine::sqrt_zmm(kReps, a));
  }
  const int ops = div ? machine::kDivOps : machine::kRootOps;
  st.counters["lane_ops_per_second"] =
      benchmark::Counter(static_cast<double>(st.iterations()) * kReps * ops * 8, benchmark::Counter::kIsRate);
}

// A 64-byte aligned array of n doubles, set to 1 (paged in before timing).
struct Buffer {
  struct Free {
    void operator()(double* p) const { std::free(p); }
  };
  std::unique_ptr<double[], Free> p;
  explicit Buffer(std::size_t n) : p(static_cast<double*>(std::aligned_alloc(64, n * sizeof(double)))) {
    std::fill(p.get(), p.get() + n, 1.0);
  }
};

// Passes over the working set per iteration: at least 1 MB of traffic, so the loop's own
// overhead does not count at the L1 size.
std::int64_t passes_for(std::size_t bytes) { return std::max<std::int64_t>(1, (1 << 20) / bytes); }

void BM_read(benchmark::State& st) {
  if (!have_avx512()) return st.SkipWithError("no AVX-512F");
  const std::size_t n = static_cast<std::size_t>(st.range(0)) * 1024 / 8 / 64 * 64;
  const Buffer b(n);
  const std::int64_t passes = passes_for(n * 8);
  for (auto _ : st)
    for (std::int64_t r = 0; r < passes; ++r) benchmark::DoNotOptimize(machine::read_sum_zmm(b.p.get(), n));
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations()) * passes * static_cast<std::int64_t>(n * 8));
}

void BM_triad(benchmark::State& st) {
  if (!have_avx512()) return st.SkipWithError("no AVX-512F");
  // three arrays, each offset by a further 64 bytes so they do not alias in the caches
  const std::size_t n = static_cast<std::size_t>(st.range(0)) * 1024 / 8 / 3 / 8 * 8;
  const Buffer buf(3 * n + 24);
  double* a = buf.p.get();
  double* b = a + n + 8;
  double* c = b + n + 8;
  const std::int64_t passes = passes_for(n * 24);
  for (auto _ : st) {
    for (std::int64_t r = 0; r < passes; ++r) machine::triad_zmm(a, b, c, 0.5, n);
    benchmark::ClobberMemory();
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations()) * passes * static_cast<std::int64_t>(n * 24));
}

void configure(benchmark::internal::Benchmark* bm) {
  bm->UseRealTime()->Unit(benchmark::kMicrosecond);
  bm->ComputeStatistics("max", [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); });
}

void configure_sizes(benchmark::internal::Benchmark* bm) {
  configure(bm);
  bm->ArgName("KB");
  for (const std::int64_t kb : {16, 512, 8 * 1024, 256 * 1024}) bm->Arg(kb);
}

// Registered before main (bench_kernels.cpp) registers the engine's benchmarks.
const bool registered = [] {
  configure(benchmark::RegisterBenchmark("machine/clock", BM_clock));
  configure(benchmark::RegisterBenchmark("machine/fp/mul_add", BM_mul_add));
  configure(benchmark::RegisterBenchmark("machine/fp/sqrt", BM_root_div, false));
  configure(benchmark::RegisterBenchmark("machine/fp/div", BM_root_div, true));
  configure_sizes(benchmark::RegisterBenchmark("machine/bw/read", BM_read));
  configure_sizes(benchmark::RegisterBenchmark("machine/bw/triad", BM_triad));
  return true;
}();

}  // namespace
