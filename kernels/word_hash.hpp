#pragma once
// 64-bit FNV-1a over whole words, each step followed by a shift-xor that carries the high
// bits down. The state hash (kernels/state_hash.cpp, shift 29) and the checksum of sealed
// files and checkpoint contents (driver/base/sealed_file.hpp, shift 31) are both this; the
// shifts differ because every recorded hash and checksum was made with its own.
#include <cstdint>

namespace jamdem {

template <int Shift>
struct WordHash {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void word(std::uint64_t w) {
    h ^= w;
    h *= 0x100000001b3ull;
    h ^= h >> Shift;
  }
};

}  // namespace jamdem
