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

// The start-up evaluation (before the first step, and after every restart) gives the force
// of the stored u^t: it must not add v^t dt to u^t, as an advancing evaluation does. Adams
// keeps that derivative f_0 in ring slot 0, so it can be compared with the law at dt = 0.
TEST(Smoke, StartUpEvaluationUsesTheStoredTangentialDisplacement) {
  System s;
  test::Setup st;
  st.order = 3;
  st.law.mu = 10.0;  // no slip: the tangential force is k_t u^t + eta_t v^t itself
  // Overlapping pair, tangential relative velocity and spin; far from the walls.
  test::make_system(s, {{0, 5.0, 5.0, 0.0, 0.3, 0.2, 1.0}, {1, 5.9, 5.0, 0.0, -0.1, 0.0, 1.0}}, st);
  const auto g = pair_geometry(5.0 - 5.9, 0.0, 1.0, 1.0);
  ASSERT_TRUE(g.touching);
  const ContactInput<double> in{g.nx, g.ny, g.delta, 0.0, 0.3 - (-0.1), (1.0 * 0.2 + 1.0 * 0.0) * 0.5, 0.5, 0.5, 0.0};
  const auto want = contact_law(st.law, 0.0, in);
  const auto wrong = contact_law(st.law, st.dt, in);
  ASSERT_NE(want.fy, wrong.fy);  // the test can tell the two apart
  for (const char* name : {"scalar", "simd", "omp"}) {
    System c = s;
    std::unique_ptr<Backend> b;
    try {
      b = make_backend(name, 1);
    } catch (const std::invalid_argument&) {
      continue;
    }
    b->step(c);
    const std::size_t i = test::slot_of(c, 0);
    EXPECT_EQ(c.integ.hist[kVy][0][i], want.fy * c.p.inv_mass[i]) << name;
  }
}
