#pragma once
// Aligned, padded storage for structure-of-arrays particle data.
//
// Every per-particle array is 64-byte aligned (one AVX-512 register, one cache line) and
// its size is rounded up to a multiple of kPadLanes (8 doubles = the widest SIMD width we
// target), so a vector loop may run over whole registers without a scalar tail.
#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace jamdem {

inline constexpr std::size_t kAlignBytes = 64;
inline constexpr std::size_t kPadLanes = 8;

inline constexpr std::size_t padded_size(std::size_t n) { return (n + kPadLanes - 1) / kPadLanes * kPadLanes; }

template <class T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new (n * sizeof(T), std::align_val_t{kAlignBytes})); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete (p, std::align_val_t{kAlignBytes}); }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept {
    return true;
  }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

}  // namespace jamdem
