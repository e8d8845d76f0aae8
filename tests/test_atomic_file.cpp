// The one atomic writer (driver/base/atomic_file.hpp): a target holds its old content or the
// whole new one, and nothing of a write that failed is left beside it.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>

#include "bin_util.hpp"
#include "driver/base/atomic_file.hpp"

namespace fs = std::filesystem;
using namespace jamdem;

namespace {

std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST(AtomicFile, ReplacesTheTargetAndLeavesNoTemporary) {
  const test::TempDir d("atomic_ok");
  const std::string target = (d.path() / "out.txt").string();
  d.file("out.txt", "old\n");
  write_file_atomic(target, "new content\n");
  EXPECT_EQ(test::slurp(target), "new content\n");
  EXPECT_EQ(entries(d.path()), 1u);
}

// A write cut short (here by a file-size limit, as a full disk would) throws with the
// file and the reason, and leaves the old content and no temporary.
TEST(AtomicFile, AFailedWriteLeavesTheOldContent) {
  const test::TempDir d("atomic_full");
  const std::string target = (d.path() / "out.txt").string();
  d.file("out.txt", "old\n");
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string what;
  int err = 0;
  try {
    write_file_atomic(target, std::string(100000, 'x'));
  } catch (const AtomicWriteError& e) {
    what = e.what();
    err = e.error();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, handler);
  EXPECT_EQ(err, EFBIG) << what;
  EXPECT_NE(what.find("out.txt.tmp"), std::string::npos) << what;
  EXPECT_EQ(test::slurp(target), "old\n");
  EXPECT_EQ(entries(d.path()), 1u);
}

// A rename that cannot happen (the target is a folder with something in it) throws, and
// neither the folder nor the temporary is left changed or behind.
TEST(AtomicFile, AFailedRenameLeavesNoTemporary) {
  const test::TempDir d("atomic_rename");
  fs::create_directories(d.path() / "busy" / "inside");
  const std::string target = (d.path() / "busy").string();
  EXPECT_THROW(write_file_atomic(target, "x"), AtomicWriteError);
  EXPECT_TRUE(fs::is_directory(d.path() / "busy" / "inside"));
  EXPECT_EQ(entries(d.path()), 1u);
}

// A temporary written by another writer (HDF5, the plot script) is put in place by
// commit(); one never committed is removed.
TEST(AtomicFile, CommitTakesAForeignTemporaryAndAnAbandonedOneIsRemoved) {
  const test::TempDir d("atomic_foreign");
  const std::string target = (d.path() / "pic.png").string();
  {
    AtomicFile f(target, ".partial.png");
    EXPECT_EQ(f.temp(), target + ".partial.png");
    std::ofstream(f.temp()) << "picture";
    f.commit();
  }
  EXPECT_EQ(test::slurp(target), "picture");
  {
    AtomicFile f(target, ".partial.png");
    std::ofstream(f.temp()) << "half a picture";
  }
  EXPECT_EQ(test::slurp(target), "picture");
  EXPECT_EQ(entries(d.path()), 1u);
}
