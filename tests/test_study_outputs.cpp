// The output policy of `jamdem figures` and `jamdem accuracy` (driver/output/output_policy.hpp,
// docs/reliability.md): every file either writes into its folder is checked before anything
// runs; another program's file, a FIFO or a folder at one of those names is refused (exit 2)
// and left as it was; --overwrite replaces a file; jamdem's own files are replaced without
// it; the folder itself is checked and locked, so a second study in it is refused.
// The refusals come before any simulation, so those cases take milliseconds; the cases that
// write use the smallest work there is (figures --dry-run, accuracy's quick collisions).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "driver/output/output_policy.hpp"
#include "driver/studies/accuracy.hpp"
#include "driver/studies/figures.hpp"
#include "tests/bin_util.hpp"

using namespace jamdem;
using namespace jamdem::test;

namespace {

const std::string kForeign = "another program's table\n1,2,3\n";
const std::string kForeignPng = std::string("\x89PNG\r\n\x1a\n", 8) + "not a picture jamdem drew";

void expect_has(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << part << "' not in: " << text;
}

bool fifo_at(const fs::path& p) {
  std::error_code ec;
  return fs::is_fifo(fs::symlink_status(p, ec));
}

// The folder holds only what the study lists as its outputs (and the locks beside them,
// and a sweep's task checkpoints), each of them jamdem's own of its kind.
void expect_only_own_outputs(const fs::path& dir, const std::vector<OutputPath>& outs) {
  std::set<std::string> listed;
  for (const OutputPath& o : outs) listed.insert(fs::path(o.path).filename().string());
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.ends_with(".lock") || name.ends_with(".tasks")) continue;
    EXPECT_TRUE(listed.count(name)) << name << " is written but not among the outputs the policy checks";
  }
  for (const OutputPath& o : outs)
    if (fs::exists(o.path)) {
      EXPECT_TRUE(jamdem_file(o.path, o.kind)) << o.path << " is not marked as jamdem's " << o.kind;
    }
}

// What the test put at an output name is still there, as it was.
void expect_untouched(const std::string& kind, const fs::path& at) {
  if (kind == "file") {
    EXPECT_EQ(slurp(at), kForeign);
  } else if (kind == "png") {
    EXPECT_EQ(slurp(at), kForeignPng);
  } else if (kind == "dir") {
    EXPECT_TRUE(fs::exists(at / "inside"));
  } else if (kind == "fifo") {
    EXPECT_TRUE(fifo_at(at));
  }
}

}  // namespace

// One foreign thing at a time at one of the names figures writes: the call is refused
// before it writes a scene or measures anything, and the thing is as it was.
TEST(StudyOutputs, FiguresRefusesAForeignFileBeforeRunningAnything) {
  struct Case {
    const char* name;
    const char* kind;  // "file", "png", "dir", "fifo"
    const char* says;
  };
  const Case cases[] = {
      {"results.csv", "file", "not a file jamdem wrote (its first line is not # written by jamdem"},
      {"results.md", "file", "<!-- written by jamdem"},
      {"scene_moduli.toml", "file", "not a file jamdem wrote"},
      {"fig2_p_phi.png", "png", "not a picture jamdem drew"},
      {"error_vs_time.svg", "file", "not a picture jamdem drew"},
      {"moduli.h5", "file", "not a file jamdem wrote"},
      {"curves_mu0.toml", "fifo", "not a regular file"},
      {"fig4_moduli.png", "dir", "a folder is there, which jamdem never replaces"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const TempDir d("study_fig_foreign");
    fs::create_directories(d.path() / "out");
    const fs::path at = d.path() / "out" / c.name;
    const std::string kind = c.kind;
    if (kind == "file") d.file(std::string("out/") + c.name, kForeign);
    if (kind == "png") d.file(std::string("out/") + c.name, kForeignPng);
    if (kind == "dir") fs::create_directories(at / "inside");
    if (kind == "fifo") {
      ASSERT_EQ(::mkfifo(at.c_str(), 0644), 0);
    }
    const auto r = run_bin(d, "figures --profile smoke --out out --quiet");
    EXPECT_EQ(r.rc, 2) << r.err;
    expect_has(r.err, "--out out/" + std::string(c.name) + ": ");
    expect_has(r.err, c.says);
    if (kind != "dir") expect_has(r.err, "--overwrite");
    EXPECT_EQ(r.out, "") << "nothing is measured or projected";
    EXPECT_FALSE(fs::exists(d.path() / "out" / "scene_curves.toml")) << "nothing is written";
    expect_untouched(kind, at);
  }
  // --plot-only writes only the figures and tables, which are checked the same way
  const TempDir d("study_fig_plot_only");
  fs::create_directories(d.path() / "out");
  d.file("out/results.csv", kForeign);
  const auto r = run_bin(d, "figures --profile smoke --out out --plot-only");
  EXPECT_EQ(r.rc, 2) << r.err;
  expect_has(r.err, "--out out/results.csv: ");
  EXPECT_EQ(slurp(d.path() / "out" / "results.csv"), kForeign);
}

TEST(StudyOutputs, AccuracyRefusesAForeignFileBeforeRunningAnything) {
  struct Case {
    const char* name;
    const char* kind;
    const char* args;
    const char* says;
  };
  const Case cases[] = {
      {"collisions.csv", "file", "--no-plot", "its first line is not # written by jamdem"},
      {"accuracy.md", "file", "--no-plot", "<!-- written by jamdem"},
      {"collisions.png", "png", "", "not a picture jamdem drew"},
      {"collisions.csv", "fifo", "--no-plot", "not a regular file"},
      {"accuracy.md", "dir", "--no-plot", "a folder is there, which jamdem never replaces"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const TempDir d("study_acc_foreign");
    fs::create_directories(d.path() / "acc");
    const fs::path at = d.path() / "acc" / c.name;
    const std::string kind = c.kind;
    if (kind == "file") d.file(std::string("acc/") + c.name, kForeign);
    if (kind == "png") d.file(std::string("acc/") + c.name, kForeignPng);
    if (kind == "dir") fs::create_directories(at / "inside");
    if (kind == "fifo") {
      ASSERT_EQ(::mkfifo(at.c_str(), 0644), 0);
    }
    const auto r = run_bin(d, std::string("accuracy --quick --only collisions --out acc ") + c.args);
    EXPECT_EQ(r.rc, 2) << r.err;
    expect_has(r.err, "--out acc/" + std::string(c.name) + ": ");
    expect_has(r.err, c.says);
    if (kind != "dir") expect_has(r.err, "--overwrite");
    EXPECT_EQ(r.err.find("collisions verlet"), std::string::npos) << "nothing runs: " << r.err;
    for (const char* f : {"collisions.csv", "accuracy.md"})
      if (f != std::string(c.name)) {
        EXPECT_FALSE(fs::exists(d.path() / "acc" / f)) << f;
      }
    expect_untouched(kind, at);
  }
  // a table of another problem is no output of --only collisions (without plots): not checked
  const TempDir d("study_acc_other");
  fs::create_directories(d.path() / "acc");
  d.file("acc/pressure.csv", kForeign);
  d.file("acc/collisions.csv", kForeign);
  const auto r = run_bin(d, "accuracy --quick --only collisions --no-plot --out acc");
  EXPECT_EQ(r.rc, 2) << r.err;
  expect_has(r.err, "acc/collisions.csv");
  EXPECT_EQ(r.err.find("pressure.csv"), std::string::npos) << r.err;
}

// --overwrite replaces another program's files and a FIFO (the new file is renamed over
// them); the next call replaces the files jamdem wrote without it. figures --dry-run
// writes the scenes and sweeps and measures for half a second.
TEST(StudyOutputs, FiguresOverwriteReplacesAndItsOwnFilesAreReplaced) {
  const TempDir d("study_fig_overwrite");
  fs::create_directories(d.path() / "out");
  d.file("out/scene_curves.toml", kForeign);
  ASSERT_EQ(::mkfifo((d.path() / "out" / "moduli.toml").c_str(), 0644), 0);
  auto r = run_bin(d, "figures --profile smoke --out out --dry-run");
  ASSERT_EQ(r.rc, 2) << r.err;
  r = run_bin(d, "figures --profile smoke --out out --dry-run --overwrite");
  ASSERT_EQ(r.rc, 0) << r.err;
  expect_has(r.out, "projected run time");
  EXPECT_EQ(slurp(d.path() / "out" / "scene_curves.toml").rfind("# written by jamdem figures", 0), 0u);
  EXPECT_FALSE(fifo_at(d.path() / "out" / "moduli.toml"));
  FiguresOptions opt;
  opt.profile = "smoke";
  opt.out = (d.path() / "out").string();
  opt.dry_run = true;
  expect_only_own_outputs(d.path() / "out", figures_outputs(opt));
  r = run_bin(d, "figures --profile smoke --out out --dry-run");
  EXPECT_EQ(r.rc, 0) << r.err;
}

// The smoke profile (seconds) over another program's scene, result file, table and
// pictures and FIFOs at two names, with --overwrite: the foreign result file is removed
// before the sweeps (a sweep would refuse it), everything else is renamed over; then a call
// without the flag replaces jamdem's own files and reuses its results.
TEST(StudyOutputs, FiguresOverwriteReplacesResultsPicturesAndTables) {
  if (!python_imports("matplotlib, h5py")) GTEST_SKIP() << "no matplotlib and h5py for /usr/bin/python3";
  const TempDir d("study_fig_full");
  const fs::path out = d.path() / "out";
  fs::create_directories(out);
  for (const char* f : {"scene_curves.toml", "curves_mu0.h5", "results.csv", "error_vs_time.svg"})
    d.file(std::string("out/") + f, kForeign);
  d.file("out/fig2_p_phi.png", kForeignPng);
  for (const char* f : {"moduli.toml", "results.md"}) ASSERT_EQ(::mkfifo((out / f).c_str(), 0644), 0);
  auto r = run_bin(d, "figures --profile smoke --out out --quiet --overwrite");
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  FiguresOptions opt;
  opt.profile = "smoke";
  opt.out = out.string();
  expect_only_own_outputs(out, figures_outputs(opt));
  for (const char* f : {"moduli.toml", "results.md"}) EXPECT_FALSE(fifo_at(out / f)) << f;
  r = run_bin(d, "figures --profile smoke --out out --quiet");
  EXPECT_EQ(r.rc, 0) << r.err;
  expect_has(r.out, "0 to run");
}

// The quick collisions problem (under a second) over another program's table and picture
// with --overwrite, then again without: each file is jamdem's and listed by accuracy_outputs.
TEST(StudyOutputs, AccuracyOverwriteReplacesAndItsOwnFilesAreReplaced) {
  const bool plots = python_imports("matplotlib");
  const std::string plot = plots ? "" : " --no-plot";
  const TempDir d("study_acc_overwrite");
  fs::create_directories(d.path() / "acc");
  d.file("acc/collisions.csv", kForeign);
  d.file("acc/collisions.png", kForeignPng);
  auto r = run_bin(d, "accuracy --quick --only collisions --out acc --overwrite" + plot);
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(slurp(d.path() / "acc" / "collisions.csv").rfind("# written by jamdem accuracy", 0), 0u);
  EXPECT_EQ(slurp(d.path() / "acc" / "accuracy.md").rfind("<!-- written by jamdem accuracy", 0), 0u);
  if (plots) {
    EXPECT_NE(slurp(d.path() / "acc" / "collisions.png"), kForeignPng);
  }
  AccuracyOptions opt;
  opt.quick = true;
  opt.only = "collisions";
  opt.out = (d.path() / "acc").string();
  opt.no_plot = !plots;
  expect_only_own_outputs(d.path() / "acc", accuracy_outputs(opt));
  r = run_bin(d, "accuracy --quick --only collisions --out acc" + plot);
  EXPECT_EQ(r.rc, 0) << r.err;
}

// The folder: a file where it should be, or a name longer than the file system allows, is
// refused before anything runs; a missing one is made.
TEST(StudyOutputs, TheFolderIsCheckedBeforeWork) {
  const TempDir d("study_folder");
  d.file("plain", "a file\n");
  const std::string long_name(300, 'n');
  for (const std::string sub : {"figures --profile smoke --quiet", "accuracy --quick --only collisions --no-plot"}) {
    SCOPED_TRACE(sub);
    auto r = run_bin(d, sub + " --out plain");
    EXPECT_EQ(r.rc, 2) << r.err;
    expect_has(r.err, "--out plain: not a folder");
    EXPECT_EQ(slurp(d.path() / "plain"), "a file\n");
    r = run_bin(d, sub + " --out " + long_name);
    EXPECT_EQ(r.rc, 2) << r.err;
    expect_has(r.err, "the folder name is longer than the file system allows");
    if (::geteuid() != 0) {  // root writes into any folder
      fs::create_directories(d.path() / "ro");
      fs::permissions(d.path() / "ro", fs::perms::owner_read | fs::perms::owner_exec);
      r = run_bin(d, sub + " --out ro");
      EXPECT_EQ(r.rc, 2) << r.err;
      expect_has(r.err, "--out ro: the folder is not writable");
      fs::permissions(d.path() / "ro", fs::perms::owner_all);
    }
  }
  const auto r = run_bin(d, "figures --profile smoke --out new/folder --dry-run");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(d.path() / "new" / "folder" / "scene_curves.toml"));
}

// A study holds its folder's lock while it works: another figures or accuracy in the same
// folder is refused, naming the folder, and writes nothing. First with the lock held here,
// then with a real accuracy call at work in the folder (its trajectory problem: seconds).
TEST(StudyOutputs, ASecondStudyInTheFolderIsRefusedByItsLock) {
  const TempDir d("study_lock");
  fs::create_directories(d.path() / "out");
  {
    const auto held = FileLock::folder((d.path() / "out").string(), "this test");
    for (const std::string sub : {"figures --profile smoke --quiet", "accuracy --quick --only collisions --no-plot"}) {
      const auto r = run_bin(d, sub + " --out out");
      EXPECT_EQ(r.rc, 2) << r.err;
      expect_has(r.err, "the folder out is being written by another jamdem figures or accuracy");
      expect_has(r.err, "out/.jamdem.lock");
    }
    EXPECT_FALSE(fs::exists(d.path() / "out" / "scene_curves.toml"));
    EXPECT_FALSE(fs::exists(d.path() / "out" / "accuracy.md"));
  }

  const TempDir first("study_lock_first");
  const std::string out = (d.path() / "out").string();
  Result busy{};
  std::thread t([&] {
    busy = run_bin_argv(first, {"accuracy", "--quick", "--only", "trajectory", "--no-plot", "--out", out});
  });
  // the first call is at work (it logs the trajectory's horizon holding the lock, with
  // seconds of work left); at most 60 s
  bool working = false;
  for (int k = 0; k < 6000 && !working; ++k) {
    working = slurp(first.path() / "stderr.txt").find("  trajectory ") != std::string::npos;
    if (!working) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const auto second = run_bin(d, "figures --profile smoke --quiet --out out");
  t.join();
  ASSERT_TRUE(working) << "the first call never began: " << busy.err;
  EXPECT_EQ(busy.rc, 0) << busy.err;
  EXPECT_EQ(second.rc, 2) << second.err;
  expect_has(second.err, "the folder out is being written by another jamdem figures or accuracy");
  EXPECT_FALSE(fs::exists(d.path() / "out" / "scene_curves.toml"));
}
