// The peak loops of bench/machine_kernels.hpp on 512-bit vectors (compiled with the
// AVX-512 flags, bench/CMakeLists.txt). The operations are intrinsics on values the
// compiler cannot know (arguments), so every one is executed as written: -ffp-contract=off
// keeps a multiply and an add apart, as in the kernels. The chains' loops are unrolled so
// that the chains stay in registers and interleave (without it GCC ran each sqrt and div
// chain to its end in turn, which times the latency, not the throughput).
#include <immintrin.h>

#include "bench/machine_kernels.hpp"

namespace jamdem::machine {

namespace {
// Lane-sum of n vectors.
template <int N>
double lanes_sum(const __m512d (&v)[N]) {
  __m512d s = v[0];
  for (int k = 1; k < N; ++k) s = _mm512_add_pd(s, v[k]);
  alignas(64) double lane[8];  // (GCC 12's _mm512_reduce_add_pd warns of an uninitialised operand)
  _mm512_store_pd(lane, s);
  double sum = 0.0;
  for (const double x : lane) sum += x;
  return sum;
}
}  // namespace

double mul_add_zmm(std::int64_t reps, double m, double a) {
  constexpr int H = kMulAddOps / 2;
  __m512d x[H], y[H];
  const __m512d vm = _mm512_set1_pd(m), va = _mm512_set1_pd(a);
  for (int k = 0; k < H; ++k) {
    x[k] = _mm512_set1_pd(1.0 + k);
    y[k] = _mm512_set1_pd(2.0 + k);
  }
  for (std::int64_t r = 0; r < reps; ++r)
#pragma GCC unroll 32
    for (int k = 0; k < H; ++k) {
      x[k] = _mm512_mul_pd(x[k], vm);
      y[k] = _mm512_add_pd(y[k], va);
    }
  return lanes_sum(x) + lanes_sum(y);
}

double sqrt_zmm(std::int64_t reps, double x0) {
  __m512d x[kRootOps];
  for (int k = 0; k < kRootOps; ++k) x[k] = _mm512_set1_pd(x0 + k);
  for (std::int64_t r = 0; r < reps; ++r)
#pragma GCC unroll 32
    for (int k = 0; k < kRootOps; ++k) x[k] = _mm512_sqrt_pd(x[k]);
  return lanes_sum(x);
}

double div_zmm(std::int64_t reps, double a) {
  __m512d x[kDivOps];
  const __m512d va = _mm512_set1_pd(a);
  for (int k = 0; k < kDivOps; ++k) x[k] = _mm512_set1_pd(1.0 + 0.125 * k);
  for (std::int64_t r = 0; r < reps; ++r)
#pragma GCC unroll 32
    for (int k = 0; k < kDivOps; ++k) x[k] = _mm512_div_pd(va, x[k]);
  return lanes_sum(x);
}

double read_sum_zmm(const double* p, std::size_t n) {
  __m512d s[8];
  for (auto& v : s) v = _mm512_setzero_pd();
  for (std::size_t i = 0; i < n; i += 64)
    for (int k = 0; k < 8; ++k) s[k] = _mm512_add_pd(s[k], _mm512_load_pd(p + i + 8 * k));
  return lanes_sum(s);
}

void triad_zmm(double* a, const double* b, const double* c, double s, std::size_t n) {
  const __m512d vs = _mm512_set1_pd(s);
  for (std::size_t i = 0; i < n; i += 8)
    _mm512_storeu_pd(a + i, _mm512_add_pd(_mm512_loadu_pd(b + i), _mm512_mul_pd(vs, _mm512_loadu_pd(c + i))));
}

}  // namespace jamdem::machine
