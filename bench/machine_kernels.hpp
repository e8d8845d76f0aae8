#pragma once
// Loops that measure this machine's peaks (bench/bench_machine.cpp): 512-bit vector
// arithmetic and streams, in bench/machine_avx512.cpp, the one file compiled with the
// AVX-512 flags. Only plain types cross this header, so no code built with those flags is
// inlined into a file built for the baseline ISA. Call only where the CPU has AVX-512F.
#include <cstddef>
#include <cstdint>

namespace jamdem::machine {

// Independent chains of vmulpd and vaddpd on zmm registers (no FMA): reps rounds of
// kMulAddOps vector operations, half multiplies by m, half adds a. Returns a value of the
// chains so they are not removed.
inline constexpr int kMulAddOps = 24;
double mul_add_zmm(std::int64_t reps, double m, double a);

// kRootOps independent chains x <- sqrt(x) (vsqrtpd zmm), reps rounds.
inline constexpr int kRootOps = 24;
double sqrt_zmm(std::int64_t reps, double x0);

// kDivOps independent chains x <- a / x (vdivpd zmm), reps rounds.
inline constexpr int kDivOps = 24;
double div_zmm(std::int64_t reps, double a);

// Sum of p[0, n) with 8 vector accumulators (n a multiple of 64; p 64-byte aligned).
double read_sum_zmm(const double* p, std::size_t n);

// a[i] = b[i] + s * c[i] for i in [0, n) (n a multiple of 8), 512-bit loads and stores.
void triad_zmm(double* a, const double* b, const double* c, double s, std::size_t n);

}  // namespace jamdem::machine
