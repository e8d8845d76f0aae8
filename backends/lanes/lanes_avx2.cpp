// LaneKernels on AVX2 (4 doubles), compiled with -mavx2 only for this file.
#include "backends/lanes/xsimd_traits.hpp"

namespace jamdem {

const LaneKernels* lane_kernels_avx2() {
  static const LaneKernels k = lanes::Impl<xsimd::batch<double, xsimd::avx2>>::table("avx2");
  return &k;
}

}  // namespace jamdem
