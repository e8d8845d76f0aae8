#pragma once
// Lane traits for xsimd::batch<double, A>. Include only in an ISA translation unit.
#include <immintrin.h>

#include <xsimd/xsimd.hpp>

#include "backends/lanes/lane_kernels_impl.hpp"

namespace jamdem::lanes {

// For a 4-lane mask: the 32-bit source positions that move the set 64-bit lanes to the
// front, in order.
struct Perm4 {
  alignas(32) std::int32_t p[16][8];
  constexpr Perm4() : p{} {
    for (unsigned m = 0; m < 16; ++m) {
      int o = 0;
      for (int l = 0; l < 4; ++l)
        if ((m >> l) & 1u) {
          p[m][o++] = 2 * l;
          p[m][o++] = 2 * l + 1;
        }
      while (o < 8) p[m][o++] = 0;
    }
  }
};
inline constexpr Perm4 kPerm4{};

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
    if constexpr (W == 8)
      return B(_mm512_i64gather_pd(static_cast<__m512i>(i), base, 8));
    else
      return B(_mm256_i64gather_pd(base, static_cast<__m256i>(i), 8));
  }
  [[gnu::always_inline]] static Mask first_lanes(std::size_t cnt) {
    alignas(64) static constexpr double iota[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    return B::load_aligned(iota) < B(static_cast<double>(cnt));
  }
  [[gnu::always_inline]] static Mask both(const Mask& a, const Mask& b) { return a && b; }
  // Compaction of the lanes set in `bits` to dst (W entries of room). AVX-512 has it in
  // one instruction (register form: the memory form is slow on some cores); AVX2 permutes
  // the 32-bit halves through a table.
  [[gnu::always_inline]] static void compress(const B& v, unsigned bits, double* dst) {
    if constexpr (W == 8) {
      _mm512_storeu_pd(dst, _mm512_maskz_compress_pd(static_cast<__mmask8>(bits), v));
    } else {
      const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(kPerm4.p[bits & 15u]));
      _mm256_storeu_pd(
          dst, _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(static_cast<__m256d>(v)), perm)));
    }
  }
  [[gnu::always_inline]] static void compress_index(const Index& i, unsigned bits, std::int64_t* dst) {
    if constexpr (W == 8) {
      _mm512_storeu_si512(dst, _mm512_maskz_compress_epi64(static_cast<__mmask8>(bits), static_cast<__m512i>(i)));
    } else {
      const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(kPerm4.p[bits & 15u]));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), _mm256_permutevar8x32_epi32(static_cast<__m256i>(i), perm));
    }
  }
  // The inverse of compress: src[0..popcount) to the lanes set in `bits`, in lane order, 0
  // in the others; the first cnt lanes stored to dst.
  [[gnu::always_inline]] static void expand_store(const double* src, unsigned bits, std::size_t cnt, double* dst) {
    if constexpr (W == 8) {
      const __m512d e =
          bits == 0 ? _mm512_setzero_pd() : _mm512_maskz_expand_pd(static_cast<__mmask8>(bits), _mm512_loadu_pd(src));
      if (cnt == 8)
        _mm512_storeu_pd(dst, e);
      else
        _mm512_mask_storeu_pd(dst, static_cast<__mmask8>((1u << cnt) - 1u), e);
    } else {
      alignas(32) double e[4];
      unsigned o = 0;
      for (unsigned l = 0; l < 4; ++l) e[l] = (bits >> l) & 1u ? src[o++] : 0.0;
      if (cnt == 4)
        _mm256_storeu_pd(dst, _mm256_load_pd(e));
      else
        for (std::size_t l = 0; l < cnt; ++l) dst[l] = e[l];
    }
  }
  [[gnu::always_inline]] static Index iota_index(std::size_t k) {
    if constexpr (W == 8) {
      return Index(
          _mm512_add_epi64(_mm512_set1_epi64(static_cast<long long>(k)), _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0)));
    } else {
      return Index(_mm256_add_epi64(_mm256_set1_epi64x(static_cast<long long>(k)), _mm256_set_epi64x(3, 2, 1, 0)));
    }
  }
  [[gnu::always_inline]] static Index load_index64(const std::int64_t* p) {
    if constexpr (W == 8)
      return Index(_mm512_loadu_si512(p));
    else
      return Index(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
  }
  // Window loads: when every index of a vector lies in [first, first + kWindow), two
  // contiguous loads and a two-register permute fetch the same values as a gather, at a
  // fraction of its cost. Pair lists are ordered by first member, so the first members of
  // 8 consecutive pairs (and the list positions of 8 consecutive touching pairs) nearly
  // always qualify. AVX-512 only; AVX2 has no two-register permute of doubles.
  static constexpr std::int64_t kWindow = W == 8 ? 16 : 0;
  [[gnu::always_inline]] static bool in_window(const Index& i, std::int64_t first) {
    if constexpr (W == 8) {
      const __m512i local = _mm512_sub_epi64(static_cast<__m512i>(i), _mm512_set1_epi64(first));
      return _mm512_cmplt_epu64_mask(local, _mm512_set1_epi64(kWindow)) == 0xFF;
    } else {
      return false;
    }
  }
  // base[first .. first + kWindow) must be readable.
  [[gnu::always_inline]] static B load_window(const double* base, const Index& i, std::int64_t first) {
    if constexpr (W == 8) {
      const __m512i local = _mm512_sub_epi64(static_cast<__m512i>(i), _mm512_set1_epi64(first));
      return B(_mm512_permutex2var_pd(_mm512_loadu_pd(base + first), local, _mm512_loadu_pd(base + first + 8)));
    } else {
      return gather(base, i);
    }
  }
  // Two windows: second members of a pair block cluster in two groups (the first
  // member's own cell and the next cell, and the cells of the row above), so they are
  // fetched from a window at the smallest index and one ending at the largest, blended.
  struct Window2 {
    __m512i la, lb;
    __mmask8 in_b;
    std::int64_t a, b;
    bool ok;
  };
  [[gnu::always_inline]] static Window2 window2(const Index& i, std::size_t bound) {
    Window2 w{};
    if constexpr (W == 8) {
      const __m512i v = static_cast<__m512i>(i);
      w.a = _mm512_reduce_min_epi64(v);
      const std::int64_t mx = _mm512_reduce_max_epi64(v);
      w.b = mx - (kWindow - 1) > 0 ? mx - (kWindow - 1) : 0;
      w.la = _mm512_sub_epi64(v, _mm512_set1_epi64(w.a));
      w.lb = _mm512_sub_epi64(v, _mm512_set1_epi64(w.b));
      const __m512i width = _mm512_set1_epi64(kWindow);
      const __mmask8 in_a = _mm512_cmplt_epu64_mask(w.la, width);
      const __mmask8 in_b = _mm512_cmplt_epu64_mask(w.lb, width);
      w.in_b = static_cast<__mmask8>(~in_a);
      const auto lim = static_cast<std::int64_t>(bound);
      w.ok = static_cast<__mmask8>(in_a | in_b) == 0xFF && w.a >= 0 && w.a + kWindow <= lim && w.b + kWindow <= lim;
    } else {
      w.ok = false;
    }
    return w;
  }
  [[gnu::always_inline]] static B load_window2(const double* base, const Window2& w, const Index& i) {
    if constexpr (W == 8) {
      const __m512d ra = _mm512_permutex2var_pd(_mm512_loadu_pd(base + w.a), w.la, _mm512_loadu_pd(base + w.a + 8));
      const __m512d rb = _mm512_permutex2var_pd(_mm512_loadu_pd(base + w.b), w.lb, _mm512_loadu_pd(base + w.b + 8));
      return B(_mm512_mask_blend_pd(w.in_b, ra, rb));
    } else {
      return gather(base, i);
    }
  }
  // Lane l of the mask as bit l.
  [[gnu::always_inline]] static unsigned bits(const Mask& m) {
    if constexpr (W == 8)
      return static_cast<unsigned>(static_cast<__mmask8>(m));
    else
      return static_cast<unsigned>(_mm256_movemask_pd(static_cast<__m256d>(m)));
  }
};

}  // namespace jamdem::lanes
