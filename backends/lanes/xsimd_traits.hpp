#pragma once
// Lane traits for xsimd::batch<double, A>. Include only in an ISA translation unit.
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
  static B gather(const double* base, const std::uint32_t* idx) {
    alignas(64) std::int64_t wide[W];
    for (int l = 0; l < W; ++l) wide[l] = idx[l];
    return B::gather(base, xsimd::batch<std::int64_t, A>::load_aligned(wide));
  }
  static Mask mask_from(const bool* b) { return Mask::load_unaligned(b); }
  static Mask both(const Mask& a, const Mask& b) { return a && b; }
  static void bits(const Mask& m, bool* out) { m.store_unaligned(out); }
};

}  // namespace jamdem::lanes
