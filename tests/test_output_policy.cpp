// The output policy of `jamdem run` (driver/output/output_policy.hpp, docs/reliability.md):
// only jamdem's own file of the same kind is replaced; an input of the run, a non-regular
// file and another program's file are left alone unless --overwrite; outputs are checked
// before the run and locked while it writes them.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "bin_util.hpp"
#include "driver/output/output_policy.hpp"

using namespace jamdem;

namespace {

const char* kShort = R"(
[particles]
count = 20
phi = 0.3
seed = 1
[run]
steps = 10
)";

TEST(OutputPolicy, AnotherProgramsFileAndAnInputAreLeftAlone) {
  test::TempDir d("policy_foreign");
  d.file("s.toml", kShort);
  d.file("mine.h5", "a file of another program\n");
  auto r = test::run_bin(d, "run s.toml --quiet --out mine.h5");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("--out mine.h5: a file is there that jamdem would replace: not a file jamdem wrote"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(test::slurp(d.path() / "mine.h5"), "a file of another program\n");
  r = test::run_bin(d, "run s.toml --quiet --out s.toml");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("it is an input of this run"), std::string::npos) << r.err;
  EXPECT_EQ(test::slurp(d.path() / "s.toml"), kShort);
  r = test::run_bin(d, "run s.toml --quiet --out /dev/null");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("not a regular file"), std::string::npos) << r.err;
  // a checkpoint is not an output file, nor the other way round
  r = test::run_bin(d, "run s.toml --quiet --checkpoint c.h5");
  ASSERT_EQ(r.rc, 0) << r.err;
  r = test::run_bin(d, "run s.toml --quiet --out c.h5");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("a jamdem checkpoint file, not a run file"), std::string::npos) << r.err;
  r = test::run_bin(d, "run s.toml --quiet --out x.h5 --checkpoint x.h5");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("two outputs of the run are one file"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(d.path() / "x.h5"));
}

TEST(OutputPolicy, OwnFilesAreReplacedAndOverwriteReplacesAnything) {
  test::TempDir d("policy_own");
  d.file("s.toml", kShort);
  ASSERT_EQ(test::run_bin(d, "run s.toml --quiet --out r.h5").rc, 0);
  const auto again = test::run_bin(d, "run s.toml --quiet --out r.h5 --checkpoint c.h5");
  EXPECT_EQ(again.rc, 0) << again.err;
  EXPECT_EQ(test::run_bin(d, "run s.toml --quiet --checkpoint c.h5").rc, 0);  // its own checkpoint
  d.file("mine.h5", "a file of another program\n");
  const auto forced = test::run_bin(d, "run s.toml --quiet --out mine.h5 --overwrite");
  EXPECT_EQ(forced.rc, 0) << forced.err;
  EXPECT_EQ(test::slurp(d.path() / "mine.h5").rfind("jamdem run\n", 0), 0u);
}

TEST(OutputPolicy, PathsAreCheckedBeforeTheRunAndLockedWhileItWrites) {
  test::TempDir d("policy_paths");
  d.file("s.toml", kShort);
  auto r = test::run_bin(d, "run s.toml --quiet --out no/such/folder/r.h5");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("does not exist or is not writable"), std::string::npos) << r.err;
  // a folder at an output path is not replaced, not even with --overwrite
  std::filesystem::create_directories(d.path() / "adir");
  r = test::run_bin(d, "run s.toml --quiet --out adir --overwrite");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("--out adir: a folder is there, which jamdem never replaces"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::is_directory(d.path() / "adir"));
  r = test::run_bin(d, "run s.toml --quiet --out " + std::string(300, 'n') + ".h5");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("longer than the file system allows"), std::string::npos) << r.err;
  {
    const FileLock held((d.path() / "r.h5").string(), "this test");
    r = test::run_bin(d, "run s.toml --quiet --out r.h5");
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("is being written by another jamdem run"), std::string::npos) << r.err;
  }
  EXPECT_EQ(test::run_bin(d, "run s.toml --quiet --out r.h5").rc, 0);
}

TEST(OutputPolicy, ItsOwnPictureIsReplacedAnotherIsNot) {
  if (!test::python_imports("matplotlib, h5py")) GTEST_SKIP() << "no matplotlib and h5py for /usr/bin/python3";
  test::TempDir d("policy_png");
  d.file("s.toml", kShort);
  ASSERT_EQ(test::run_bin(d, "run s.toml --quiet --out r.h5 --png p.png").rc, 0);
  const auto again = test::run_bin(d, "run s.toml --quiet --out r.h5 --png p.png");
  EXPECT_EQ(again.rc, 0) << again.err;
  d.file("q.png", "\x89PNG\r\n\x1a\nnot ours");
  const auto other = test::run_bin(d, "run s.toml --quiet --out r.h5 --png q.png");
  EXPECT_EQ(other.rc, 2) << other.err;
  EXPECT_NE(other.err.find("not a picture jamdem drew"), std::string::npos) << other.err;
}

}  // namespace
