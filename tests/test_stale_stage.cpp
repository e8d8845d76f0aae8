// The pair kernel stages the touching pairs of each chunk of the list before it runs the
// law and adds the forces. A chunk with no touching pair stages nothing, and nothing may
// then be read from the stage: its entries are whatever the stack held. (A read of an
// unstaged first entry once crashed the sweep's worker threads, whose fresh stacks held
// indices far outside every array, while runs on the main thread read a stale but valid one.)
#include <gtest/gtest.h>

#include <cstring>
#include <thread>
#include <vector>

#include "backends/backend.hpp"
#include "test_util.hpp"

namespace jamdem {
namespace {

// Fills the next 1 MiB of this thread's stack with 0x7f bytes, so that a stage read before
// it is written sees 0x7f7f7f7f7f7f7f7f as a slot index.
[[gnu::noinline]] void dirty_stack() {
  volatile unsigned char buf[1 << 20];
  for (std::size_t k = 0; k < sizeof buf; ++k) buf[k] = 0x7f;
}

class NoTouchingPairs : public test::OnEveryBackend<test::BackendConfig> {};

TEST_P(NoTouchingPairs, ForcesAreZeroAndNothingUnstagedIsRead) {
  // A row of disks 1.1 apart (diameter 1, skin 0.3): every neighbour pair is in the list,
  // none touches, and no disk is near a wall.
  std::vector<test::Disk> disks;
  for (std::uint32_t k = 0; k < 20; ++k) disks.push_back({k, 4.0 + 1.1 * k, 15.0, 0.0, 0.0, 0.0, 1.0});
  test::Setup st;
  st.width = 30.0;
  System s;
  test::make_system(s, disks, st);
  auto b = test::backend_for(GetParam());
  std::thread worker([&] {
    dirty_stack();
    b->step(s);  // predict, forces (the pair kernel), correct
  });
  worker.join();
  ASSERT_GE(s.nl.size(), 19u);  // the step built the list: all neighbours, none touching
  for (std::size_t i = 0; i < s.p.n; ++i) {
    EXPECT_EQ(s.p.fx[i], 0.0) << "slot " << i;
    EXPECT_EQ(s.p.fy[i], 0.0) << "slot " << i;
    EXPECT_EQ(s.p.tq[i], 0.0) << "slot " << i;
    EXPECT_EQ(s.p.vx[i], 0.0) << "slot " << i;  // nothing moved
  }
  for (std::size_t k = 0; k < s.nl.size(); ++k) EXPECT_EQ(s.nl.active[k], 0) << "pair " << k;
}

INSTANTIATE_TEST_SUITE_P(AllBackends, NoTouchingPairs, ::testing::ValuesIn(test::each_backend()),
                         [](const testing::TestParamInfo<test::BackendConfig>& info) {
                           return test::config_name(info.param);
                         });

}  // namespace
}  // namespace jamdem
