#pragma once
// state_hash: a 64-bit hash of the raw bits of the state, independent of storage order:
// n, the four wall positions, then per particle in id order (id, x, y, vx, vy, theta,
// omega), then the tangential-history entries (pairs and walls) in key order (key, u^t).
// Two states hash equal only if all those bits are equal (up to 64-bit collisions).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace jamdem {

struct System;

std::uint64_t state_hash(const System& s);
std::string hash_hex(std::uint64_t h);  // 16 lower-case hex digits

// Active history entries (pairs and walls) sorted by key.
std::vector<std::pair<std::uint64_t, double>> sorted_history(const System& s);

}  // namespace jamdem
