#pragma once
// The per-range kernels of a step, written once over a value type (lane_kernels_impl.hpp)
// and compiled once per instruction set: plain doubles (lanes_scalar.cpp), AVX2
// (lanes_avx2.cpp, 4 lanes) and AVX-512 (lanes_avx512.cpp, 8 lanes). Each lane runs the same
// IEEE operations in the same order as the scalar reference, so every table gives the same
// bits. Ranges start on multiples of 8 (kPadLanes) and may end anywhere.
#include <cstddef>

#include "kernels/step_view.hpp"

namespace jamdem {

struct LaneKernels {
  const char* isa;  // "scalar", "avx2", "avx512"
  int lanes;
  // Pairs [k0, k1): adds the touching pairs to fx, fy, tq in list order (+F to i, -F to
  // j); with advance, u^t and contact flags. Slots with boundary[slot] != 0 are not written
  // but recorded in side (boundary may be null: every slot written).
  void (*pair_forces)(const StepView&, bool advance, std::size_t k0, std::size_t k1, const std::uint8_t* boundary,
                      SideBuffer* side);
  // Slots [i0, i1): adds the four walls (in order) to fx, fy, tq; with advance, wall history.
  void (*walls)(const StepView&, bool advance, std::size_t i0, std::size_t i1);
  // Slots [i0, i1): max |r - r_ref|^2, NaN if any is NaN.
  double (*max_disp2)(const StepView&, const double* x_ref, const double* y_ref, std::size_t i0, std::size_t i1);
  void (*verlet_first)(const StepView&, std::size_t i0, std::size_t i1);
  void (*verlet_second)(const StepView&, std::size_t i0, std::size_t i1);
  void (*adams_store)(const StepView&, std::size_t i0, std::size_t i1, int slot);
  void (*adams_predict)(const StepView&, std::size_t i0, std::size_t i1, int m);
  void (*adams_correct)(const StepView&, std::size_t i0, std::size_t i1, int m, int new_slot);
  // adams_correct, and the next step's prediction into the view's pred arrays.
  void (*adams_correct_predict)(const StepView&, std::size_t i0, std::size_t i1, int m, int new_slot);
};

const LaneKernels& lane_kernels_scalar();
// nullptr when the instruction set was not compiled in.
const LaneKernels* lane_kernels_avx2();
const LaneKernels* lane_kernels_avx512();

}  // namespace jamdem
