#pragma once
// Tangential-history hash: open addressing with linear probing, keyed by a 64-bit key
// built from the pair of stable particle ids (pair_key) or from a particle id and a wall
// (wall_key); the value is u^t.
//
// Concurrency: insert, find and erase may run from many threads at once. A slot is claimed
// by compare-and-swap on its key (empty -> key); the value is then published with a
// release store. A reader that finds the key before the value is published waits for that
// one store (the writer is between two instructions). Erase replaces the key by a
// tombstone; tombstones are never reused by insert (that could duplicate a key under
// concurrency) and disappear at clear() or grow(). Nothing else is blocking.
// Capacity: a power of two; insert refuses (returns Full) beyond 3/4 load. grow() and
// reserve() are *not* concurrent: the caller grows between parallel phases and re-inserts;
// if memory runs out the run stops with a message. History is never dropped silently.
// Layout: key and value share one 16-byte slot, so a probe touches one cache line.
// Batches: insert_batch and find_batch take many keys at once, prefetch the slots a few
// keys ahead and update the shared counters once per batch; at a list rebuild the table
// is far larger than the caches, and one miss per key in flight at a time was most of the
// rebuild's cost.
#include <atomic>
#include <bit>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace jamdem {

inline constexpr std::uint32_t kFirstWallId = 0xFFFFFFF0u;  // ids must be below this
inline constexpr std::uint64_t pair_key(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t{a} << 32) | b : (std::uint64_t{b} << 32) | a;
}
inline constexpr std::uint64_t wall_key(std::uint32_t id, int wall) {
  return (std::uint64_t{id} << 32) | (kFirstWallId + static_cast<std::uint32_t>(wall));
}
inline constexpr bool key_is_wall(std::uint64_t key) { return static_cast<std::uint32_t>(key) >= kFirstWallId; }

class ContactHistory {
 public:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  static constexpr std::uint64_t kTombstone = ~std::uint64_t{0} - 1;

  enum class Insert { Inserted, Existed, Full };

  explicit ContactHistory(std::size_t capacity = 1024);
  // Copies hold the same live entries (not thread-safe: between parallel phases only).
  ContactHistory(const ContactHistory& other);
  ContactHistory& operator=(const ContactHistory& other);

  // Thread-safe.
  Insert insert(std::uint64_t key, double ut);
  bool find(std::uint64_t key, double& ut) const;
  // insert for keys[0..n): returns how many could not be inserted for lack of room (those
  // keys are left out; the caller grows and retries). Keys already present are kept.
  std::size_t insert_batch(const std::uint64_t* keys, const double* ut, std::size_t n);
  // find for keys[0..n): found[e] = 1 and ut[e] set when present, else found[e] = 0, ut[e] = 0.
  void find_batch(const std::uint64_t* keys, std::size_t n, double* ut, std::uint8_t* found) const;
  bool erase(std::uint64_t key);

  // Not thread-safe: between parallel phases only.
  void clear();
  void release();                     // frees the table (capacity 0: finds fail, an insert grows it again)
  void reserve(std::size_t entries);  // clears, capacity >= entries / load limit
  void grow();                        // doubles capacity, keeps live entries

  std::size_t size() const { return size_.load(std::memory_order_relaxed); }
  std::size_t capacity() const { return capacity_; }
  std::size_t tombstones() const { return tombstones_.load(std::memory_order_relaxed); }

  // Live entries as (key, u^t), in slot order (not a deterministic order: sort if needed).
  std::vector<std::pair<std::uint64_t, double>> entries() const;

 private:
  static std::uint64_t mix(std::uint64_t k) {  // splitmix64 finaliser
    k ^= k >> 30;
    k *= 0xbf58476d1ce4e5b9ull;
    k ^= k >> 27;
    k *= 0x94d049bb133111ebull;
    k ^= k >> 31;
    return k;
  }
  struct alignas(16) Slot {
    std::atomic<std::uint64_t> key;
    std::atomic<std::uint64_t> value;  // bits of u^t
  };
  enum class Claim { Inserted, Existed, Full };
  Claim claim(std::uint64_t key, double ut);
  bool lookup(std::uint64_t key, double& ut) const;
  void prefetch(std::uint64_t key) const { __builtin_prefetch(&slots_[mix(key) & (capacity_ - 1)]); }
  void allocate(std::size_t capacity);
  std::size_t max_load() const { return capacity_ - capacity_ / 4; }

  std::size_t capacity_ = 0;
  std::unique_ptr<Slot[]> slots_;
  std::atomic<std::size_t> size_{0};
  std::atomic<std::size_t> used_{0};  // live + tombstones: what probing sees
  std::atomic<std::size_t> tombstones_{0};
};

}  // namespace jamdem
