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
