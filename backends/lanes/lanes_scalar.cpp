// LaneKernels for plain doubles (one lane): the threaded "omp" backend uses these.
#include "backends/lanes/lane_kernels_impl.hpp"

namespace jamdem {

const LaneKernels& lane_kernels_scalar() {
  static const LaneKernels k = lanes::Impl<double>::table("scalar");
  return k;
}

}  // namespace jamdem
