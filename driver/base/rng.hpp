#pragma once
// Portable random numbers: std::mt19937_64 is fully specified by the standard, and the
// conversions below use only exact integer operations and one IEEE multiply, so a seed
// gives the same scene on every machine and compiler (std:: distributions do not).
#include <cstdint>
#include <random>

namespace jamdem {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  // Uniform in [0, 1): the top 53 bits.
  double uniform() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), by rejection (no modulo bias).
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % n);
    std::uint64_t x;
    do x = g_();
    while (x >= limit);
    return x % n;
  }

 private:
  std::mt19937_64 g_;
};

}  // namespace jamdem
