// Memory needs estimated before anything is allocated (driver/scene/memory.hpp): the
// estimate bounds the peak of a real run from above, within a small factor; the states a
// protocol holds are counted; a run past the memory available is refused (exit 2) with the
// estimate and the limit, before the first array of its disks exists.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "bin_util.hpp"
#include "driver/base/spawn.hpp"
#include "driver/scene/memory.hpp"

using namespace jamdem;

namespace {

std::string lattice_scene(std::size_t n, double phi) {
  return "[particles]\ncount = " + std::to_string(n) + "\nphi = " + std::to_string(phi) +
         "\nplacement = \"lattice\"\n[run]\nsteps = 20\n";
}

// The largest resident set of the children waited for so far, in bytes.
double children_peak() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_maxrss) * 1024.0;
}

void write_file(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

}  // namespace

TEST(MemoryEstimate, BoundsThePeakOfARealRunWithinTwoAndAHalf) {
  // gtest_discover_tests runs each test in its own process: the children here are the only
  // ones whose peak getrusage reports.
  const test::TempDir d("memory_peak");
  write_file(d.path() / "small.toml", lattice_scene(1000, 0.84));
  ASSERT_EQ(test::run_bin(d, "run --quiet --backend simd small.toml").rc, 0);
  const double base = children_peak();
  const std::size_t n = 300000;
  write_file(d.path() / "big.toml", lattice_scene(n, 0.84));
  ASSERT_EQ(test::run_bin(d, "run --quiet --backend simd big.toml").rc, 0);
  const double used = children_peak() - base;
  const MemoryNeed need = memory_need(load_scene_file((d.path() / "big.toml").string(), {}), false);
  EXPECT_EQ(need.disks, n);
  EXPECT_GE(need.bytes(), used) << need.describe() << "; measured " << format_bytes(used);
  EXPECT_LE(need.bytes(), 2.5 * used) << need.describe() << "; measured " << format_bytes(used);
}

TEST(MemoryEstimate, CountsTheStatesAProtocolHolds) {
  const Scene def = load_scene_or_default("", {});  // compact to a pressure target, 64 stored states
  ASSERT_GT(def.protocol.pressure_target, 0.0);
  const MemoryNeed plain = memory_need(def, false), with_ck = memory_need(def, true);
  const double held = 1 + 1 + static_cast<double>(def.protocol.keep_states);
  EXPECT_EQ(plain.states, held + 1);  // and the output file's image
  EXPECT_EQ(with_ck.states, 2 * held);
  const MemoryNeed fewer = memory_need(load_scene_or_default("", {"protocol.keep_states=8"}), false);
  EXPECT_EQ(plain.states - fewer.states, static_cast<double>(def.protocol.keep_states) - 8);
  EXPECT_EQ(fewer.state_bytes, plain.state_bytes);
  // linear in the disks
  const MemoryNeed twice = memory_need(load_scene_or_default("", {"particles.count=2000"}), false);
  EXPECT_DOUBLE_EQ(twice.state_bytes, 2 * plain.state_bytes);
}

TEST(MemoryEstimate, RefusesPastTheMemoryAvailableNamingBoth) {
  const MemoryAvailable have = memory_available();
  ASSERT_TRUE(std::isfinite(have.bytes)) << "no memory limit could be read";
  // a run that fits once and not twice: refused for two workers only
  const Scene one = load_scene_or_default("", {"particles.count=1000"});
  const double per_1000 = memory_need(one, false).bytes();
  const auto fit = static_cast<std::size_t>(0.6 * have.bytes / per_1000 * 1000);
  Scene s = one;
  s.count = fit;
  EXPECT_NO_THROW(check_memory(s, false, 1));
  try {
    check_memory(s, false, 2);
    ADD_FAILURE() << "two workers of " << memory_need(s, false).describe() << " fit in " << format_bytes(have.bytes);
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("for each of 2 workers"), std::string::npos) << m;
    EXPECT_NE(m.find(have.source), std::string::npos) << m;
    EXPECT_NE(m.find("--workers"), std::string::npos) << m;
  }
}

TEST(MemoryEstimate, AnAddressSpaceLimitIsHonouredBeforeAllocating) {
  // util-linux prlimit (no shell): 200 MB of address space for a run of 10^6 disks. The
  // refusal comes before the disks exist: exit 2, not std::bad_alloc or a signal.
  const test::TempDir d("memory_rlimit");
  write_file(d.path() / "big.toml", lattice_scene(1000000, 0.84));
  const ChildResult c =
      run_child({"/usr/bin/prlimit", "--as=200000000", JAMDEM_BIN, "run", "big.toml"},
                {d.path().string(), (d.path() / "out.txt").string(), (d.path() / "err.txt").string()});
  ASSERT_TRUE(c.started);
  EXPECT_EQ(c.signal, 0);
  EXPECT_EQ(c.exit_code, 2);
  const std::string err = test::slurp(d.path() / "err.txt");
  EXPECT_NE(err.find("this run needs about 1000000 disks"), std::string::npos) << err;
  EXPECT_NE(err.find("RLIMIT_AS"), std::string::npos) << err;
}
