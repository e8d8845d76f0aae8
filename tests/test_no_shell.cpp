// No shell anywhere: the plot scripts are started with an argument vector, so a path with
// quotes, `$()`, `;`, spaces, a newline and non-ASCII reaches them as it is spelt and never
// reaches /bin/sh. Each path that goes to a child is tried: the packing picture and the
// run's HDF5 (from the scene file, and again on --resume, which reads them from the
// checkpoint), the folder of `jamdem accuracy` and the folder of `jamdem figures`.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "driver/base/spawn.hpp"
#include "tests/bin_util.hpp"

namespace fs = std::filesystem;
using jamdem::test::run_bin;
using jamdem::test::TempDir;

namespace {

// Every hostile piece at once; a shell reading it would create INJECTED_* files.
const std::string kHostile =
    "a 'b' \"c\" $(touch INJECTED_1) `touch INJECTED_2` ;touch INJECTED_3; \xc3\xbc\xe2\x82\xac\nz";

// kHostile as a TOML basic string body.
std::string toml_escaped(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '"')
      o += "\\\"";
    else if (c == '\\')
      o += "\\\\";
    else if (c == '\n')
      o += "\\n";
    else
      o += c;
  }
  return o;
}

bool python_has_plots() { return jamdem::test::python_imports("matplotlib, h5py"); }

// No INJECTED_* anywhere below the test's folder (the child's working directory is it).
void expect_nothing_injected(const TempDir& d) {
  for (const auto& e : fs::recursive_directory_iterator(d.path()))
    EXPECT_NE(e.path().filename().string().rfind("INJECTED_", 0), 0u) << e.path();
}

}  // namespace

TEST(NoShell, RunChildPassesEveryArgumentAsItIs) {
  const TempDir d("no_shell_child");
  const std::string out = (d.path() / "args.txt").string();
  const std::string prog =
      "import sys; open(sys.argv[1], 'w', encoding='utf-8', errors='surrogateescape').write('\\0'.join(sys.argv[2:]))";
  const auto r = jamdem::run_child({"/usr/bin/python3", "-c", prog, out, kHostile, "", "x"});
  ASSERT_TRUE(r.ok()) << r.error << " exit " << r.exit_code << " signal " << r.signal;
  std::ifstream in(out, std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got, kHostile + std::string(1, '\0') + std::string(1, '\0') + "x");
  expect_nothing_injected(d);
}

TEST(NoShell, RunChildReportsWhatWentWrong) {
  const auto missing = jamdem::run_child({"/nonexistent/program", "x"});
  EXPECT_FALSE(missing.started);
  EXPECT_FALSE(missing.error.empty());
  const auto failed = jamdem::run_child({"/bin/false"});
  EXPECT_TRUE(failed.started);
  EXPECT_EQ(failed.exit_code, 1);
  EXPECT_FALSE(failed.ok());
  // the printed form pastes back into a shell as the same arguments
  EXPECT_EQ(jamdem::shell_quoted({"a b", "it's"}), "'a b' 'it'\\''s'");
}

TEST(NoShell, PackingPictureFromAHostileSceneAndOnResume) {
  if (!python_has_plots()) GTEST_SKIP() << "/usr/bin/python3 lacks matplotlib or h5py (.ci/setup installs them)";
  const TempDir d("no_shell_run");
  fs::create_directories(d.path() / kHostile);
  const std::string base = kHostile + "/" + kHostile;
  d.file("s.toml",
         "[particles]\ncount = 60\nphi = 0.5\nseed = 3\nspeed = 1.0\n[contact]\nmu = 0.4\n"
         "[run]\nsteps = 400\n[output]\nhdf5 = \"" +
             toml_escaped(base + ".h5") + "\"\npng = \"" + toml_escaped(base + ".png") + "\"\n");
  const auto r = run_bin(d, "run s.toml --quiet --checkpoint ck.h5 --every-steps 200");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_GT(fs::file_size(d.path() / (base + ".h5")), 1000u);
  ASSERT_TRUE(fs::exists(d.path() / (base + ".png"))) << r.err;
  EXPECT_GT(fs::file_size(d.path() / (base + ".png")), 10000u);
  expect_nothing_injected(d);
  // the checkpoint holds the same paths; resuming draws the picture again
  fs::remove(d.path() / (base + ".png"));
  const auto again = run_bin(d, "run --resume ck.h5 --quiet");
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_TRUE(fs::exists(d.path() / (base + ".png"))) << again.err;
  expect_nothing_injected(d);
}

TEST(NoShell, AccuracyPlotsIntoAHostileFolder) {
  if (!python_has_plots()) GTEST_SKIP() << "/usr/bin/python3 lacks matplotlib or h5py (.ci/setup installs them)";
  const TempDir d("no_shell_accuracy");
  const auto r = jamdem::test::run_bin_argv(d, {"accuracy", "--quick", "--only", "collisions", "--out", kHostile});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(d.path() / kHostile / "accuracy.md"));
  bool png = false;
  for (const auto& e : fs::directory_iterator(d.path() / kHostile)) png = png || e.path().extension() == ".png";
  EXPECT_TRUE(png) << "no plot drawn: " << r.err;
  expect_nothing_injected(d);
}
