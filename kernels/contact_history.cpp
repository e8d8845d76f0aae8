#include "kernels/contact_history.hpp"

#include <stdexcept>
#include <string>

namespace jamdem {

namespace {
// Bits of a value slot before its writer has published u^t (a NaN no arithmetic produces).
constexpr std::uint64_t kPending = 0x7ff8'dead'beef'0001ull;
}  // namespace

ContactHistory::ContactHistory(std::size_t capacity) { allocate(capacity); }

ContactHistory::ContactHistory(const ContactHistory& other) { *this = other; }

ContactHistory& ContactHistory::operator=(const ContactHistory& other) {
  if (this == &other) return *this;
  allocate(other.capacity_);
  for (const auto& [k, v] : other.entries()) insert(k, v);
  return *this;
}

std::uint64_t ContactHistory::mix(std::uint64_t k) {  // splitmix64 finaliser
  k ^= k >> 30;
  k *= 0xbf58476d1ce4e5b9ull;
  k ^= k >> 27;
  k *= 0x94d049bb133111ebull;
  k ^= k >> 31;
  return k;
}

void ContactHistory::allocate(std::size_t capacity) {
  std::size_t cap = 16;
  while (cap < capacity) cap <<= 1;
  try {
    keys_ = std::make_unique<std::atomic<std::uint64_t>[]>(cap);
    values_ = std::make_unique<std::atomic<std::uint64_t>[]>(cap);
  } catch (const std::bad_alloc&) {
    throw std::runtime_error("contact history: cannot allocate " + std::to_string(cap) +
                             " slots (" + std::to_string(cap * 16 / (1 << 20)) +
                             " MiB); the run stops rather than drop tangential history");
  }
  capacity_ = cap;
  clear();
}

void ContactHistory::clear() {
  for (std::size_t s = 0; s < capacity_; ++s) {
    keys_[s].store(kEmpty, std::memory_order_relaxed);
    values_[s].store(kPending, std::memory_order_relaxed);
  }
  size_.store(0);
  used_.store(0);
  tombstones_.store(0);
}

void ContactHistory::reserve(std::size_t entries) {
  std::size_t cap = 16;
  while (cap - cap / 4 < entries + 1) cap <<= 1;
  if (cap != capacity_) allocate(cap);
  else clear();
}

ContactHistory::Insert ContactHistory::insert(std::uint64_t key, double ut) {
  const std::size_t mask = capacity_ - 1;
  std::size_t s = mix(key) & mask;
  for (std::size_t probe = 0; probe < capacity_; ++probe, s = (s + 1) & mask) {
    std::uint64_t k = keys_[s].load(std::memory_order_acquire);
    if (k == key) return Insert::Existed;
    if (k != kEmpty) continue;
    // Reserve room before claiming, so the load limit holds under concurrency.
    if (used_.fetch_add(1, std::memory_order_relaxed) + 1 > max_load()) {
      used_.fetch_sub(1, std::memory_order_relaxed);
      return Insert::Full;
    }
    std::uint64_t expected = kEmpty;
    if (keys_[s].compare_exchange_strong(expected, key, std::memory_order_acq_rel)) {
      values_[s].store(std::bit_cast<std::uint64_t>(ut), std::memory_order_release);
      size_.fetch_add(1, std::memory_order_relaxed);
      return Insert::Inserted;
    }
    used_.fetch_sub(1, std::memory_order_relaxed);
    if (expected == key) return Insert::Existed;  // another thread inserted the same key
  }
  return Insert::Full;
}

bool ContactHistory::find(std::uint64_t key, double& ut) const {
  const std::size_t mask = capacity_ - 1;
  std::size_t s = mix(key) & mask;
  for (std::size_t probe = 0; probe < capacity_; ++probe, s = (s + 1) & mask) {
    const std::uint64_t k = keys_[s].load(std::memory_order_acquire);
    if (k == kEmpty) return false;
    if (k != key) continue;
    std::uint64_t v;
    while ((v = values_[s].load(std::memory_order_acquire)) == kPending) {
    }
    ut = std::bit_cast<double>(v);
    return true;
  }
  return false;
}

bool ContactHistory::erase(std::uint64_t key) {
  const std::size_t mask = capacity_ - 1;
  std::size_t s = mix(key) & mask;
  for (std::size_t probe = 0; probe < capacity_; ++probe, s = (s + 1) & mask) {
    std::uint64_t k = keys_[s].load(std::memory_order_acquire);
    if (k == kEmpty) return false;
    if (k != key) continue;
    if (keys_[s].compare_exchange_strong(k, kTombstone, std::memory_order_acq_rel)) {
      size_.fetch_sub(1, std::memory_order_relaxed);
      tombstones_.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    return false;  // erased concurrently by another thread
  }
  return false;
}

void ContactHistory::grow() {
  auto live = entries();
  allocate(capacity_ * 2);
  for (const auto& [k, v] : live) insert(k, v);
}

std::vector<std::pair<std::uint64_t, double>> ContactHistory::entries() const {
  std::vector<std::pair<std::uint64_t, double>> out;
  out.reserve(size());
  for (std::size_t s = 0; s < capacity_; ++s) {
    const std::uint64_t k = keys_[s].load(std::memory_order_acquire);
    if (k == kEmpty || k == kTombstone) continue;
    std::uint64_t v;
    while ((v = values_[s].load(std::memory_order_acquire)) == kPending) {
    }
    out.emplace_back(k, std::bit_cast<double>(v));
  }
  return out;
}

}  // namespace jamdem
