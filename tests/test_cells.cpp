// The neighbour list built from the cell grid against brute force.
//
// For random bidisperse configurations (d = 1 and 1/1.4; dense with overlaps, sparse, centres
// on, near and slightly outside the walls, boxes with 1-2 cells per side, a huge sparse box
// where the cell count is capped) the list built by build_pairs / Backend::rebuild holds
// exactly the id pairs closer than d_a/2 + d_b/2 + skin found by an all-pairs search, and its
// touching subset is exactly the brute-force overlapping set. Wall contacts equal a
// brute-force test against the four walls. Reordering keeps every particle (id, x, y, d),
// the CellGrid counting sort is stable and the enumeration order is deterministic and
// follows the documented reference order (kernels/neighbor_list.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "backends/backend.hpp"
#include "kernels/step_kernels.hpp"
#include "kernels/system.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

using test::IdPair;
using test::kLarge;
using test::kSmall;
using test::ordered;

struct Config {
  const char* name;
  std::uint64_t seed;
  std::size_t n;
  double width;
  double margin;       // centres drawn in [-margin, width + margin]^2 (margin > 0: some outside)
  bool wall_specials;  // add disks exactly touching, overlapping and outside each wall
};

// gtest prints the parameter (failure messages, the ctest names):
// "dense_s1: seed 1, 400 disks, width 14, margin 0.05, wall disks".
void PrintTo(const Config& c, std::ostream* os) {
  *os << c.name << ": seed " << c.seed << ", " << c.n << " disks, width " << c.width << ", margin " << c.margin
      << (c.wall_specials ? ", wall disks" : "");
}

// Random bidisperse disks (half large, half small, ids scrambled so that ids, storage order
// and cell order all differ), plus hand-placed disks at the walls.
std::vector<test::Disk> make_disks(const Config& c) {
  std::mt19937_64 g(c.seed);
  std::uniform_real_distribution<double> pos(-c.margin, c.width + c.margin);
  std::vector<test::Disk> d;
  for (std::size_t k = 0; k < c.n; ++k) d.push_back({0, pos(g), pos(g), 0, 0, 0, k % 2 == 0 ? kLarge : kSmall});
  if (c.wall_specials) {
    const double W = c.width;
    std::uniform_real_distribution<double> along(0.2 * W, 0.8 * W);
    for (double dia : {kLarge, kSmall}) {
      const double r = 0.5 * dia;
      // exactly touching (delta = 0: not a contact), overlapping, centre on and outside
      for (double off : {r, r - 0.05, 0.0, -0.04}) {
        d.push_back({0, off, along(g), 0, 0, 0, dia});
        d.push_back({0, W - off, along(g), 0, 0, 0, dia});
        d.push_back({0, along(g), off, 0, 0, 0, dia});
        d.push_back({0, along(g), W - off, 0, 0, 0, dia});
      }
    }
    // corners, slightly outside both walls
    d.push_back({0, -0.03, -0.02, 0, 0, 0, kLarge});
    d.push_back({0, W + 0.02, W + 0.01, 0, 0, 0, kSmall});
    d.push_back({0, -0.01, W + 0.03, 0, 0, 0, kSmall});
    d.push_back({0, W + 0.05, -0.05, 0, 0, 0, kLarge});
  }
  // ids: a random permutation of 0..n-1 offset by 7, so that id != slot
  std::vector<std::uint32_t> ids(d.size());
  for (std::size_t k = 0; k < ids.size(); ++k) ids[k] = static_cast<std::uint32_t>(k + 7);
  std::shuffle(ids.begin(), ids.end(), g);
  for (std::size_t k = 0; k < d.size(); ++k) d[k].id = ids[k];
  return d;
}

// The same arithmetic as the list criterion: |r|^2 < (d_a/2 + d_b/2 + skin)^2.
std::set<IdPair> brute_pairs(const std::vector<test::Disk>& d, double skin) {
  std::set<IdPair> out;
  for (std::size_t a = 0; a < d.size(); ++a)
    for (std::size_t b = a + 1; b < d.size(); ++b) {
      const double dx = d[a].x - d[b].x, dy = d[a].y - d[b].y;
      const double rc = 0.5 * d[a].d + 0.5 * d[b].d + skin;
      if (dx * dx + dy * dy < rc * rc) out.insert(ordered(d[a].id, d[b].id));
    }
  return out;
}

std::set<IdPair> brute_overlaps(const std::vector<test::Disk>& d) { return brute_pairs(d, 0.0); }

// Pairs of the current list, by id; fails on duplicates and self pairs.
std::set<IdPair> list_pairs(const System& s) {
  std::set<IdPair> out;
  for (std::size_t k = 0; k < s.nl.size(); ++k) {
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    EXPECT_NE(i, j) << "self pair in the list at entry " << k;
    EXPECT_LT(i, s.p.n);
    EXPECT_LT(j, s.p.n);
    const bool fresh = out.insert(ordered(s.p.id[i], s.p.id[j])).second;
    EXPECT_TRUE(fresh) << "pair (" << s.p.id[i] << ", " << s.p.id[j] << ") listed twice";
  }
  return out;
}

// Touching pairs among the list entries (the force kernel's geometry).
std::set<IdPair> list_overlaps(const System& s) {
  std::set<IdPair> out;
  for (std::size_t k = 0; k < s.nl.size(); ++k) {
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    const auto g = pair_geometry(s.p.x[i] - s.p.x[j], s.p.y[i] - s.p.y[j], s.p.diameter[i], s.p.diameter[j]);
    if (g.touching) out.insert(ordered(s.p.id[i], s.p.id[j]));
  }
  return out;
}

using WallContact = std::pair<std::uint32_t, int>;  // (id, wall)

std::set<WallContact> brute_walls(const std::vector<test::Disk>& d, const Box& b) {
  std::set<WallContact> out;
  for (const auto& k : d) {
    const double dist[4] = {k.x - b.xlo, b.xhi - k.x, k.y - b.ylo, b.yhi - k.y};
    for (int w = 0; w < 4; ++w)
      if (dist[w] < 0.5 * k.d) out.insert({k.id, w});
  }
  return out;
}

std::set<WallContact> kernel_walls(const System& s) {
  std::set<WallContact> out;
  LawResult<double> r;
  for (std::size_t i = 0; i < s.p.n; ++i)
    for (int w = 0; w < kNumWalls; ++w)
      if (kernels::eval_wall<false>(s, i, w, 0.0, r)) out.insert({s.p.id[i], w});
  return out;
}

// Multiset of (id, x, y, d) of the stored particles.
std::vector<std::tuple<std::uint32_t, double, double, double>> particle_multiset(const System& s) {
  std::vector<std::tuple<std::uint32_t, double, double, double>> v;
  for (std::size_t i = 0; i < s.p.n; ++i) v.emplace_back(s.p.id[i], s.p.x[i], s.p.y[i], s.p.diameter[i]);
  std::sort(v.begin(), v.end());
  return v;
}
std::vector<std::tuple<std::uint32_t, double, double, double>> disk_multiset(const std::vector<test::Disk>& d) {
  std::vector<std::tuple<std::uint32_t, double, double, double>> v;
  for (const auto& k : d) v.emplace_back(k.id, k.x, k.y, k.d);
  std::sort(v.begin(), v.end());
  return v;
}

test::Setup setup_for(const Config& c, double skin = 0.3, int reorder_every = 1) {
  test::Setup st;
  st.width = c.width;
  st.skin = skin;
  st.reorder_every = reorder_every;
  return st;
}

// Configurations: (name, seed, n, width, margin, wall specials).
// phi of the random part = n * mean area / W^2, mean area = pi/8 (1 + 1/1.96) = 0.593.
const std::vector<Config>& configs() {
  static const std::vector<Config> c = {
      {"dense_s1", 1, 400, 14.0, 0.05, true},  // phi ~ 1.2 of random centres: many overlaps
      {"dense_s2", 2, 400, 14.0, 0.05, true},
      {"dense_s3", 3, 250, 11.3, 0.08, true},
      {"sparse_s4", 4, 120, 30.0, 0.05, true},  // phi ~ 0.08
      {"sparse_s5", 5, 60, 25.0, 0.0, false},
      {"one_cell", 6, 12, 1.5, 0.05, false},   // floor(1.5 / 1.3) = 1 cell per side
      {"two_cells", 7, 20, 2.9, 0.05, false},  // 2 cells per side
      {"two_cells_walls", 8, 10, 2.6, 0.1, true},
      {"huge_sparse", 9, 40, 400.0, 0.0, false},  // cell count capped (4 n + 64)
  };
  return c;
}

class CellsVsBruteForce : public ::testing::TestWithParam<Config> {};

TEST_P(CellsVsBruteForce, BuildPairsEqualsAllPairs) {
  const Config& c = GetParam();
  const auto disks = make_disks(c);
  for (double skin : {0.3, 0.05}) {
    System s;
    test::make_system(s, disks, setup_for(c, skin));
    build_pairs(s);
    const auto expected = brute_pairs(disks, skin);
    EXPECT_EQ(list_pairs(s), expected) << c.name << " skin " << skin;
    EXPECT_EQ(list_overlaps(s), brute_overlaps(disks)) << c.name << " skin " << skin;
    if (c.n >= 100 && skin == 0.3) {
      EXPECT_GT(expected.size(), 10u) << "the configuration has too few pairs to test anything";
    }
  }
}

TEST_P(CellsVsBruteForce, RebuildWithReorderEqualsAllPairs) {
  const Config& c = GetParam();
  const auto disks = make_disks(c);
  System s;
  test::make_system(s, disks, setup_for(c, 0.3, /*reorder_every=*/1));
  auto backend = make_backend("scalar", 1);
  backend->rebuild(s);  // first build: reorders
  EXPECT_EQ(particle_multiset(s), disk_multiset(disks)) << c.name << ": particles changed in reordering";
  if (c.n >= 100) {
    std::size_t moved = 0;
    for (std::size_t i = 0; i < s.p.n; ++i) moved += s.p.id[i] != disks[i].id;
    EXPECT_GT(moved, s.p.n / 2) << c.name << ": reordering should have permuted the storage";
  }
  EXPECT_EQ(list_pairs(s), brute_pairs(disks, 0.3)) << c.name;
  EXPECT_EQ(list_overlaps(s), brute_overlaps(disks)) << c.name;
  // Storage is now in cell order: the grid of the new build sorts as the identity.
  const auto& cell_of = s.grid.cell_of();
  for (std::size_t i = 1; i < s.p.n; ++i)
    ASSERT_LE(cell_of[i - 1], cell_of[i]) << c.name << ": slot " << i << " not in cell order";
  // A second rebuild keeps everything.
  backend->rebuild(s);
  EXPECT_EQ(particle_multiset(s), disk_multiset(disks)) << c.name;
  EXPECT_EQ(list_pairs(s), brute_pairs(disks, 0.3)) << c.name;
}

TEST_P(CellsVsBruteForce, WallContactsEqualBruteForce) {
  const Config& c = GetParam();
  const auto disks = make_disks(c);
  System s;
  test::make_system(s, disks, setup_for(c));
  const auto expected = brute_walls(disks, s.box);
  EXPECT_EQ(kernel_walls(s), expected) << c.name;
  auto backend = make_backend("scalar", 1);
  backend->rebuild(s);  // after reordering too
  EXPECT_EQ(kernel_walls(s), expected) << c.name;
  EXPECT_EQ(backend->observe(s).n_wall_contacts, expected.size()) << c.name;
  EXPECT_EQ(backend->observe(s).n_pair_contacts, brute_overlaps(disks).size()) << c.name;
  if (c.wall_specials) {
    EXPECT_GE(expected.size(), 28u) << "the wall specials should give many wall contacts";
  }
}

// After a Verlet step the forces were evaluated at the current positions: the contact flags
// stored beside the list and the walls must be exactly the brute-force contacts there.
TEST_P(CellsVsBruteForce, ContactFlagsAfterVerletStepsMatchBruteForce) {
  const Config& c = GetParam();
  auto disks = make_disks(c);
  std::mt19937_64 g(c.seed + 100);
  std::uniform_real_distribution<double> v(-0.5, 0.5);
  for (auto& k : disks) {
    k.vx = v(g);
    k.vy = v(g);
  }
  test::Setup st = setup_for(c);
  st.integrator = IntegratorKind::Verlet;
  st.dt = 0.01;
  System s;
  test::make_system(s, disks, st);
  auto backend = make_backend("scalar", 1);
  for (int step = 0; step < 40; ++step) {
    backend->step(s);
    if (step % 8 != 7) continue;
    std::vector<test::Disk> now;
    for (std::size_t i = 0; i < s.p.n; ++i) now.push_back({s.p.id[i], s.p.x[i], s.p.y[i], 0, 0, 0, s.p.diameter[i]});
    std::set<IdPair> active;
    for (std::size_t k = 0; k < s.nl.size(); ++k)
      if (s.nl.active[k]) active.insert(ordered(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]));
    EXPECT_EQ(active, brute_overlaps(now)) << c.name << " step " << s.step;
    std::set<WallContact> wall_active;
    for (int w = 0; w < kNumWalls; ++w)
      for (std::size_t i = 0; i < s.p.n; ++i)
        if (s.wall.active[w][i]) wall_active.insert({s.p.id[i], w});
    EXPECT_EQ(wall_active, brute_walls(now, s.box)) << c.name << " step " << s.step;
  }
  EXPECT_GE(s.nl.builds, 2u) << c.name << ": the run should rebuild the list at least once";
}

INSTANTIATE_TEST_SUITE_P(Configs, CellsVsBruteForce, ::testing::ValuesIn(configs()),
                         [](const auto& info) { return std::string(info.param.name); });

// ---- the grid itself ----

TEST(CellGrid, SortIsStableAndConsistent) {
  for (const auto& c : configs()) {
    const auto disks = make_disks(c);
    System s;
    test::make_system(s, disks, setup_for(c));
    const double mc = s.list_cutoff();
    CellGrid g;
    g.build(s.p, s.box, mc);
    const std::size_t nc = g.num_cells();
    ASSERT_EQ(g.start(0), 0u);
    ASSERT_EQ(g.start(nc), s.p.n) << c.name;
    ASSERT_LE(nc, CellGrid::kMaxCellsPerParticle * s.p.n + 64) << c.name;
    if (s.box.width() >= mc) {
      EXPECT_GE(g.cell_width(), mc * (1 - 1e-12)) << c.name;
      EXPECT_GE(g.cell_height(), mc * (1 - 1e-12)) << c.name;
    } else {
      EXPECT_EQ(g.ncx(), 1) << c.name;
    }
    std::vector<int> seen(s.p.n, 0);
    for (std::size_t cell = 0; cell < nc; ++cell) {
      ASSERT_LE(g.start(cell), g.start(cell + 1));
      for (std::uint32_t k = g.start(cell); k < g.start(cell + 1); ++k) {
        const std::uint32_t slot = g.sorted()[k];
        ASSERT_LT(slot, s.p.n);
        ++seen[slot];
        EXPECT_EQ(g.cell_of()[slot], cell) << c.name;
        if (k > g.start(cell)) {
          EXPECT_LT(g.sorted()[k - 1], slot) << c.name << ": unstable sort in cell " << cell;
        }
      }
    }
    for (std::size_t i = 0; i < s.p.n; ++i) {
      EXPECT_EQ(seen[i], 1) << c.name << ": slot " << i << " sorted " << seen[i] << " times";
      // The cell of each slot from first principles (clamped into the grid).
      auto clamp_cell = [](double u, double lo, double w, int n) {
        const double f = std::floor((u - lo) / w);
        if (!(f >= 0.0)) return 0;
        return f >= n ? n - 1 : static_cast<int>(f);
      };
      const int cx = clamp_cell(s.p.x[i], s.box.xlo, g.cell_width(), g.ncx());
      const int cy = clamp_cell(s.p.y[i], s.box.ylo, g.cell_height(), g.ncy());
      EXPECT_EQ(g.cell_of()[i], static_cast<std::uint32_t>(cy * g.ncx() + cx)) << c.name;
    }
  }
}

TEST(CellGrid, SmallBoxesHaveOneOrTwoCellsPerSide) {
  // The configurations named one_cell / two_cells really test what they say.
  for (const auto& c : configs()) {
    const std::string name = c.name;
    if (name.rfind("one_cell", 0) != 0 && name.rfind("two_cells", 0) != 0) continue;
    System s;
    test::make_system(s, make_disks(c), setup_for(c));
    build_pairs(s);
    const int expect = name.rfind("one_cell", 0) == 0 ? 1 : 2;
    EXPECT_EQ(s.grid.ncx(), expect) << name;
    EXPECT_EQ(s.grid.ncy(), expect) << name;
  }
}

TEST(CellGrid, CentresFarOutsideTheBoxAreClampedAndStillPaired) {
  // Pairs entirely outside the box on each side, and a pair straddling a wall.
  const std::vector<test::Disk> d = {
      {1, -2.0, 5.0, 0, 0, 0, kLarge},     {2, -2.6, 5.3, 0, 0, 0, kSmall},    {3, 12.0, 5.0, 0, 0, 0, kLarge},
      {4, 12.5, 4.6, 0, 0, 0, kLarge},     {5, 5.0, -1.5, 0, 0, 0, kSmall},    {6, 5.4, -1.2, 0, 0, 0, kSmall},
      {7, 5.0, 11.0, 0, 0, 0, kLarge},     {8, 4.2, 10.5, 0, 0, 0, kSmall},    {9, -0.3, 2.0, 0, 0, 0, kLarge},
      {10, 0.6, 2.1, 0, 0, 0, kLarge},     {11, 5.0, 5.0, 0, 0, 0, kLarge},    {12, 20.0, 20.0, 0, 0, 0, kSmall},
      {13, -20.0, -20.0, 0, 0, 0, kSmall}, {14, -19.5, -20.0, 0, 0, 0, kSmall}};
  test::Setup st;
  st.width = 10.0;
  System s;
  test::make_system(s, d, st);
  build_pairs(s);
  const auto expected = brute_pairs(d, st.skin);
  EXPECT_EQ(list_pairs(s), expected);
  EXPECT_TRUE(expected.count({1, 2}) && expected.count({3, 4}) && expected.count({5, 6}) && expected.count({7, 8}) &&
              expected.count({9, 10}) && expected.count({13, 14}));
  EXPECT_EQ(kernel_walls(s), brute_walls(d, s.box));
}

// ---- enumeration order ----

TEST(NeighborOrder, TwoBuildsGiveIdenticalLists) {
  for (const auto& c : configs()) {
    const auto disks = make_disks(c);
    System a, b;
    test::make_system(a, disks, setup_for(c));
    test::make_system(b, disks, setup_for(c));
    auto ba = make_backend("scalar", 1), bb = make_backend("scalar", 1);
    ba->rebuild(a);
    bb->rebuild(b);
    EXPECT_EQ(a.nl.i, b.nl.i) << c.name;
    EXPECT_EQ(a.nl.j, b.nl.j) << c.name;
    // And a repeated build on the same state gives the same list.
    const auto i0 = a.nl.i, j0 = a.nl.j;
    build_pairs(a);
    EXPECT_EQ(a.nl.i, i0) << c.name;
    EXPECT_EQ(a.nl.j, j0) << c.name;
  }
}

TEST(NeighborOrder, RowRangesConcatenateToTheFullList) {
  for (const auto& c : configs()) {
    System s;
    test::make_system(s, make_disks(c), setup_for(c));
    build_pairs(s);
    const int ncy = s.grid.ncy();
    for (int split : {0, 1, ncy / 3, ncy / 2, ncy - 1, ncy}) {
      if (split < 0 || split > ncy) continue;
      std::vector<std::uint32_t> i, j;
      enumerate_pairs(s.p, s.grid, s.nl.skin, 0, split, i, j);
      enumerate_pairs(s.p, s.grid, s.nl.skin, split, ncy, i, j);
      EXPECT_EQ(i, s.nl.i) << c.name << " split at row " << split;
      EXPECT_EQ(j, s.nl.j) << c.name << " split at row " << split;
    }
  }
}

// The documented reference order: first members in sorted (cell, storage) order; for each
// first member, partners in stencil order (same cell after it, (+1,0), (-1,+1), (0,+1),
// (+1,+1)), each in sorted order.
TEST(NeighborOrder, FollowsTheReferenceOrder) {
  for (const auto& c : configs()) {
    System s;
    test::make_system(s, make_disks(c), setup_for(c));
    build_pairs(s);
    const auto& g = s.grid;
    std::vector<std::size_t> pos(s.p.n);  // position of a slot in sorted()
    for (std::size_t k = 0; k < s.p.n; ++k) pos[g.sorted()[k]] = k;
    auto stencil_index = [&](std::uint32_t i, std::uint32_t j) {
      const int ci = static_cast<int>(g.cell_of()[i]), cj = static_cast<int>(g.cell_of()[j]);
      const int dx = cj % g.ncx() - ci % g.ncx(), dy = cj / g.ncx() - ci / g.ncx();
      if (dx == 0 && dy == 0) return pos[j] > pos[i] ? 0 : -1;
      if (dx == 1 && dy == 0) return 1;
      if (dx == -1 && dy == 1) return 2;
      if (dx == 0 && dy == 1) return 3;
      if (dx == 1 && dy == 1) return 4;
      return -1;
    };
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
      ASSERT_GE(stencil_index(i, j), 0) << c.name << ": entry " << k << " outside the half stencil";
      if (k == 0) continue;
      const std::uint32_t pi = s.nl.i[k - 1], pj = s.nl.j[k - 1];
      ASSERT_LE(pos[pi], pos[i]) << c.name << ": first members out of sorted order at " << k;
      if (pi == i) {
        const auto prev = std::make_pair(stencil_index(pi, pj), pos[pj]);
        const auto cur = std::make_pair(stencil_index(i, j), pos[j]);
        ASSERT_LT(prev, cur) << c.name << ": partners of slot " << i << " out of order at " << k;
      }
    }
  }
}

}  // namespace
