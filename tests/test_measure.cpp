// Measurements (kernels/measure.hpp) against hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "backends/backend.hpp"
#include "kernels/measure.hpp"
#include "test_util.hpp"

using namespace jamdem;

namespace {

constexpr double kPi = std::numbers::pi;

// Circular segment of a disk of radius r cut by a chord at distance h from the centre.
double segment(double r, double h) { return r * r * std::acos(h / r) - h * std::sqrt(r * r - h * h); }

TEST(Measure, ClippedDiskAreaHandCases) {
  const Window w{0.0, 10.0, 0.0, 10.0};
  const double r = 0.5, full = kPi * r * r;
  EXPECT_DOUBLE_EQ(clipped_disk_area(5, 5, r, w), full);        // inside
  EXPECT_DOUBLE_EQ(clipped_disk_area(-1, 5, r, w), 0.0);        // outside
  EXPECT_NEAR(clipped_disk_area(0, 5, r, w), full / 2, 1e-14);  // centre on an edge
  EXPECT_NEAR(clipped_disk_area(0, 0, r, w), full / 4, 1e-14);  // centre on a corner
  EXPECT_NEAR(clipped_disk_area(10, 10, r, w), full / 4, 1e-14);
  // centre 0.2 inside the left edge: the disk minus the segment beyond x = 0
  EXPECT_NEAR(clipped_disk_area(0.2, 5, r, w), full - segment(r, 0.2), 1e-14);
  // centre 0.2 outside the top edge: the segment below y = 10
  EXPECT_NEAR(clipped_disk_area(5, 10.2, r, w), segment(r, 0.2), 1e-14);
  // near a corner, both edges cut: inclusion-exclusion of the two segments and the corner
  // piece, here checked against a fine midpoint quadrature.
  const double cx = 0.3, cy = 0.1;
  double quad = 0;
  const int n = 4000;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const double x = cx - r + (a + 0.5) * 2 * r / n, y = cy - r + (b + 0.5) * 2 * r / n;
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r && x > 0 && y > 0) quad += 1;
    }
  quad *= (2 * r / n) * (2 * r / n);
  EXPECT_NEAR(clipped_disk_area(cx, cy, r, w), quad, 2e-5);
  // a disk wider than a thin window: the strip between two chords
  const Window strip{0.0, 10.0, 4.9, 5.1};
  EXPECT_NEAR(clipped_disk_area(5, 5, r, strip), full - 2 * segment(r, 0.1), 1e-14);
}

// Four disks by hand: window [2, 8]^2 (box 10, margin 2 d with d = 1): one inside, one
// half out on the left edge, one on the corner, one outside.
TEST(Measure, InteriorPhiHandComputed) {
  System s;
  test::make_system(s,
                    {{0, 5.0, 5.0, 0, 0, 0, 1.0},
                     {1, 2.0, 5.0, 0, 0, 0, 1.0},
                     {2, 8.0, 8.0, 0, 0, 0, 1.0},
                     {3, 1.0, 1.0, 0, 0, 0, 1.0}},
                    {.width = 10.0});
  const Measurement m = measure(s);
  EXPECT_DOUBLE_EQ(m.window.xlo, 2.0);
  EXPECT_DOUBLE_EQ(m.window.xhi, 8.0);
  const double a = kPi * 0.25;
  EXPECT_NEAR(m.phi, (a + a / 2 + a / 4) / 36.0, 1e-15);
}

// Triangular lattice of equal disks with a small overlap, far from the walls.
std::vector<test::Disk> triangular(int nx, int ny, double a, double x0, double y0) {
  std::vector<test::Disk> d;
  std::uint32_t id = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      d.push_back({id++, x0 + a * (i + 0.5 * (j % 2)), y0 + a * std::sqrt(3.0) / 2 * j, 0, 0, 0, 1.0});
  return d;
}

std::vector<test::Disk> square(int n, double a, double x0, double y0) {
  std::vector<test::Disk> d;
  std::uint32_t id = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) d.push_back({id++, x0 + a * i, y0 + a * j, 0, 0, 0, 1.0});
  return d;
}

// Every bond angle of a triangular lattice is a multiple of 60 degrees (also at its edges),
// so every term is exp(6 i k pi/3) = 1: psi_6 = 1.
TEST(Measure, Psi6IsOneOnATriangularLattice) {
  System s;
  test::make_system(s, triangular(12, 12, 0.99, 5.0, 5.0), {.width = 30.0});
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  const Measurement m = measure(s);
  EXPECT_GT(m.n_bond_angles, 12u * 12u * 5u);
  EXPECT_NEAR(m.psi6, 1.0, 1e-12);
  // interior disks have 6 contacts; Z is below 6 only by the edges
  EXPECT_NEAR(m.z, 2.0 * (3 * 12 * 12 - 2 * 12 - 2 * 12 + 1) / 144.0, 1e-12);
}

// On a square lattice the angles are 90 degrees: exp(6 i pi/2) = -1 each, and |sum| counts
// them as well as a triangular lattice would; only the edge disks (an angle of 180 degrees,
// +1) and corners differ. For an L x L lattice, by hand: interior (L-2)^2 disks x 4 angles
// of -1, edge disks 4(L-2) x (-1, -1, +1), corners 4 x (-1, -1) (angles 90 and 270):
// psi_6 = |-(4(L-2)^2 + 4(L-2) + 8)| / (4(L-2)^2 + 12(L-2) + 8) = 296/360 for L = 10.
TEST(Measure, Psi6OnASquareLatticeIsTheHandCountedValue) {
  System s;
  test::make_system(s, square(10, 0.99, 5.0, 5.0), {.width = 20.0});
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  const Measurement m = measure(s);
  EXPECT_EQ(m.n_bond_angles, 360u);
  EXPECT_NEAR(m.psi6, 296.0 / 360.0, 1e-12);
}

// Rattlers: a chain of three disks touching the left wall has contact counts (wall + 1),
// (2), (1): the last is a rattler, then the middle, then the first.
TEST(Measure, RattlersAreRemovedIteratively) {
  System s;
  test::make_system(s,
                    {{0, 0.49, 5.0, 0, 0, 0, 1.0},
                     {1, 1.48, 5.0, 0, 0, 0, 1.0},
                     {2, 2.47, 5.0, 0, 0, 0, 1.0},
                     {3, 6.0, 6.0, 0, 0, 0, 1.0}},
                    {.width = 10.0});
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  Measurement m = measure(s, {.window = 2.0, .rattler_min_contacts = 2});
  EXPECT_EQ(m.n_contacts, 2u);
  EXPECT_EQ(m.n_wall_contacts, 1u);
  EXPECT_DOUBLE_EQ(m.z, 2.0 * 2 / 4);
  EXPECT_DOUBLE_EQ(m.rattler_fraction, 1.0);  // all four, by the cascade
  EXPECT_DOUBLE_EQ(m.z_no_rattlers, 0.0);
  m = measure(s, {.window = 2.0, .rattler_min_contacts = 1});
  EXPECT_DOUBLE_EQ(m.rattler_fraction, 0.25);  // only the isolated disk
  EXPECT_DOUBLE_EQ(m.z_no_rattlers, 2.0 * 2 / 3);
}

// network_kinetics has the bits of network_balance (rattlers, network and rattler KE) and of
// measure (mean wall pressure) along a frictional run of a jittered, overlapping bidisperse
// lattice pressed against the walls (with rattlers and a network).
TEST(Measure, NetworkKineticsHasTheBitsOfTheBalance) {
  std::vector<test::Disk> disks;
  std::uint64_t h = 7;
  auto rnd = [&] {
    h = h * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(h >> 11) / 9007199254740992.0 - 0.5;
  };
  const int side = 12;
  const double a = 0.84;
  for (int r = 0; r < side; ++r)
    for (int c = 0; c < side; ++c) {
      const auto id = static_cast<std::uint32_t>(r * side + c);
      disks.push_back({id, (c + 0.5) * a + 0.05 * rnd(), (r + 0.5) * a + 0.05 * rnd(), 0.02 * rnd(), 0.02 * rnd(),
                       0.05 * rnd(), id % 3 ? 1.0 : 1.0 / 1.4});
    }
  System s;
  test::make_system(s, disks, {.width = side * a});
  auto b = make_backend("scalar", 1);
  bool network = false, rattlers = false;
  for (int k = 0; k < 6; ++k) {
    for (int j = 0; j < 40; ++j) b->step(s);
    const NetworkKinetics nk = network_kinetics(s);
    const NetworkBalance nb = network_balance(s);
    EXPECT_EQ(nk.rattlers, nb.rattlers) << k;
    EXPECT_EQ(nk.ke_network, nb.ke_network) << k;
    EXPECT_EQ(nk.ke_rattlers, nb.ke_rattlers) << k;
    EXPECT_EQ(nk.pressure_wall, measure(s, {}, false).pressure_wall) << k;
    network |= nb.rattlers < s.p.n && nb.ke_network > 0;
    rattlers |= nb.rattlers > 0 && nb.ke_rattlers > 0;
  }
  EXPECT_TRUE(network);
  EXPECT_TRUE(rattlers);
}

}  // namespace
