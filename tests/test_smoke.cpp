// The run loop end to end on a tiny system: two steps change the state, the hash is stable.
#include <gtest/gtest.h>

#include "kernels/state_hash.hpp"
#include "test_util.hpp"

using namespace jamdem;

TEST(Smoke, HeadOnPairMovesAndHashIsRepeatable) {
  auto run = [] {
    System s;
    test::make_system(s, {{0, 4.4, 5, 0.5, 0, 0, 1.0}, {1, 5.6, 5, -0.5, 0, 0, 1.0}}, {});
    auto b = make_backend("scalar", 1);
    for (int k = 0; k < 200; ++k) b->step(s);
    return std::make_pair(state_hash(s), s.p.vx[test::slot_of(s, 0)]);
  };
  const auto a = run(), b = run();
  EXPECT_EQ(a.first, b.first);
  EXPECT_LT(a.second, 0.0);  // particle 0 bounced back
}
