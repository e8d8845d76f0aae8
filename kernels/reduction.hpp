#pragma once
// Fixed-order reductions. A sum over n terms is defined as: terms grouped into consecutive
// chunks of kReduceChunk in storage order, each chunk summed left to right, the chunk sums
// then added left to right. Any backend that splits work on chunk boundaries reproduces
// the bits for any thread count.
#include <cstddef>
#include <vector>

namespace jamdem {

inline constexpr std::size_t kReduceChunk = 1024;

template <class F>
double chunk_sum(std::size_t begin, std::size_t end, F&& term) {
  double s = 0.0;
  for (std::size_t i = begin; i < end; ++i) s += term(i);
  return s;
}

template <class F>
double fixed_order_sum(std::size_t n, F&& term) {
  double total = 0.0;
  for (std::size_t c = 0; c < n; c += kReduceChunk) {
    const std::size_t e = c + kReduceChunk < n ? c + kReduceChunk : n;
    total += chunk_sum(c, e, term);
  }
  return total;
}

}  // namespace jamdem
