#pragma once
// The handful of operations the kernels may use on their value type T, for T = double.
// A SIMD backend provides the same names for xsimd::batch<double>. Only IEEE basic
// operations and exact selections are allowed (docs/ARCHITECTURE.md, "Determinism"):
// no library math, no min/max (their signed-zero and NaN rules differ between std:: and
// SIMD instructions), no fused multiply-add.
#include <cmath>

namespace jamdem::ops {

inline double select(bool c, double a, double b) { return c ? a : b; }
inline double sqrt(double a) { return std::sqrt(a); }
// |a| by clearing the sign bit: exact, identical to a SIMD and-not of the sign mask.
inline double abs(double a) { return std::fabs(a); }

}  // namespace jamdem::ops

namespace jamdem {

// Loads and stores of W consecutive values of a value type, for the loops written once over
// it (kernels/element_loops.hpp); bits(m) is a mask as one bit per lane. For double, one
// lane; the SIMD value types have theirs in backends/lanes/xsimd_traits.hpp.
template <class T>
struct Lanes;

template <>
struct Lanes<double> {
  static constexpr int W = 1;
  using Mask = bool;
  static double load(const double* p) { return *p; }
  static void store(double* p, double v) { *p = v; }
  static unsigned bits(Mask m) { return m ? 1u : 0u; }
};

}  // namespace jamdem
