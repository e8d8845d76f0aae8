#include "kernels/state_hash.hpp"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <numeric>

#include "kernels/system.hpp"
#include "kernels/word_hash.hpp"

namespace jamdem {

namespace {
struct Hasher : WordHash<29> {
  void real(double d) { word(std::bit_cast<std::uint64_t>(d)); }
  std::uint64_t final() const {
    std::uint64_t k = h;
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    return k;
  }
};
}  // namespace

std::vector<std::pair<std::uint64_t, double>> sorted_history(const System& s) {
  std::vector<std::pair<std::uint64_t, double>> e;
  // With mu = 0 u^t can act on nothing (F^t is capped at 0): the contacts are part of the
  // state, their u^t is not, so the general and the frictionless kernels hash alike.
  const bool inert = s.law.mu == 0.0;
  for (std::size_t k = 0; k < s.nl.size(); ++k)
    if (s.nl.active[k]) e.emplace_back(pair_key(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]), inert ? 0.0 : s.nl.ut[k]);
  for (int w = 0; w < kNumWalls; ++w)
    for (std::size_t i = 0; i < s.p.n && i < s.wall.active[w].size(); ++i)
      if (s.wall.active[w][i]) e.emplace_back(wall_key(s.p.id[i], w), inert ? 0.0 : s.wall.ut[w][i]);
  std::sort(e.begin(), e.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return e;
}

std::uint64_t state_hash(const System& s) {
  Hasher h;
  h.word(s.p.n);
  h.real(s.box.xlo);
  h.real(s.box.xhi);
  h.real(s.box.ylo);
  h.real(s.box.yhi);
  std::vector<std::uint32_t> order(s.p.n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return s.p.id[a] < s.p.id[b]; });
  for (auto i : order) {
    h.word(s.p.id[i]);
    h.real(s.p.x[i]);
    h.real(s.p.y[i]);
    h.real(s.p.vx[i]);
    h.real(s.p.vy[i]);
    h.real(s.p.theta[i]);
    h.real(s.p.omega[i]);
  }
  for (const auto& [key, u] : sorted_history(s)) {
    h.word(key);
    h.real(u);
  }
  return h.final();
}

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace jamdem
