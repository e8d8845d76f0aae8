// LaneKernels on AVX-512 (8 doubles), compiled with the AVX-512 flags only for this file.
#include "backends/lanes/xsimd_traits.hpp"

namespace jamdem {

const LaneKernels* lane_kernels_avx512() {
  static const LaneKernels k = lanes::Impl<xsimd::batch<double, xsimd::avx512bw>>::table("avx512");
  return &k;
}

}  // namespace jamdem
