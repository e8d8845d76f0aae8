#include "kernels/contact_history.hpp"

#include <algorithm>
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
  if (other.capacity_ == 0) {
    release();
    return *this;
  }
  allocate(other.capacity_);
  for (const auto& [k, v] : other.entries()) insert(k, v);
  return *this;
}

void ContactHistory::allocate(std::size_t capacity) {
  std::size_t cap = 16;
  while (cap < capacity) cap <<= 1;
  try {
    slots_ = std::make_unique<Slot[]>(cap);
  } catch (const std::bad_alloc&) {
    throw std::runtime_error("contact history: cannot allocate " + std::to_string(cap) + " slots (" +
                             std::to_string(cap * 16 / (1 << 20)) +
                             " MiB); the run stops rather than drop tangential history");
  }
  capacity_ = cap;
  clear();
}

void ContactHistory::clear() {
  for (std::size_t s = 0; s < capacity_; ++s) {
    slots_[s].key.store(kEmpty, std::memory_order_relaxed);
    slots_[s].value.store(kPending, std::memory_order_relaxed);
  }
  size_.store(0);
  used_.store(0);
  tombstones_.store(0);
}

void ContactHistory::release() {
  slots_.reset();
  capacity_ = 0;
  size_.store(0);
  used_.store(0);
  tombstones_.store(0);
}

void ContactHistory::reserve(std::size_t entries) {
  std::size_t cap = 16;
  while (cap - cap / 4 < entries + 1) cap <<= 1;
  if (cap != capacity_)
    allocate(cap);
  else
    clear();
}

// Probes for key from its home slot and claims an empty slot if it is absent. The caller
// has already counted the claim in used_.
ContactHistory::Claim ContactHistory::claim(std::uint64_t key, double ut) {
  const std::size_t mask = capacity_ - 1;
  std::size_t s = mix(key) & mask;
  for (std::size_t probe = 0; probe < capacity_; ++probe, s = (s + 1) & mask) {
    const std::uint64_t k = slots_[s].key.load(std::memory_order_acquire);
    if (k == key) return Claim::Existed;
    if (k != kEmpty) continue;
    std::uint64_t expected = kEmpty;
    if (slots_[s].key.compare_exchange_strong(expected, key, std::memory_order_acq_rel)) {
      slots_[s].value.store(std::bit_cast<std::uint64_t>(ut), std::memory_order_release);
      return Claim::Inserted;
    }
    if (expected == key) return Claim::Existed;  // another thread inserted the same key
  }
  return Claim::Full;
}

ContactHistory::Insert ContactHistory::insert(std::uint64_t key, double ut) {
  // Reserve room before claiming, so the load limit holds under concurrency.
  if (used_.fetch_add(1, std::memory_order_relaxed) + 1 > max_load()) {
    used_.fetch_sub(1, std::memory_order_relaxed);
    double u;
    return lookup(key, u) ? Insert::Existed : Insert::Full;
  }
  switch (claim(key, ut)) {
    case Claim::Inserted:
      size_.fetch_add(1, std::memory_order_relaxed);
      return Insert::Inserted;
    case Claim::Existed:
      used_.fetch_sub(1, std::memory_order_relaxed);
      return Insert::Existed;
    default:
      used_.fetch_sub(1, std::memory_order_relaxed);
      return Insert::Full;
  }
}

std::size_t ContactHistory::insert_batch(const std::uint64_t* keys, const double* ut, std::size_t n) {
  if (n == 0) return 0;
  // Reserve room for all n before claiming, so the load limit holds under concurrency;
  // what is not used (keys already present) is given back at the end.
  std::size_t room = n;
  const std::size_t before = used_.fetch_add(n, std::memory_order_relaxed);
  if (before + n > max_load()) {
    room = before >= max_load() ? 0 : max_load() - before;
    used_.fetch_sub(n - room, std::memory_order_relaxed);
  }
  constexpr std::size_t kAhead = 8;
  for (std::size_t e = 0; e < std::min(n, kAhead); ++e) prefetch(keys[e]);
  std::size_t inserted = 0, full = 0;
  for (std::size_t e = 0; e < n; ++e) {
    if (e + kAhead < n) prefetch(keys[e + kAhead]);
    if (inserted == room) {  // out of reserved room: count what is left out
      double u;
      if (!lookup(keys[e], u)) ++full;
      continue;
    }
    switch (claim(keys[e], ut[e])) {
      case Claim::Inserted:
        ++inserted;
        break;
      case Claim::Existed:
        break;
      case Claim::Full:
        ++full;
        break;
    }
  }
  used_.fetch_sub(room - inserted, std::memory_order_relaxed);
  size_.fetch_add(inserted, std::memory_order_relaxed);
  return full;
}

bool ContactHistory::lookup(std::uint64_t key, double& ut) const {
  const std::size_t mask = capacity_ - 1;
  std::size_t s = mix(key) & mask;
  for (std::size_t probe = 0; probe < capacity_; ++probe, s = (s + 1) & mask) {
    const std::uint64_t k = slots_[s].key.load(std::memory_order_acquire);
    if (k == kEmpty) return false;
    if (k != key) continue;
    std::uint64_t v;
    while ((v = slots_[s].value.load(std::memory_order_acquire)) == kPending) {
    }
    ut = std::bit_cast<double>(v);
    return true;
  }
  return false;
}

bool ContactHistory::find(std::uint64_t key, double& ut) const { return lookup(key, ut); }

void ContactHistory::find_batch(const std::uint64_t* keys, std::size_t n, double* ut, std::uint8_t* found) const {
  constexpr std::size_t kAhead = 8;
  for (std::size_t e = 0; e < std::min(n, kAhead); ++e) prefetch(keys[e]);
  for (std::size_t e = 0; e < n; ++e) {
    if (e + kAhead < n) prefetch(keys[e + kAhead]);
    double u = 0.0;
    found[e] = lookup(keys[e], u) ? 1 : 0;
    ut[e] = u;
  }
}

bool ContactHistory::erase(std::uint64_t key) {
  const std::size_t mask = capacity_ - 1;
  std::size_t s = mix(key) & mask;
  for (std::size_t probe = 0; probe < capacity_; ++probe, s = (s + 1) & mask) {
    std::uint64_t k = slots_[s].key.load(std::memory_order_acquire);
    if (k == kEmpty) return false;
    if (k != key) continue;
    if (slots_[s].key.compare_exchange_strong(k, kTombstone, std::memory_order_acq_rel)) {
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
    const std::uint64_t k = slots_[s].key.load(std::memory_order_acquire);
    if (k == kEmpty || k == kTombstone) continue;
    std::uint64_t v;
    while ((v = slots_[s].value.load(std::memory_order_acquire)) == kPending) {
    }
    out.emplace_back(k, std::bit_cast<double>(v));
  }
  return out;
}

}  // namespace jamdem
