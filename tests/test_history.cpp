// ContactHistory (the lock-free u^t hash) and the tangential history of a running System.
//
// Hash: concurrent insert/find/erase from std::threads, growth past the load limit,
// deletion with tombstones, the key functions. System: u^t of sustained sliding contacts
// survives a forced rebuild with reordering bit for bit; a reordered run has the same
// contact keys as an unreordered one; an ended contact leaves the history.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/contact_history.hpp"
#include "kernels/state_hash.hpp"
#include "kernels/system.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

// A value per (key, writer) that no other (key, writer) shares: lets a reader tell which
// writer's insert won and that the value arrived whole.
double value_of(std::uint64_t key, int writer) {
  return static_cast<double>(key % 1000003) + 0.125 * writer + 1.0e-7 * static_cast<double>(key % 977);
}

std::vector<std::uint64_t> pair_keys(std::uint32_t first_id, std::size_t count) {
  std::vector<std::uint64_t> k;
  for (std::size_t n = 0; n < count; ++n) {
    const auto a = static_cast<std::uint32_t>(first_id + n);
    k.push_back(pair_key(a, a * 7u + 3u));
  }
  return k;
}

// Runs f(t) on `threads` std::threads released together.
template <class F>
void run_threads(int threads, F f) {
  std::atomic<int> ready{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      ready.fetch_add(1);
      while (ready.load() < threads) std::this_thread::yield();
      f(t);
    });
  for (auto& th : pool) th.join();
}

// ---- keys ----

TEST(HistoryKeys, PairKeyIsSymmetricAndInjective) {
  std::mt19937_64 g(11);
  std::set<std::uint64_t> keys;
  std::set<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (int n = 0; n < 20000; ++n) {
    const auto a = static_cast<std::uint32_t>(g() % (kFirstWallId));
    const auto b = static_cast<std::uint32_t>(g() % 5000);
    if (a == b) continue;
    EXPECT_EQ(pair_key(a, b), pair_key(b, a));
    EXPECT_FALSE(key_is_wall(pair_key(a, b)));
    pairs.insert({std::min(a, b), std::max(a, b)});
    keys.insert(pair_key(a, b));
  }
  EXPECT_EQ(keys.size(), pairs.size()) << "two different pairs share a key";
  // The extremes of the id range.
  const std::uint32_t top = kFirstWallId - 1;
  EXPECT_EQ(pair_key(0, top), pair_key(top, 0));
  EXPECT_NE(pair_key(0, top), pair_key(top - 1, top));
  EXPECT_FALSE(key_is_wall(pair_key(top - 1, top)));
}

TEST(HistoryKeys, WallKeysAreDistinctFromPairKeysAndFromEachOther) {
  const std::uint32_t top = kFirstWallId - 1;
  std::set<std::uint64_t> walls;
  std::vector<std::uint32_t> ids = {0, 1, 2, 3, 17, 1000, 65535, 65536, top - 1, top};
  for (auto id : ids)
    for (int w = 0; w < kNumWalls; ++w) {
      const std::uint64_t k = wall_key(id, w);
      EXPECT_TRUE(key_is_wall(k)) << id << " " << w;
      EXPECT_NE(k, ContactHistory::kEmpty);
      EXPECT_NE(k, ContactHistory::kTombstone);
      walls.insert(k);
      for (auto a : ids)
        for (auto b : ids)
          if (a != b) {
            EXPECT_NE(k, pair_key(a, b)) << "wall key (" << id << ", " << w << ")";
          }
    }
  EXPECT_EQ(walls.size(), ids.size() * kNumWalls);
  for (auto a : ids)
    for (auto b : ids)
      if (a != b) {
        EXPECT_NE(pair_key(a, b), ContactHistory::kEmpty);
        EXPECT_NE(pair_key(a, b), ContactHistory::kTombstone);
      }
}

// The hash keys a pair symmetrically, so u^t must not depend on which disk is the list's
// first member: the same two disks stored in either order evolve bit for bit alike.
TEST(HistoryKeys, PairUtDoesNotDependOnTheRoles) {
  for (auto arm : {TorqueArm::HalfDiameter, TorqueArm::ContactPoint}) {
    const test::Disk a{3, 4.5, 4.5, 0.2, 0.05, 1.5, 1.0};
    const test::Disk b{9, 5.4, 4.8, -0.1, -0.05, 0.7, 1.0 / 1.4};
    test::Setup st;
    st.width = 10.0;
    st.law.torque_arm = arm;
    System s1, s2;
    test::make_system(s1, {a, b}, st);
    test::make_system(s2, {b, a}, st);  // same cell: storage order decides the roles
    auto b1 = make_backend("scalar", 1), b2 = make_backend("scalar", 1);
    bool touched = false;
    for (int k = 0; k < 120; ++k) {
      b1->step(s1);
      b2->step(s2);
      touched = touched || !sorted_history(s1).empty();
    }
    ASSERT_TRUE(touched) << "the disks should have been in contact";
    ASSERT_EQ(s1.p.id[s1.nl.i[0]], 3u);
    ASSERT_EQ(s2.p.id[s2.nl.i[0]], 9u);
    EXPECT_EQ(state_hash(s1), state_hash(s2));
    const auto h1 = sorted_history(s1), h2 = sorted_history(s2);
    ASSERT_EQ(h1.size(), h2.size());
    for (std::size_t k = 0; k < h1.size(); ++k) {
      EXPECT_EQ(h1[k].first, h2[k].first);
      EXPECT_EQ(std::bit_cast<std::uint64_t>(h1[k].second), std::bit_cast<std::uint64_t>(h2[k].second));
    }
  }
}

// ---- single-thread behaviour ----

TEST(ContactHistory, InsertFindAndExisted) {
  ContactHistory h(64);
  const auto keys = pair_keys(5, 40);
  for (auto k : keys) EXPECT_EQ(h.insert(k, value_of(k, 0)), ContactHistory::Insert::Inserted);
  EXPECT_EQ(h.size(), keys.size());
  for (auto k : keys) {
    // A second insert reports Existed and leaves the first value.
    EXPECT_EQ(h.insert(k, -1.0), ContactHistory::Insert::Existed);
    double u = 0;
    ASSERT_TRUE(h.find(k, u));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(u), std::bit_cast<std::uint64_t>(value_of(k, 0)));
  }
  double u = 0;
  EXPECT_FALSE(h.find(pair_key(1, 2), u));
  EXPECT_FALSE(h.find(wall_key(5, 0), u));
  // Signed zero, tiny and huge values come back bit for bit.
  for (double v : {-0.0, 0.0, 4.9e-324, -1e300, 1.0 / 3.0}) {
    const auto k = wall_key(8, 1);
    ContactHistory one(16);
    ASSERT_EQ(one.insert(k, v), ContactHistory::Insert::Inserted);
    ASSERT_TRUE(one.find(k, u));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(u), std::bit_cast<std::uint64_t>(v));
  }
}

TEST(ContactHistory, InsertBeyondCapacityReturnsFullAndGrowKeepsEverything) {
  ContactHistory h(16);
  ASSERT_EQ(h.capacity(), 16u);
  const std::size_t limit = 16 - 16 / 4;  // 3/4 load
  const auto keys = pair_keys(100, 5000);
  std::size_t inserted = 0;
  for (std::size_t n = 0; n < limit; ++n) {
    ASSERT_EQ(h.insert(keys[n], value_of(keys[n], 0)), ContactHistory::Insert::Inserted);
    ++inserted;
  }
  EXPECT_EQ(h.insert(keys[limit], value_of(keys[limit], 0)), ContactHistory::Insert::Full);
  EXPECT_EQ(h.size(), limit) << "a refused insert must not change the size";
  double u;
  EXPECT_FALSE(h.find(keys[limit], u));
  std::size_t grows = 0;
  for (std::size_t n = limit; n < keys.size(); ++n) {
    auto r = h.insert(keys[n], value_of(keys[n], 0));
    while (r == ContactHistory::Insert::Full) {
      const std::size_t before = h.capacity(), size = h.size();
      h.grow();
      ++grows;
      EXPECT_EQ(h.capacity(), 2 * before);
      EXPECT_EQ(h.size(), size);
      // everything inserted so far is still there, exactly
      for (std::size_t m = 0; m < n; ++m) {
        ASSERT_TRUE(h.find(keys[m], u)) << "key " << m << " lost in grow()";
        ASSERT_EQ(u, value_of(keys[m], 0));
      }
      r = h.insert(keys[n], value_of(keys[n], 0));
    }
    ASSERT_EQ(r, ContactHistory::Insert::Inserted);
  }
  EXPECT_GE(grows, 8u);  // 16 -> 8192
  EXPECT_EQ(h.size(), keys.size());
  EXPECT_LE(h.size(), h.capacity() - h.capacity() / 4);
  const auto e = h.entries();
  EXPECT_EQ(e.size(), keys.size());
  std::map<std::uint64_t, double> m(e.begin(), e.end());
  EXPECT_EQ(m.size(), keys.size());
  for (auto k : keys) EXPECT_EQ(m.at(k), value_of(k, 0));
}

TEST(ContactHistory, ReserveSizesForTheLoadLimit) {
  ContactHistory h;
  h.reserve(3000);
  EXPECT_GE(h.capacity() - h.capacity() / 4, 3000u);
  EXPECT_EQ(h.size(), 0u);
  for (auto k : pair_keys(1, 3000)) ASSERT_EQ(h.insert(k, 1.0), ContactHistory::Insert::Inserted);
  h.reserve(10);  // clears
  EXPECT_EQ(h.size(), 0u);
  double u;
  EXPECT_FALSE(h.find(pair_keys(1, 1)[0], u));
}

TEST(ContactHistory, EraseAndTombstonesKeepProbingIntact) {
  // A nearly full small table: long probe chains, so erased slots lie inside the chains
  // of surviving keys.
  ContactHistory h(64);
  const auto keys = pair_keys(1, 48);  // exactly the 3/4 load of 64
  for (auto k : keys) ASSERT_EQ(h.insert(k, value_of(k, 0)), ContactHistory::Insert::Inserted);
  ASSERT_EQ(h.insert(pair_key(90000, 90001), 0.0), ContactHistory::Insert::Full);
  for (std::size_t n = 0; n < keys.size(); n += 2) EXPECT_TRUE(h.erase(keys[n]));
  EXPECT_EQ(h.size(), keys.size() / 2);
  EXPECT_EQ(h.tombstones(), keys.size() / 2);
  double u;
  for (std::size_t n = 0; n < keys.size(); ++n) {
    if (n % 2 == 0) {
      EXPECT_FALSE(h.find(keys[n], u)) << "erased key " << n << " still found";
      EXPECT_FALSE(h.erase(keys[n])) << "erasing twice must report false";
    } else {
      ASSERT_TRUE(h.find(keys[n], u)) << "key " << n << " lost behind a tombstone";
      EXPECT_EQ(u, value_of(keys[n], 0));
    }
  }
  EXPECT_FALSE(h.erase(pair_key(77777, 77778)));
  // Tombstones are not reused: the table is still at its load limit.
  EXPECT_EQ(h.insert(keys[0], 5.0), ContactHistory::Insert::Full);
  // grow() drops tombstones and keeps the live entries.
  h.grow();
  EXPECT_EQ(h.tombstones(), 0u);
  EXPECT_EQ(h.size(), keys.size() / 2);
  for (std::size_t n = 0; n < keys.size(); ++n) EXPECT_EQ(h.find(keys[n], u), n % 2 == 1);
  // A re-inserted erased key is new (not Existed) and carries the new value.
  EXPECT_EQ(h.insert(keys[0], 5.0), ContactHistory::Insert::Inserted);
  ASSERT_TRUE(h.find(keys[0], u));
  EXPECT_EQ(u, 5.0);
  h.clear();
  EXPECT_EQ(h.size(), 0u);
  EXPECT_EQ(h.tombstones(), 0u);
  for (auto k : keys) EXPECT_FALSE(h.find(k, u));
}

TEST(ContactHistory, EraseThenReinsertSameKeyBeforeGrow) {
  ContactHistory h(64);
  const auto keys = pair_keys(3, 10);
  for (auto k : keys) h.insert(k, 1.0);
  ASSERT_TRUE(h.erase(keys[4]));
  // The key is gone; inserting it again places it once (not twice, not Existed).
  EXPECT_EQ(h.insert(keys[4], 2.0), ContactHistory::Insert::Inserted);
  EXPECT_EQ(h.insert(keys[4], 3.0), ContactHistory::Insert::Existed);
  double u;
  ASSERT_TRUE(h.find(keys[4], u));
  EXPECT_EQ(u, 2.0);
  std::size_t count = 0;
  for (const auto& [k, v] : h.entries()) count += k == keys[4];
  EXPECT_EQ(count, 1u);
  EXPECT_EQ(h.size(), keys.size());
}

// ---- concurrency ----

// Batches behave as the same single operations in sequence: present keys are kept (not
// overwritten), the room limit is honoured and reported, find_batch zeroes what is absent.
TEST(ContactHistory, BatchesMatchSingleOperations) {
  const auto keys = pair_keys(500, 3000);
  std::vector<double> vals(keys.size());
  for (std::size_t n = 0; n < keys.size(); ++n) vals[n] = value_of(keys[n], 0);
  ContactHistory single, batch;
  single.reserve(keys.size());
  batch.reserve(keys.size());
  for (std::size_t n = 0; n < 1000; ++n) single.insert(keys[n], vals[n]);
  EXPECT_EQ(batch.insert_batch(keys.data(), vals.data(), 1000), 0u);
  // a second batch overlapping the first (500..1999) with other values: 500 new, 500 kept
  std::vector<double> other(keys.size(), -7.0);
  for (std::size_t n = 500; n < 2000; ++n) single.insert(keys[n], other[n]);
  EXPECT_EQ(batch.insert_batch(keys.data() + 500, other.data() + 500, 1500), 0u);
  EXPECT_EQ(batch.size(), single.size());
  EXPECT_EQ(batch.size(), 2000u);
  std::vector<double> got(keys.size(), 99.0);
  std::vector<std::uint8_t> found(keys.size(), 7);
  batch.find_batch(keys.data(), keys.size(), got.data(), found.data());
  for (std::size_t n = 0; n < keys.size(); ++n) {
    double u = 0.0;
    const bool f = single.find(keys[n], u);
    ASSERT_EQ(found[n], f ? 1 : 0) << n;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(got[n]), std::bit_cast<std::uint64_t>(f ? u : 0.0)) << n;
  }
  EXPECT_EQ(got[10], vals[10]);       // first batch's value
  EXPECT_EQ(got[600], vals[600]);     // kept: present before the second batch
  EXPECT_EQ(got[1500], other[1500]);  // new in the second batch
  EXPECT_EQ(found[2500], 0);
}

TEST(ContactHistory, BatchBeyondRoomReportsWhatWasLeftOut) {
  ContactHistory h(64);
  const std::size_t limit = 64 - 64 / 4;
  const auto keys = pair_keys(40, 100);
  std::vector<double> vals(keys.size());
  for (std::size_t n = 0; n < keys.size(); ++n) vals[n] = value_of(keys[n], 1);
  EXPECT_EQ(h.insert_batch(keys.data(), vals.data(), 40), 0u);
  // 40 present + 60 new, room for limit - 40: the rest is reported, nothing is overwritten
  EXPECT_EQ(h.insert_batch(keys.data(), vals.data(), keys.size()), keys.size() - limit);
  EXPECT_EQ(h.size(), limit);
  // after growing enough, the left-out keys go in and everything is exact
  while (h.capacity() - h.capacity() / 4 < keys.size()) h.grow();
  EXPECT_EQ(h.insert_batch(keys.data(), vals.data(), keys.size()), 0u);
  EXPECT_EQ(h.size(), keys.size());
  for (std::size_t n = 0; n < keys.size(); ++n) {
    double u;
    ASSERT_TRUE(h.find(keys[n], u));
    EXPECT_EQ(u, vals[n]);
  }
}

TEST(ContactHistoryConcurrent, OverlappingBatchesFromManyThreads) {
  constexpr int kThreads = 4;
  const auto keys = pair_keys(77, 20000);
  ContactHistory h;
  h.reserve(keys.size());
  std::vector<std::size_t> full(kThreads, 0);
  run_threads(kThreads, [&](int t) {
    // thread t inserts keys [t * 4000, t * 4000 + 8000): neighbours overlap by half
    const std::size_t b = static_cast<std::size_t>(t) * 4000;
    std::vector<double> v(8000);
    for (std::size_t n = 0; n < 8000; ++n) v[n] = value_of(keys[b + n], 0);
    for (std::size_t c = 0; c < 8000; c += 333)
      full[t] += h.insert_batch(keys.data() + b + c, v.data() + c, std::min<std::size_t>(333, 8000 - c));
  });
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(full[t], 0u);
  const std::size_t covered = 3 * 4000 + 8000;
  EXPECT_EQ(h.size(), covered);
  std::vector<double> got(keys.size());
  std::vector<std::uint8_t> found(keys.size());
  h.find_batch(keys.data(), keys.size(), got.data(), found.data());
  for (std::size_t n = 0; n < keys.size(); ++n) {
    ASSERT_EQ(found[n], n < covered ? 1 : 0) << n;
    if (n < covered) {
      ASSERT_EQ(got[n], value_of(keys[n], 0)) << n;
    }
  }
}

TEST(ContactHistoryConcurrent, InsertDisjointAndOverlappingThenFind) {
  constexpr int kThreads = 4;
  constexpr std::size_t kOwn = 6000, kShared = 6000;
  for (int round = 0; round < 5; ++round) {
    std::vector<std::vector<std::uint64_t>> own(kThreads);
    for (int t = 0; t < kThreads; ++t)
      own[t] = pair_keys(static_cast<std::uint32_t>(1000000 * (t + 1) + round * 17), kOwn);
    const auto shared = pair_keys(static_cast<std::uint32_t>(10 + round), kShared);
    ContactHistory h;
    h.reserve(kThreads * kOwn + kShared);
    // won[t][k]: thread t's insert of shared[k] returned Inserted.
    std::vector<std::vector<char>> won(kThreads, std::vector<char>(kShared, 0));
    std::vector<std::size_t> full(kThreads, 0), bad_own(kThreads, 0), torn(kThreads, 0);
    run_threads(kThreads, [&](int t) {
      // interleave own and shared keys; shared keys in a thread-specific order
      std::vector<std::size_t> order(kShared);
      for (std::size_t k = 0; k < kShared; ++k) order[k] = k;
      std::mt19937_64 g(static_cast<std::uint64_t>(t * 31 + round));
      std::shuffle(order.begin(), order.end(), g);
      for (std::size_t k = 0; k < kShared; ++k) {
        const auto rs = h.insert(shared[order[k]], value_of(shared[order[k]], t));
        if (rs == ContactHistory::Insert::Inserted) won[t][order[k]] = 1;
        if (rs == ContactHistory::Insert::Full) ++full[t];
        const auto ro = h.insert(own[t][k], value_of(own[t][k], t));
        if (ro != ContactHistory::Insert::Inserted) ++bad_own[t];
        // a concurrent find of a key some thread may be publishing right now
        double u;
        const auto probe = shared[(order[k] + 1) % kShared];
        if (h.find(probe, u)) {
          bool ok = false;
          for (int w = 0; w < kThreads; ++w) ok = ok || u == value_of(probe, w);
          if (!ok) ++torn[t];
        }
      }
    });
    for (int t = 0; t < kThreads; ++t) {
      EXPECT_EQ(full[t], 0u) << "thread " << t;
      EXPECT_EQ(bad_own[t], 0u) << "thread " << t << ": a disjoint key was not Inserted";
      EXPECT_EQ(torn[t], 0u) << "thread " << t << ": a concurrent find saw a value no writer wrote";
    }
    ASSERT_EQ(h.size(), kThreads * kOwn + kShared);
    std::vector<int> winner(kShared, -1);
    for (std::size_t k = 0; k < kShared; ++k) {
      int wins = 0;
      for (int t = 0; t < kThreads; ++t)
        if (won[t][k]) {
          ++wins;
          winner[k] = t;
        }
      ASSERT_EQ(wins, 1) << "shared key " << k << " inserted " << wins << " times (round " << round << ")";
    }
    // No duplicate keys in the table.
    const auto e = h.entries();
    std::set<std::uint64_t> distinct;
    for (const auto& [k, v] : e) distinct.insert(k);
    EXPECT_EQ(distinct.size(), e.size());
    EXPECT_EQ(e.size(), h.size());
    // Concurrent finds: every key found with the winner's value, bit for bit.
    std::vector<std::size_t> wrong(kThreads, 0);
    run_threads(kThreads, [&](int t) {
      double u;
      for (std::size_t k = 0; k < kShared; ++k) {
        const std::size_t kk = (k + static_cast<std::size_t>(t) * 1500) % kShared;
        if (!h.find(shared[kk], u) || u != value_of(shared[kk], winner[kk])) ++wrong[t];
      }
      for (int o = 0; o < kThreads; ++o)
        for (auto key : own[o])
          if (!h.find(key, u) || u != value_of(key, o)) ++wrong[t];
      if (h.find(pair_key(4000000000u, 4000000001u), u)) ++wrong[t];
    });
    for (int t = 0; t < kThreads; ++t) EXPECT_EQ(wrong[t], 0u) << "thread " << t;
  }
}

// The documented protocol for a full table: inserts in parallel, Full ones are kept aside,
// the caller grows between phases and re-inserts. Nothing may be lost or duplicated.
TEST(ContactHistoryConcurrent, FullUnderConcurrencyThenGrowBetweenPhases) {
  constexpr int kThreads = 4;
  constexpr std::size_t kPer = 3000;
  ContactHistory h(256);
  std::vector<std::vector<std::uint64_t>> keys(kThreads);
  for (int t = 0; t < kThreads; ++t) keys[t] = pair_keys(static_cast<std::uint32_t>(50000 * (t + 1)), kPer);
  std::vector<std::vector<std::uint64_t>> pending = keys;
  int phases = 0;
  std::size_t total_full = 0;
  while (true) {
    std::vector<std::vector<std::uint64_t>> refused(kThreads);
    std::vector<std::size_t> existed(kThreads, 0);
    run_threads(kThreads, [&](int t) {
      for (auto k : pending[t]) {
        const auto r = h.insert(k, value_of(k, t));
        if (r == ContactHistory::Insert::Full) refused[t].push_back(k);
        if (r == ContactHistory::Insert::Existed) ++existed[t];
      }
    });
    for (int t = 0; t < kThreads; ++t) EXPECT_EQ(existed[t], 0u);
    std::size_t left = 0;
    for (int t = 0; t < kThreads; ++t) left += refused[t].size();
    total_full += left;
    EXPECT_LE(h.size(), h.capacity() - h.capacity() / 4) << "load limit broken under concurrency";
    if (left == 0) break;
    h.grow();
    pending = refused;
    ASSERT_LT(++phases, 20);
  }
  EXPECT_GT(total_full, 0u) << "the table should have filled at least once";
  EXPECT_EQ(h.size(), kThreads * kPer);
  double u;
  for (int t = 0; t < kThreads; ++t)
    for (auto k : keys[t]) {
      ASSERT_TRUE(h.find(k, u));
      ASSERT_EQ(u, value_of(k, t));
    }
}

TEST(ContactHistoryConcurrent, EraseWhileOthersFind) {
  constexpr int kThreads = 4;
  ContactHistory h;
  const auto keys = pair_keys(7, 20000);
  h.reserve(keys.size());
  for (auto k : keys) ASSERT_EQ(h.insert(k, value_of(k, 0)), ContactHistory::Insert::Inserted);
  // Threads 0, 1 erase the keys n % 4 == 0 and == 1; threads 2, 3 look up the survivors
  // (n % 4 >= 2) the whole time: tombstones appearing in their chains must not hide them.
  std::vector<std::size_t> erased(kThreads, 0), missed(kThreads, 0);
  run_threads(kThreads, [&](int t) {
    if (t < 2) {
      for (std::size_t n = static_cast<std::size_t>(t); n < keys.size(); n += 4) erased[t] += h.erase(keys[n]);
    } else {
      double u;
      for (int pass = 0; pass < 3; ++pass)
        for (std::size_t n = static_cast<std::size_t>(t); n < keys.size(); n += 2)
          if (n % 4 >= 2 && (!h.find(keys[n], u) || u != value_of(keys[n], 0))) ++missed[t];
    }
  });
  EXPECT_EQ(erased[0] + erased[1], keys.size() / 2);
  EXPECT_EQ(missed[2] + missed[3], 0u);
  EXPECT_EQ(h.size(), keys.size() / 2);
  double u;
  for (std::size_t n = 0; n < keys.size(); ++n) EXPECT_EQ(h.find(keys[n], u), n % 4 >= 2) << n;
  // Concurrent erase of the same keys: each erased exactly once.
  std::vector<std::size_t> wins(kThreads, 0);
  run_threads(kThreads, [&](int t) {
    for (std::size_t n = 2; n < keys.size(); n += 4) wins[t] += h.erase(keys[n]);
  });
  EXPECT_EQ(wins[0] + wins[1] + wins[2] + wins[3], keys.size() / 4);
  EXPECT_EQ(h.size(), keys.size() / 4);
}

// ---- the history of a running system ----

// A channel 1.97 high: disks of diameter 1 stacked two high overlap the walls and each
// other by 0.01 (a static equilibrium), and a disk of diameter 2 alone overlaps both walls.
// Spin makes every contact slide, so u^t changes every step and the contacts last.
struct Channel {
  System s;
  std::unique_ptr<Backend> backend = make_backend("scalar", 1);
  static constexpr std::uint32_t kBottom = 5, kTop = 2, kBig = 0, kFree = 1;
  explicit Channel(IntegratorKind kind, int reorder_every) {
    test::Setup st;
    st.width = 20.0;
    st.integrator = kind;
    st.reorder_every = reorder_every;
    // storage order differs from cell order: big (x = 15), top, bottom (x = 3), free (x = 12)
    test::make_system(s,
                      {{kBig, 15.0, 0.985, -0.2, 0.0, 0.5, 2.0},
                       {kTop, 3.0, 1.48, 0.3, 0.0, 1.0, 1.0},
                       {kBottom, 3.0, 0.49, 0.3, 0.0, 1.0, 1.0},
                       {kFree, 12.0, 0.985, -0.05, 0.0, 0.0, 1.0 / 1.4}},
                      st);
    s.box = Box{0.0, 20.0, 0.0, 1.97};
  }
  std::set<std::uint64_t> expected_keys() const {
    return {pair_key(kBottom, kTop), wall_key(kBottom, 2), wall_key(kTop, 3), wall_key(kBig, 2), wall_key(kBig, 3)};
  }
};

std::set<std::uint64_t> keys_of(const std::vector<std::pair<std::uint64_t, double>>& h) {
  std::set<std::uint64_t> k;
  for (const auto& e : h) k.insert(e.first);
  return k;
}

void expect_same_bits(const std::vector<std::pair<std::uint64_t, double>>& a,
                      const std::vector<std::pair<std::uint64_t, double>>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].first, b[k].first) << what << " entry " << k;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a[k].second), std::bit_cast<std::uint64_t>(b[k].second))
        << what << " key " << a[k].first << ": " << a[k].second << " vs " << b[k].second;
  }
}

class SlidingHistory : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(SlidingHistory, ForcedRebuildWithReorderKeepsUt) {
  Channel c(GetParam(), /*reorder_every=*/0);  // no reordering yet: storage stays scrambled
  for (int k = 0; k < 60; ++k) c.backend->step(c.s);
  const auto before = sorted_history(c.s);
  ASSERT_EQ(keys_of(before), c.expected_keys());
  for (const auto& [key, u] : before) EXPECT_NE(u, 0.0) << "key " << key << " should be sliding";
  const std::size_t slot_big = test::slot_of(c.s, Channel::kBig);
  ASSERT_EQ(slot_big, 0u);
  const std::uint64_t builds = c.s.nl.builds;

  c.s.reorder_every = 1;
  c.backend->rebuild(c.s);
  EXPECT_EQ(c.s.nl.builds, builds + 1);
  EXPECT_NE(test::slot_of(c.s, Channel::kBig), slot_big) << "the rebuild should have reordered";
  expect_same_bits(sorted_history(c.s), before, "after a rebuild with reordering");
  // and again without reordering, and once more with it
  c.s.reorder_every = 0;
  c.backend->rebuild(c.s);
  expect_same_bits(sorted_history(c.s), before, "after a second rebuild");
  c.s.reorder_every = 1;
  c.backend->rebuild(c.s);
  expect_same_bits(sorted_history(c.s), before, "after a third rebuild");
}

// The forced rebuild must not change the physics: the rebuilt run and an untouched one
// agree to round-off (the summation order may differ) for many more steps; a lost u^t or a
// stale integrator history would show at the 1e-3 level at least.
TEST_P(SlidingHistory, ForcedRebuildDoesNotChangeTheTrajectory) {
  Channel a(GetParam(), 0), b(GetParam(), 0);
  for (int k = 0; k < 60; ++k) {
    a.backend->step(a.s);
    b.backend->step(b.s);
  }
  b.s.reorder_every = 1;
  b.backend->rebuild(b.s);
  for (int k = 0; k < 200; ++k) {
    a.backend->step(a.s);
    b.backend->step(b.s);
  }
  const auto ha = sorted_history(a.s), hb = sorted_history(b.s);
  ASSERT_EQ(keys_of(ha), a.expected_keys());
  ASSERT_EQ(keys_of(hb), keys_of(ha));
  for (std::size_t k = 0; k < ha.size(); ++k)
    EXPECT_NEAR(hb[k].second, ha[k].second, 1e-12 * (1 + std::fabs(ha[k].second))) << "key " << ha[k].first;
  for (std::uint32_t id : {Channel::kBig, Channel::kTop, Channel::kBottom, Channel::kFree}) {
    const auto ia = test::slot_of(a.s, id), ib = test::slot_of(b.s, id);
    EXPECT_NEAR(a.s.p.x[ia], b.s.p.x[ib], 1e-12) << id;
    EXPECT_NEAR(a.s.p.y[ia], b.s.p.y[ib], 1e-12) << id;
    EXPECT_NEAR(a.s.p.vx[ia], b.s.p.vx[ib], 1e-12) << id;
    EXPECT_NEAR(a.s.p.omega[ia], b.s.p.omega[ib], 1e-12) << id;
  }
}

// Every step rebuilds and reorders (skin tiny): u^t must still integrate continuously,
// i.e. agree with a run that rebuilds rarely.
TEST_P(SlidingHistory, RebuildEveryStepMatchesRareRebuilds) {
  Channel a(GetParam(), 1), b(GetParam(), 1);
  b.s.nl.skin = 1e-9;  // displacement beyond skin/2 at every step
  for (int k = 0; k < 150; ++k) {
    a.backend->step(a.s);
    b.backend->step(b.s);
  }
  EXPECT_GE(b.s.nl.builds, 150u);
  EXPECT_LT(a.s.nl.builds, 20u);
  const auto ha = sorted_history(a.s), hb = sorted_history(b.s);
  ASSERT_EQ(keys_of(ha), a.expected_keys());
  ASSERT_EQ(keys_of(hb), keys_of(ha));
  for (std::size_t k = 0; k < ha.size(); ++k)
    EXPECT_NEAR(hb[k].second, ha[k].second, 1e-12 * (1 + std::fabs(ha[k].second))) << "key " << ha[k].first;
}

INSTANTIATE_TEST_SUITE_P(Integrators, SlidingHistory, ::testing::Values(IntegratorKind::Adams, IntegratorKind::Verlet),
                         [](const auto& info) {
                           return std::string(info.param == IntegratorKind::Adams ? "Adams" : "Verlet");
                         });

// A generated gas: the same run with and without reordering has the same contact keys at
// every checkpoint. Values agree to round-off; whether they are bit-identical depends on
// whether the summation order changed, which is reported (not asserted).
TEST(ReorderedRun, SameContactKeysAsUnreordered) {
  const Scene sc = parse_scene("[particles]\ncount = 300\nphi = 0.5\nseed = 4\nspeed = 1.0\n[run]\nsteps = 400\n",
                               "reorder.toml", {});
  System a, b;
  build_system(sc, a);
  build_system(sc, b);
  a.reorder_every = 1;
  b.reorder_every = 0;
  auto ba = make_backend("scalar", 1), bb = make_backend("scalar", 1);
  double max_du = 0.0, max_dx = 0.0;
  std::size_t checkpoints_bit_equal = 0, checkpoints = 0, contacts_seen = 0;
  for (int k = 1; k <= 400; ++k) {
    ba->step(a);
    bb->step(b);
    if (k % 25 != 0) continue;
    const auto ha = sorted_history(a), hb = sorted_history(b);
    ASSERT_EQ(keys_of(ha), keys_of(hb)) << "contact sets differ at step " << k;
    contacts_seen += ha.size();
    bool equal = true;
    for (std::size_t e = 0; e < ha.size(); ++e) {
      max_du = std::max(max_du, std::fabs(ha[e].second - hb[e].second));
      equal = equal && std::bit_cast<std::uint64_t>(ha[e].second) == std::bit_cast<std::uint64_t>(hb[e].second);
    }
    for (std::size_t i = 0; i < a.p.n; ++i) {
      const auto j = test::slot_of(b, a.p.id[i]);
      max_dx = std::max(max_dx, std::fabs(a.p.x[i] - b.p.x[j]));
      equal = equal && a.p.x[i] == b.p.x[j];
    }
    checkpoints_bit_equal += equal;
    ++checkpoints;
  }
  EXPECT_GT(contacts_seen, 100u) << "the gas should have contacts to compare";
  EXPECT_LT(max_du, 1e-9);
  EXPECT_LT(max_dx, 1e-9);
  std::printf(
      "[reorder] reorder_every 1 vs 0, 300 disks, 400 steps: contact keys equal at %zu/%zu "
      "checkpoints; bit-identical state+history at %zu; max |du^t| = %.3g, max |dx| = %.3g\n",
      checkpoints, checkpoints, checkpoints_bit_equal, max_du, max_dx);
  RecordProperty("bit_equal_checkpoints", static_cast<int>(checkpoints_bit_equal));
}

// Reordering alone changes no bits: isolated colliding pairs (no disk ever has two pair
// contacts, so no summation order can differ) give the same state hash with and without
// reordering, although storage order and pair roles differ. Together with the test above,
// the differences seen in the gas come from the force summation order only.
TEST(ReorderedRun, BitIdenticalWhenNoSummationOrderCanDiffer) {
  std::mt19937_64 g(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<test::Disk> disks;
  std::uint32_t next_id = 0;
  for (int gx = 0; gx < 4; ++gx)
    for (int gy = 0; gy < 4; ++gy) {
      const double cx = 5.0 + 9.0 * gx + u(g), cy = 5.0 + 9.0 * gy + u(g);
      const double da = gx % 2 ? 1.0 : 1.0 / 1.4, db = gy % 2 ? 1.0 : 1.0 / 1.4;
      disks.push_back({next_id++, cx - 0.6, cy, 0.5, 0.1 * u(g), u(g), da});
      disks.push_back({next_id++, cx + 0.6, cy + 0.2 * u(g), -0.5, 0.1 * u(g), u(g), db});
    }
  std::vector<std::uint32_t> ids(disks.size());
  for (std::size_t k = 0; k < ids.size(); ++k) ids[k] = static_cast<std::uint32_t>(3 * k + 1);
  std::shuffle(ids.begin(), ids.end(), g);
  for (std::size_t k = 0; k < disks.size(); ++k) disks[k].id = ids[k];
  std::shuffle(disks.begin(), disks.end(), g);
  for (auto kind : {IntegratorKind::Adams, IntegratorKind::Verlet}) {
    test::Setup st;
    st.width = 40.0;
    st.integrator = kind;
    System a, b;
    st.reorder_every = 1;
    test::make_system(a, disks, st);
    st.reorder_every = 0;
    test::make_system(b, disks, st);
    auto ba = make_backend("scalar", 1), bb = make_backend("scalar", 1);
    std::size_t max_contacts_per_disk = 0, contact_steps = 0;
    for (int k = 0; k < 300; ++k) {
      ba->step(a);
      bb->step(b);
      std::vector<std::size_t> count(a.p.n, 0);
      for (std::size_t e = 0; e < a.nl.size(); ++e)
        if (a.nl.active[e]) {
          ++count[a.nl.i[e]];
          ++count[a.nl.j[e]];
          ++contact_steps;
        }
      for (auto c : count) max_contacts_per_disk = std::max(max_contacts_per_disk, c);
    }
    ASSERT_EQ(max_contacts_per_disk, 1u) << "the pairs were meant to stay isolated";
    EXPECT_GT(contact_steps, 16u * 50u) << "every pair should have collided";
    EXPECT_GT(a.nl.builds, 1u);
    std::size_t moved = 0;
    for (std::size_t i = 0; i < a.p.n; ++i) moved += a.p.id[i] != b.p.id[i];
    EXPECT_GT(moved, 0u) << "the reordered run should store the disks in another order";
    EXPECT_EQ(state_hash(a), state_hash(b)) << (kind == IntegratorKind::Adams ? "Adams" : "Verlet");
  }
}

TEST(EndedContacts, PairHistoryIsRemovedAfterSeparation) {
  for (auto kind : {IntegratorKind::Adams, IntegratorKind::Verlet}) {
    System s;
    test::Setup st;
    st.width = 10.0;
    st.integrator = kind;
    // head on, with a tangential offset so that u^t is non-zero during the contact
    test::make_system(s, {{3, 4.4, 5.0, 0.5, 0.05, 0, 1.0}, {8, 5.6, 5.1, -0.5, -0.05, 0, 1.0}}, st);
    auto b = make_backend("scalar", 1);
    bool saw = false;
    for (int k = 0; k < 400; ++k) {
      b->step(s);
      const auto h = sorted_history(s);
      const std::size_t i = test::slot_of(s, 3), j = test::slot_of(s, 8);
      const double dx = s.p.x[i] - s.p.x[j], dy = s.p.y[i] - s.p.y[j];
      const bool touching = dx * dx + dy * dy < 1.0;
      if (!h.empty()) {
        ASSERT_EQ(h.size(), 1u);
        EXPECT_EQ(h[0].first, pair_key(3, 8));
        if (h[0].second != 0.0) saw = true;
      }
      if (kind == IntegratorKind::Verlet) {
        EXPECT_EQ(!h.empty(), touching) << "step " << k;  // forces saw these positions
      }
    }
    EXPECT_TRUE(saw) << "the collision should have built up u^t";
    EXPECT_TRUE(sorted_history(s).empty()) << "history left after the disks separated";
    b->rebuild(s);  // the ended contact is not carried into the hash or the new list
    EXPECT_EQ(s.history.size(), 0u);
    EXPECT_TRUE(sorted_history(s).empty());
  }
}

TEST(EndedContacts, WallHistoryIsRemovedAfterBounce) {
  System s;
  test::Setup st;
  st.width = 10.0;
  test::make_system(s, {{4, 1.0, 5.0, -0.5, 0.2, 0.3, 1.0}}, st);
  auto b = make_backend("scalar", 1);
  bool saw = false;
  for (int k = 0; k < 400; ++k) {
    b->step(s);
    const auto h = sorted_history(s);
    if (!h.empty()) {
      ASSERT_EQ(h.size(), 1u);
      EXPECT_EQ(h[0].first, wall_key(4, 0));
      saw = saw || h[0].second != 0.0;
    }
  }
  EXPECT_TRUE(saw);
  EXPECT_GT(s.p.vx[0], 0.0) << "the disk should have bounced off the left wall";
  EXPECT_TRUE(sorted_history(s).empty());
  b->rebuild(s);
  EXPECT_EQ(s.history.size(), 0u);
  EXPECT_TRUE(sorted_history(s).empty());
}

}  // namespace

TEST(ContactHistoryCopy, CopyHoldsTheSameLiveEntriesAndIsIndependent) {
  jamdem::ContactHistory h(16);
  for (std::uint32_t a = 0; a < 40; ++a)
    while (h.insert(jamdem::pair_key(a, a + 100), 0.25 * a) == jamdem::ContactHistory::Insert::Full) h.grow();
  h.erase(jamdem::pair_key(3, 103));
  jamdem::ContactHistory c(h);
  auto sorted = [](std::vector<std::pair<std::uint64_t, double>> e) {
    std::sort(e.begin(), e.end());
    return e;
  };
  EXPECT_EQ(sorted(c.entries()), sorted(h.entries()));
  EXPECT_EQ(c.size(), 39u);
  c.insert(jamdem::pair_key(3, 103), 9.0);
  double u = 0;
  EXPECT_FALSE(h.find(jamdem::pair_key(3, 103), u));
  EXPECT_TRUE(c.find(jamdem::pair_key(3, 103), u));
  EXPECT_EQ(u, 9.0);
}
