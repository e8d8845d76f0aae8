#pragma once
// Lane traits for xsimd::batch<double, A>. Include only in an ISA translation unit.
#include <immintrin.h>

#include <xsimd/xsimd.hpp>

#include "backends/lanes/lane_kernels_impl.hpp"

namespace jamdem::lanes {

template <class A>
struct Traits<xsimd::batch<double, A>> {
  using B = xsimd::batch<double, A>;
  static constexpr int W = static_cast<int>(B::size);
  using Mask = xsimd::batch_bool<double, A>;
  static B load(const double* p) { return B::load_unaligned(p); }
  static void store(double* p, const B& v) { v.store_unaligned(p); }
  using Index = xsimd::batch<std::int64_t, A>;
  // W 32-bit slot indices widened to 64 bits once per block, then used by every gather.
  [[gnu::always_inline]] static Index index(const std::uint32_t* idx) {
    if constexpr (W == 8) {
      return Index(_mm512_cvtepu32_epi64(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(idx))));
    } else {
      static_assert(W == 4);
      return Index(_mm256_cvtepu32_epi64(_mm_loadu_si128(reinterpret_cast<const __m128i*>(idx))));
    }
  }
  // Hardware gather through the intrinsic: xsimd 8.1's batch::gather passes explicit
  // template arguments that rule out its own AVX-512/AVX2 overloads, and falls back to a
  // lane-by-lane insert that is several times slower.
  [[gnu::always_inline]] static B gather(const double* base, const Index& i) {
    if constexpr (W == 8) return B(_mm512_i64gather_pd(static_cast<__m512i>(i), base, 8));
    else return B(_mm256_i64gather_pd(base, static_cast<__m256i>(i), 8));
  }
  [[gnu::always_inline]] static Mask first_lanes(std::size_t cnt) {
    alignas(64) static constexpr double iota[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    return B::load_aligned(iota) < B(static_cast<double>(cnt));
  }
  [[gnu::always_inline]] static Mask both(const Mask& a, const Mask& b) { return a && b; }
  // Lane l of the mask as bit l.
  [[gnu::always_inline]] static unsigned bits(const Mask& m) {
    if constexpr (W == 8) return static_cast<unsigned>(static_cast<__mmask8>(m));
    else return static_cast<unsigned>(_mm256_movemask_pd(static_cast<__m256d>(m)));
  }
};

}  // namespace jamdem::lanes
