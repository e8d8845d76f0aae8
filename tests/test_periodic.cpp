// Periodic boxes (docs/ARCHITECTURE.md, "Periodic boxes"): the neighbour list across the
// periodic images against brute force (both axes periodic, x only, y only; dense, sparse,
// three cells per side, centres on and just outside the ends), the image shifts, the
// contact history carried by id across a rebuild for contacts across the boundary, disks
// crossing the boundary, the measurements over the whole box, affine_jump, and the scene
// key box.boundary with its refusals.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "backends/backend.hpp"
#include "bin_util.hpp"
#include "driver/base/errors.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/measure.hpp"
#include "kernels/state_hash.hpp"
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
  bool px, py;
};

void PrintTo(const Config& c, std::ostream* os) {
  *os << c.name << ": seed " << c.seed << ", " << c.n << " disks, width " << c.width << ", periodic"
      << (c.px ? " x" : "") << (c.py ? " y" : "");
}

// Random bidisperse disks in [0, W)^2 (ids scrambled), plus disks at the ends of each
// periodic axis: on the end, an ulp inside, and pairs facing each other across it.
std::vector<test::Disk> make_disks(const Config& c) {
  std::mt19937_64 g(c.seed);
  std::uniform_real_distribution<double> pos(0.0, c.width);
  std::vector<test::Disk> d;
  for (std::size_t k = 0; k < c.n; ++k) d.push_back({0, pos(g), pos(g), 0, 0, 0, k % 2 == 0 ? kLarge : kSmall});
  const double W = c.width;
  std::uniform_real_distribution<double> along(0.2 * W, 0.8 * W);
  if (c.px) {
    const double y = along(g);
    d.push_back({0, 0.0, y, 0, 0, 0, kLarge});
    d.push_back({0, std::nextafter(W, 0.0), y + 0.3, 0, 0, 0, kSmall});  // touches the one above across x = 0
    d.push_back({0, 0.2, y + 3.0, 0, 0, 0, kLarge});
    d.push_back({0, W - 0.3, y + 3.1, 0, 0, 0, kLarge});
  }
  if (c.py) {
    const double x = along(g);
    d.push_back({0, x, 0.0, 0, 0, 0, kLarge});
    d.push_back({0, x + 0.4, std::nextafter(W, 0.0), 0, 0, 0, kSmall});
    d.push_back({0, x + 3.0, 0.1, 0, 0, 0, kLarge});
    d.push_back({0, x + 3.2, W - 0.35, 0, 0, 0, kSmall});
  }
  if (c.px && c.py) {  // a corner: one disk near each
    d.push_back({0, 0.1, 0.1, 0, 0, 0, kLarge});
    d.push_back({0, W - 0.2, W - 0.15, 0, 0, 0, kSmall});
    d.push_back({0, 0.15, W - 0.1, 0, 0, 0, kSmall});
    d.push_back({0, W - 0.1, 0.2, 0, 0, 0, kLarge});
  }
  for (auto& k : d) {  // a small box: the specials back into [0, W) (build_pairs takes wrapped centres)
    k.x -= W * std::floor(k.x / W);
    k.y -= W * std::floor(k.y / W);
  }
  std::vector<std::uint32_t> ids(d.size());
  for (std::size_t k = 0; k < ids.size(); ++k) ids[k] = static_cast<std::uint32_t>(k + 3);
  std::shuffle(ids.begin(), ids.end(), g);
  for (std::size_t k = 0; k < d.size(); ++k) d[k].id = ids[k];
  return d;
}

// All pairs at their nearest image, with the list's arithmetic: (x_a - x_b) + s L for the
// shifts s in {-1, 0, 1} of the periodic axes; |r|^2 < (d_a/2 + d_b/2 + skin)^2.
std::set<IdPair> brute_pairs(const std::vector<test::Disk>& d, double W, bool px, bool py, double skin) {
  std::set<IdPair> out;
  for (std::size_t a = 0; a < d.size(); ++a)
    for (std::size_t b = a + 1; b < d.size(); ++b) {
      const double rc = 0.5 * d[a].d + 0.5 * d[b].d + skin;
      bool near = false;
      for (int sx = px ? -1 : 0; sx <= (px ? 1 : 0); ++sx)
        for (int sy = py ? -1 : 0; sy <= (py ? 1 : 0); ++sy) {
          const double dx = (d[a].x - d[b].x) + sx * W, dy = (d[a].y - d[b].y) + sy * W;
          near |= dx * dx + dy * dy < rc * rc;
        }
      if (near) out.insert(ordered(d[a].id, d[b].id));
    }
  return out;
}

// The list by id pairs (no duplicates, no self pairs), each with the shifts giving the
// nearest image: |dx| and |dy| of the listed shift at most half the box.
std::set<IdPair> list_pairs(const System& s) {
  std::set<IdPair> out;
  EXPECT_EQ(s.nl.sx.size(), padded_size(s.nl.size()));
  for (std::size_t k = 0; k < s.nl.size(); ++k) {
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    EXPECT_NE(i, j);
    EXPECT_TRUE(out.insert(ordered(s.p.id[i], s.p.id[j])).second) << "pair listed twice";
    EXPECT_LE(std::fabs(pair_dx(s, k)), 0.5 * s.box.width()) << "entry " << k;
    EXPECT_LE(std::fabs(pair_dy(s, k)), 0.5 * s.box.height()) << "entry " << k;
    if (!s.box.periodic_x) {
      EXPECT_EQ(s.nl.sx[k], 0.0);
    }
    if (!s.box.periodic_y) {
      EXPECT_EQ(s.nl.sy[k], 0.0);
    }
  }
  return out;
}

std::vector<test::Disk> disks_of(const System& s) {
  std::vector<test::Disk> now;
  for (std::size_t i = 0; i < s.p.n; ++i) now.push_back({s.p.id[i], s.p.x[i], s.p.y[i], 0, 0, 0, s.p.diameter[i]});
  return now;
}

test::Setup setup_for(const Config& c, double skin = 0.3) {
  test::Setup st;
  st.width = c.width;
  st.skin = skin;
  st.periodic_x = c.px;
  st.periodic_y = c.py;
  return st;
}

const std::vector<Config>& configs() {
  static const std::vector<Config> c = {
      {"dense_xy", 1, 400, 14.0, true, true},     {"dense_x", 2, 400, 14.0, true, false},
      {"dense_y", 3, 400, 14.0, false, true},     {"sparse_xy", 4, 120, 30.0, true, true},
      {"three_cells_xy", 5, 30, 3.9, true, true},  // 3 x (1 + 0.3): the smallest box allowed
      {"three_cells_x", 6, 25, 4.2, true, false},
  };
  return c;
}

class PeriodicCellsVsBruteForce : public ::testing::TestWithParam<Config> {};

TEST_P(PeriodicCellsVsBruteForce, BuildPairsEqualsAllPairsAtTheNearestImage) {
  const Config& c = GetParam();
  const auto disks = make_disks(c);
  for (double skin : {0.3, 0.05}) {
    System s;
    test::make_system(s, disks, setup_for(c, skin));
    build_pairs(s);
    const auto expected = brute_pairs(disks, c.width, c.px, c.py, skin);
    EXPECT_EQ(list_pairs(s), expected) << c.name << " skin " << skin;
    EXPECT_TRUE(!c.px || s.grid.ncx() >= 3);
    EXPECT_TRUE(!c.py || s.grid.ncy() >= 3);
    const auto got = list_pairs(s);
    for (const auto& pr : got)
      if (!expected.count(pr)) ADD_FAILURE() << "listed, not near: " << pr.first << " " << pr.second;
    for (const auto& pr : expected)
      if (!got.count(pr)) ADD_FAILURE() << "near, not listed: " << pr.first << " " << pr.second;
    if (c.n >= 100) {
      std::size_t across = 0;
      for (std::size_t k = 0; k < s.nl.size(); ++k) across += s.nl.sx[k] != 0.0 || s.nl.sy[k] != 0.0;
      EXPECT_GT(across, 5u) << "the configuration should have pairs across the boundary";
    }
  }
}

// Every backend's rebuild (wrapping included: some centres start just outside) gives the
// brute-force list at the wrapped positions; its touching subset is the brute-force overlaps.
TEST_P(PeriodicCellsVsBruteForce, RebuildOnEveryBackendEqualsAllPairs) {
  const Config& c = GetParam();
  auto disks = make_disks(c);
  disks[0].x = c.px ? -0.04 : disks[0].x;  // outside: wrapped at the build
  disks[1].y = c.py ? c.width + 0.03 : disks[1].y;
  for (const auto& bc : test::each_backend()) {
    if (!test::unavailable(bc).empty()) continue;
    System s;
    test::make_system(s, disks, setup_for(c));
    auto b = test::backend_for(bc);
    b->rebuild(s);
    for (std::size_t i = 0; i < s.p.n; ++i) {
      if (c.px) {
        ASSERT_TRUE(s.p.x[i] >= 0.0 && s.p.x[i] < c.width) << "not wrapped: " << s.p.x[i];
      }
      if (c.py) {
        ASSERT_TRUE(s.p.y[i] >= 0.0 && s.p.y[i] < c.width) << "not wrapped: " << s.p.y[i];
      }
    }
    const auto now = disks_of(s);
    EXPECT_EQ(list_pairs(s), brute_pairs(now, c.width, c.px, c.py, 0.3)) << c.name << " " << bc.backend;
    EXPECT_EQ(b->observe(s).n_pair_contacts, brute_pairs(now, c.width, c.px, c.py, 0.0).size()) << bc.backend;
    if (c.px && c.py) {
      EXPECT_EQ(b->observe(s).n_wall_contacts, 0u) << "a periodic box has no walls";
    }
    LawResult<double> r;
    for (std::size_t i = 0; i < s.p.n; ++i)
      for (int w = 0; w < kNumWalls; ++w)
        EXPECT_TRUE(s.box.has_wall(w) || !kernels::eval_wall<false>(s, i, w, 0.0, r)) << "wall " << w;
  }
}

// While disks cross the boundary (Verlet, velocities of a fixed pattern), the contact
// flags beside the list after each step's evaluation are the brute-force contacts at the
// nearest image.
TEST_P(PeriodicCellsVsBruteForce, ContactFlagsWhileDisksCrossMatchBruteForce) {
  const Config& c = GetParam();
  std::vector<test::Disk> disks = make_disks(c);
  for (std::size_t k = 0; k < disks.size(); ++k) {
    disks[k].vx = std::cos(0.7 * static_cast<double>(k));
    disks[k].vy = std::sin(1.3 * static_cast<double>(k));
  }
  test::Setup verlet = setup_for(c);
  verlet.integrator = IntegratorKind::Verlet;
  verlet.dt = 0.01;
  System s;
  test::make_system(s, disks, verlet);
  const auto scalar = make_backend("scalar", 1);
  auto flagged = [&s] {
    std::set<IdPair> out;
    for (std::size_t k = 0; k < s.nl.size(); ++k)
      if (s.nl.active[k] != 0) out.insert(ordered(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]));
    return out;
  };
  for (int round = 0; round < 10; ++round) {
    for (int k = 0; k < 8; ++k) scalar->step(s);
    EXPECT_EQ(flagged(), brute_pairs(disks_of(s), c.width, c.px, c.py, 0.0)) << c.name << ", step " << s.step;
  }
  EXPECT_GE(s.nl.builds, 2u);
}

INSTANTIATE_TEST_SUITE_P(Configs, PeriodicCellsVsBruteForce, ::testing::ValuesIn(configs()),
                         [](const auto& info) { return std::string(info.param.name); });

std::string periodic_scene(const char* boundary, double mu, const char* integrator, std::uint64_t steps,
                           const char* extra_particles = "") {
  return std::string("[box]\nboundary = ") + boundary +
         "\n[particles]\ncount = 600\nphi = 0.8\nseed = 4\nspeed = 0.3\n" + extra_particles +
         "[contact]\nmu = " + std::to_string(mu) + "\n[run]\nintegrator = \"" + integrator +
         "\"\nsteps = " + std::to_string(steps) + "\n";
}

// Disks cross the boundary (a centre jumps by about a box length at a wrap) and the u^t of
// contacts across it is carried through the hash at a rebuild, by particle-id pair.
TEST(Periodic, DisksCrossAndHistoryAcrossTheBoundaryIsCarriedByRebuilds) {
  const Scene sc = parse_scene(periodic_scene("\"periodic\"", 0.5, "adams", 0,
                                              "placement = \"lattice\"\n"
                                              "allow_overlap = true\n"),
                               "<periodic test>", {});
  System s;
  build_system(sc, s);
  ASSERT_TRUE(s.box.periodic_both());
  EXPECT_EQ(s.variant.name(), "nowalls");
  auto b = make_backend("scalar", 1);
  std::map<std::uint32_t, double> x_of;
  std::size_t wraps = 0, carried = 0;
  for (int step = 0; step < 3000; ++step) {
    for (std::size_t i = 0; i < s.p.n; ++i) x_of[s.p.id[i]] = s.p.x[i];
    b->step(s);
    for (std::size_t i = 0; i < s.p.n; ++i) wraps += std::fabs(s.p.x[i] - x_of[s.p.id[i]]) > 0.5 * s.box.width();
    if (step % 100 != 99) continue;
    // contacts across the boundary with history, then a rebuild: the same u^t by id pair
    std::map<IdPair, double> before;
    for (std::size_t k = 0; k < s.nl.size(); ++k)
      if (s.nl.active[k] && (s.nl.sx[k] != 0.0 || s.nl.sy[k] != 0.0) && s.nl.ut[k] != 0.0)
        before[ordered(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]])] = s.nl.ut[k];
    b->rebuild(s);
    std::map<IdPair, double> after;
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      const IdPair key = ordered(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]);
      if (!before.count(key)) continue;
      EXPECT_TRUE(s.nl.active[k]);
      // u^t is stored for the pair as listed (i, j); a pair listed the other way round has
      // the same key and the same value
      after[key] = s.nl.ut[k];
    }
    EXPECT_EQ(after, before) << "step " << s.step;
    carried += before.size();
  }
  EXPECT_GT(wraps, 5u) << "disks should have crossed the boundary";
  EXPECT_GT(carried, 10u) << "contacts across the boundary with u^t should have been carried";
}

// A wall box and a periodic box of the same disks: the periodic one has no wall contacts,
// the wall kernel is left out, and phi and the virial pressure are over the whole box.
TEST(Periodic, MeasurementsOverTheWholeBox) {
  // two disks overlapping across x = 0, one free disk
  const double W = 10.0;
  std::vector<test::Disk> d = {{1, 0.1, 5.0, 0, 0, 0, 1.0}, {2, W - 0.7, 5.2, 0, 0, 0, 1.0}, {3, 5, 2, 0, 0, 0, 0.8}};
  test::Setup st;
  st.width = W;
  st.periodic_x = st.periodic_y = true;
  st.law.mu = 0.0;
  System s;
  test::make_system(s, d, st);
  apply_variant(s, choose_variant(s, false));
  EXPECT_EQ(s.variant.name(), "frictionless-norotation-nowalls");
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  const Measurement m = measure(s);
  const double area = std::numbers::pi * (0.25 + 0.25 + 0.16);
  EXPECT_DOUBLE_EQ(m.phi, area / (W * W));
  ASSERT_EQ(m.n_contacts, 1u);
  EXPECT_EQ(m.n_wall_contacts, 0u);
  for (double p : m.wall_pressure) EXPECT_EQ(p, 0.0);
  EXPECT_EQ(m.pressure_wall, 0.0);
  // the one contact: l = r_1 - r_2 at the nearest image = (0.1 - (W - 0.7) + W, -0.2) = (0.8, -0.2)
  const double lx = 0.8, ly = -0.2, len = std::hypot(lx, ly), delta = 1.0 - len;
  const double f = s.law.kn * delta;  // repulsive, at rest: F = kn delta along l / |l|
  EXPECT_NEAR(m.sigma_xx, lx * f * lx / len / (W * W), 1e-15);
  EXPECT_NEAR(m.sigma_yy, ly * f * ly / len / (W * W), 1e-15);
  EXPECT_NEAR(m.sigma_xy, lx * f * ly / len / (W * W), 1e-15);
  EXPECT_NEAR(m.pressure_virial, 0.5 * (m.sigma_xx + m.sigma_yy), 1e-18);
  EXPECT_GT(m.pressure_virial, 0.0);
  // the force kernel pushes them apart along the nearest image
  b->step(s);
  EXPECT_GT(s.p.fx[0] + s.p.fx[1] + s.p.fx[2], -1e-12);
  for (std::size_t i = 0; i < s.p.n; ++i)
    if (s.p.id[i] == 1) {
      EXPECT_GT(s.p.fx[i], 0.0) << "disk 1 is pushed away from its neighbour at x = -0.7";
    }

  // one periodic axis (x): the window has the margin along y only, disks clipped with their images
  System w;
  st.periodic_y = false;
  test::make_system(w, d, st);
  const Window win = interior_window(w.box, 2.0);
  EXPECT_EQ(win.xlo, 0.0);
  EXPECT_EQ(win.xhi, W);
  EXPECT_TRUE(win.contains(w.box, -0.1, 5.0)) << "a periodic axis: all inside";
  EXPECT_FALSE(win.contains(w.box, 5.0, 1.0));
  EXPECT_EQ(win.ylo, 2.0);
  // disk 1 straddles x = 0: its area is counted whole (both pieces)
  std::vector<test::Disk> one = {{1, 0.1, 5.0, 0, 0, 0, 1.0}};
  System o;
  test::make_system(o, one, st);
  EXPECT_NEAR(interior_phi(o, interior_window(o.box, 2.0)), std::numbers::pi * 0.25 / (W * 6.0), 1e-15);
}

// affine_jump scales the whole periodic box and the centres: pairs across the boundary keep
// their nearest image, at the scaled distance.
TEST(Periodic, AffineJumpScalesTheBoxAndThePairsAcrossIt) {
  std::vector<test::Disk> d = {{1, 0.1, 5.0, 0, 0, 0, 1.0}, {2, 9.3, 5.0, 0, 0, 0, 1.0}};
  test::Setup st;
  st.width = 10.0;
  st.periodic_x = st.periodic_y = true;
  System s;
  test::make_system(s, d, st);
  auto b = make_backend("scalar", 1);
  b->rebuild(s);
  ASSERT_EQ(s.nl.size(), 1u);
  EXPECT_NEAR(std::fabs(pair_dx(s, 0)), 0.8, 1e-12);
  affine_jump(s, 0.9, 0.9);
  EXPECT_NEAR(s.box.width(), 9.0, 1e-12);
  EXPECT_NEAR(std::fabs(pair_dx(s, 0)), 0.72, 1e-12);  // the list's shift with the new length
  b->rebuild(s);
  ASSERT_EQ(s.nl.size(), 1u);
  EXPECT_NEAR(std::fabs(pair_dx(s, 0)), 0.72, 1e-12);
}

// ---- the scene key ----

Scene scene_of(const std::string& text) { return parse_scene(text, "<periodic scene>", {}); }

std::string message_of(const std::string& text, bool build = false) {
  try {
    const Scene sc = scene_of(text);
    if (build) {
      System s;
      build_system(sc, s);
    }
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(PeriodicScene, BoundaryKeyParsedResolvedAndBuilt) {
  const std::string base = "[particles]\ncount = 200\nphi = 0.5\n";
  EXPECT_FALSE(scene_of(base).periodic_x);
  const Scene both = scene_of("[box]\nboundary = \"periodic\"\n" + base);
  EXPECT_TRUE(both.periodic_x && both.periodic_y);
  const Scene x = scene_of("[box]\nboundary = [\"periodic\", \"walls\"]\n" + base);
  EXPECT_TRUE(x.periodic_x);
  EXPECT_FALSE(x.periodic_y);
  const Scene y = scene_of("[box]\nboundary = [\"walls\", \"periodic\"]\n" + base);
  EXPECT_FALSE(y.periodic_x);
  EXPECT_TRUE(y.periodic_y);
  // the resolved scene says it and reads back the same
  for (const Scene* sc : {&both, &x, &y}) {
    const Scene back = scene_of(sc->resolved_toml());
    EXPECT_EQ(back.periodic_x, sc->periodic_x);
    EXPECT_EQ(back.periodic_y, sc->periodic_y);
  }
  EXPECT_NE(scene_of(base).resolved_toml().find("boundary = \"walls\""), std::string::npos);
  EXPECT_NE(x.resolved_toml().find("boundary = [\"periodic\", \"walls\"]"), std::string::npos);
  // built: the box, the variant, random placement over the whole box without overlap
  for (const char* placement : {"random", "lattice"}) {
    System s;
    build_system(scene_of("[box]\nboundary = \"periodic\"\n" + base + "placement = \"" + placement + "\"\n"), s);
    EXPECT_TRUE(s.box.periodic_both());
    EXPECT_EQ(s.variant.name(), "nowalls");
    auto b = make_backend("scalar", 1);
    b->rebuild(s);
    EXPECT_EQ(b->observe(s).n_pair_contacts, 0u) << placement << ": placed disks overlap across the boundary";
  }
  System sx;
  build_system(x, sx);
  EXPECT_TRUE(sx.box.periodic_x && !sx.box.periodic_y);
  EXPECT_TRUE(sx.variant.walls) << "the walls of y stay";
}

TEST(PeriodicScene, BadValuesSmallBoxesAndOtherProtocolsAreRefused) {
  const std::string base = "[particles]\ncount = 200\nphi = 0.5\n";
  std::string m = message_of("[box]\nboundary = \"wrap\"\n" + base);
  EXPECT_NE(m.find("box.boundary"), std::string::npos) << m;
  EXPECT_NE(m.find("periodic, walls"), std::string::npos) << m;
  m = message_of("[box]\nboundary = [\"periodic\"]\n" + base);
  EXPECT_NE(m.find("two entries"), std::string::npos) << m;
  m = message_of("[box]\nboundary = [\"periodic\", 3]\n" + base);
  EXPECT_NE(m.find("box.boundary"), std::string::npos) << m;
  m = message_of("[box]\nboundary = 1\n" + base);
  EXPECT_NE(m.find("box.boundary"), std::string::npos) << m;
  // a box shorter than 3 list cutoffs (1 + 0.3) along a periodic axis
  m = message_of("[box]\nwidth = 3.8\nboundary = \"periodic\"\n[particles]\ncount = 4\n", true);
  EXPECT_NE(m.find("box.width"), std::string::npos) << m;
  EXPECT_NE(m.find("3.8"), std::string::npos) << m;
  EXPECT_NE(m.find("3.9"), std::string::npos) << m;
  m = message_of("[box]\nwidth = 20\nheight = 3.8\nboundary = [\"walls\", \"periodic\"]\n[particles]\ncount = 4\n",
                 true);
  EXPECT_NE(m.find("box.height"), std::string::npos) << m;
  EXPECT_EQ(message_of("[box]\nwidth = 3.9\nboundary = \"periodic\"\n[particles]\ncount = 4\n", true), "");
  EXPECT_EQ(message_of("[box]\nwidth = 3.8\nheight = 20\nboundary = [\"walls\", \"periodic\"]\n[particles]\ncount = "
                       "4\n",
                       true),
            "")
      << "a walled axis may be short";
  // what a periodic box cannot do yet, refused by name
  m = message_of("[box]\nboundary = \"periodic\"\n" + base +
                 "[protocol]\nkind = \"compact\"\npressure_target = 0.01\n");
  EXPECT_NE(m.find("protocol.pressure_target"), std::string::npos) << m;
  EXPECT_NE(m.find("dynamic wall pressure"), std::string::npos) << m;
  m = message_of("[box]\nboundary = \"periodic\"\n" + base +
                 "[protocol]\nkind = \"compact\"\nphi_target = 0.7\npressure = \"wall\"\n");
  EXPECT_NE(m.find("protocol.pressure"), std::string::npos) << m;
  m = message_of("[box]\nboundary = \"periodic\"\n" + base +
                 "[protocol]\nkind = \"compact\"\nphi_target = 0.7\n[biaxial]\nenabled = true\nstrain_measure = "
                 "\"interior\"\n");
  EXPECT_NE(m.find("biaxial.strain_measure"), std::string::npos) << m;
  m = message_of("[box]\nboundary = \"periodic\"\n" + base +
                 "[protocol]\nkind = \"compact\"\nphi_target = 0.7\n[biaxial]\nenabled = true\nstress = \"wall\"\n");
  EXPECT_NE(m.find("biaxial.stress"), std::string::npos) << m;
  // and what it can: a compaction to phi (judged by the virial pressure, the default there)
  EXPECT_EQ(
      message_of("[box]\nboundary = \"periodic\"\n" + base + "[protocol]\nkind = \"compact\"\nphi_target = 0.7\n"), "");
  const Scene sc = parse_scene(
      "[box]\nboundary = \"periodic\"\n" + base + "[protocol]\nkind = \"compact\"\nphi_target = 0.7\n", "p.toml", {});
  EXPECT_TRUE(sc.protocol.pressure_virial);
}

// A frictionless compaction of a box periodic in both axes from phi 0.5 to 0.86 (jammed), relaxed by
// FIRE (plain damped dynamics leaves a frictionless packing's network KE above 1e-14 at the
// 200,000-step guard: its only damping is along the normals), then a biaxial test of strain 1e-4
// (in its linear range: at 1e-2 rearrangements make E of this small frictionless packing negative): the same bits on
// every backend and thread count; phi is the whole box's (the disks' area over the box's), the judged pressure the
// virial one, positive and static; no wall contact anywhere.
TEST(PeriodicProtocol, CompactionRelaxationAndBiaxialGiveTheSameBitsEverywhere) {
  const std::string toml = R"(
[box]
boundary = "periodic"
[particles]
count = 300
phi = 0.5
seed = 7
[contact]
mu = 0.0
[protocol]
kind = "compact"
strain_rate = 1e-2
phi_target = 0.86
relaxation = "fire"
[biaxial]
enabled = true
increments = 2
strain = 1e-4
)";
  const Scene sc = parse_scene(toml, "periodic.toml", {});
  std::set<std::uint64_t> hashes;
  ProtocolResult first;
  System last;
  for (const auto& [name, threads] : std::vector<std::pair<std::string, int>>{
           {"scalar", 1}, {"simd", 1}, {"omp", 2}, {"omp-simd", 2}, {"omp-simd", 3}}) {
    System s;
    build_system(sc, s);
    auto b = make_backend(name, threads, BackendOptions{0});
    TimeSeries ts;
    ProtocolResult r = run_protocol(sc, s, *b, ts, sc.sample_interval(), false);
    hashes.insert(state_hash(s));
    if (hashes.size() == 1 && name == "scalar") {
      first = r;
      last = s;
    }
  }
  EXPECT_EQ(hashes.size(), 1u) << "every backend and thread count gives the same state";
  ASSERT_TRUE(first.has_final);
  const Measurement& m = first.final.m;
  double area = 0;
  for (std::size_t i = 0; i < last.p.n; ++i) area += std::numbers::pi * last.p.diameter[i] * last.p.diameter[i] / 4;
  // the relaxed packing's own box (the biaxial test moved the box afterwards)
  EXPECT_GE(m.phi, 0.86);
  EXPECT_NEAR(m.window.area(), first.biaxial.front().r.m.window.area(), 1e-12);
  EXPECT_TRUE(first.final.relax.reached) << "static";
  EXPECT_GT(first.final.pressure, 0);
  EXPECT_EQ(first.final.pressure, m.pressure_virial) << "judged by the virial pressure";
  EXPECT_EQ(m.n_wall_contacts, 0u);
  EXPECT_NEAR(area / m.window.area(), m.phi, 1e-12) << "phi over the whole box";
  EXPECT_EQ(first.biaxial.size(), 3u);
  EXPECT_TRUE(std::isfinite(first.E) && first.E > 0);
}

// Disks read from a CSV file into a periodic box: one straddling the boundary is no wall
// overlap, two overlapping across the boundary are refused as an overlap.
TEST(PeriodicScene, ParticleFileAcrossTheBoundary) {
  test::TempDir dir("periodic_csv");
  auto build = [&](const std::string& rows) {
    dir.file("p.csv", "id,x,y,vx,vy,omega,diameter\n" + rows);
    const Scene sc = parse_scene("[box]\nwidth = 10\nboundary = \"periodic\"\n[particles]\nfile = \"p.csv\"\n",
                                 (dir.path() / "scene.toml").string(), {}, dir.path().string());
    System s;
    try {
      build_system(sc, s);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(build("1,0.2,5,0,0,0,1\n2,5,9.9,0,0,0,1\n"), "") << "straddling the boundary is allowed";
  const std::string m = build("1,0.2,5,0,0,0,1\n2,9.5,5.1,0,0,0,1\n");
  EXPECT_NE(m.find("overlap"), std::string::npos) << m;
}

}  // namespace
