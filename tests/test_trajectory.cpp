// Trajectories (docs/trajectories.md): the LAMMPS dumps parsed item by item and compared with
// the run's own HDF5 file, frames at exactly the multiples of output.snapshot_every, the
// events of StepLoop::snapshot, the state hash with and without frames, the output policy on
// the new paths, and the H5MD file and its XDMF sidecar checked by tests/check_trajectory.py.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/cli/run.hpp"
#include "driver/output/trajectory.hpp"
#include "driver/run/step_loop.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "bin_util.hpp"
#include "h5_file.hpp"

namespace fs = std::filesystem;

namespace {

using jamdem::test::H5File;
using jamdem::test::slurp;
using jamdem::test::TempDir;

const char* kGas = "[particles]\ncount = 80\nphi = 0.5\nseed = 3\nspeed = 1.0\n[run]\nsteps = 200\n";
const char* kCompact =
    "[particles]\ncount = 120\nseed = 4\n[protocol]\nkind = \"compact\"\nstrain_rate = 1e-2\n"
    "phi_target = 0.8\nmax_relax_steps = 600\n";
const char* kFrictionless = "[contact]\nmu = 0.0\n";

// ---- a LAMMPS dump, read as LAMMPS and OVITO read it ----

struct DumpFrame {
  std::uint64_t step = 0;
  std::array<double, 6> bounds{};              // xlo xhi ylo yhi zlo zhi
  std::vector<std::vector<std::string>> rows;  // the words of each atom or entry line
};

// Every frame of a dump: ITEM: TIMESTEP, the step, ITEM: <count_item>, the count, ITEM: BOX
// BOUNDS ff ff ff and its three lines, the column line, then exactly count lines of as many
// words as there are columns. Any other line is a failure.
std::vector<DumpFrame> parse_dump(const std::string& text, const std::string& count_item, const std::string& columns) {
  std::vector<DumpFrame> frames;
  std::istringstream in(text);
  std::string line;
  const std::size_t ncols = [&] {  // the words after "ITEM: ATOMS" or "ITEM: ENTRIES"
    std::istringstream w(columns);
    std::size_t n = 0;
    for (std::string x; w >> x;) ++n;
    return n - 2;
  }();
  auto next = [&](const char* what) {
    if (!std::getline(in, line)) {
      ADD_FAILURE() << "the dump ends before " << what << " of frame " << frames.size();
      return false;
    }
    return true;
  };
  while (std::getline(in, line)) {
    DumpFrame f;
    EXPECT_EQ(line, "ITEM: TIMESTEP") << "frame " << frames.size();
    if (!next("the step")) break;
    f.step = std::stoull(line);
    if (!next("the count item")) break;
    EXPECT_EQ(line, "ITEM: " + count_item);
    if (!next("the count")) break;
    const std::size_t count = std::stoull(line);
    if (!next("the box")) break;
    EXPECT_EQ(line, "ITEM: BOX BOUNDS ff ff ff");
    for (int k = 0; k < 3; ++k) {
      if (!next("a box line")) return frames;
      std::istringstream b(line);
      b >> f.bounds[2 * k] >> f.bounds[2 * k + 1];
      EXPECT_FALSE(b.fail()) << line;
    }
    if (!next("the columns")) break;
    EXPECT_EQ(line, columns);
    for (std::size_t r = 0; r < count; ++r) {
      if (!next("a row")) return frames;
      std::istringstream w(line);
      std::vector<std::string> words;
      for (std::string x; w >> x;) words.push_back(x);
      EXPECT_EQ(words.size(), ncols) << line;
      f.rows.push_back(words);
    }
    frames.push_back(f);
  }
  return frames;
}

const std::string kAtoms = "ITEM: ATOMS id type x y z radius vx vy omegaz fx fy";
const std::string kEntries = "ITEM: ENTRIES id1 id2 fn ft ut sliding";

double num(const std::string& w) { return std::strtod(w.c_str(), nullptr); }

// jamdem run in-process, quiet, with the scene text and --set overrides; the final state hash.
std::string run_in_process(const TempDir& d, const std::string& scene, std::vector<std::string> sets,
                           const std::string& out = "") {
  jamdem::RunOptions o;
  o.scene_path = d.file("scene.toml", scene);
  o.overrides = std::move(sets);
  o.quiet = true;
  o.out = out.empty() ? "" : (d.path() / out).string();
  o.png = "";
  const jamdem::RunOutcome r = jamdem::run_scene(o);
  EXPECT_EQ(r.status, 0);
  return r.state_hash;
}

std::string set_path(const TempDir& d, const char* key, const char* name) {
  return std::string("output.") + key + "=\"" + (d.path() / name).string() + "\"";
}

// ---- tests ----

TEST(Trajectory, DumpParsesFrameByFrameAndItsLastFrameIsTheRunsState) {
  const TempDir d("traj_dump");
  run_in_process(d, kGas, {set_path(d, "dump", "gas.dump"), "output.snapshot_every=50"}, "run.h5");
  const auto frames = parse_dump(slurp(d.path() / "gas.dump"), "NUMBER OF ATOMS", kAtoms);
  ASSERT_EQ(frames.size(), 5u);  // 0 (start), 50, 100, 150, 200 (every, and the end: one state)
  const H5File f((d.path() / "run.h5").string());
  ASSERT_TRUE(f.ok());
  const auto id = f.uints("/state/id");
  const auto diameter = f.doubles("/state/diameter");
  ASSERT_EQ(id.size(), 80u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].step, 50 * k);
    ASSERT_EQ(frames[k].rows.size(), 80u) << "frame " << k;
    EXPECT_EQ(frames[k].bounds[4], -0.5);
    EXPECT_EQ(frames[k].bounds[5], 0.5);
    for (std::size_t a = 0; a < 80; ++a) {
      const auto& r = frames[k].rows[a];
      EXPECT_EQ(r[0], std::to_string(id[a] + 1)) << "ids from 1, in id order";
      EXPECT_EQ(r[1], diameter[a] == 1.0 ? "1" : "2") << "type 1 large, 2 small";
      EXPECT_EQ(r[4], "0") << "z";
      EXPECT_EQ(num(r[5]), 0.5 * diameter[a]) << "radius";
    }
  }
  // the last frame is the run's /state, to the last bit (%.17g reads back exactly)
  const DumpFrame& last = frames.back();
  const auto box = f.doubles("/state/box");
  for (int k = 0; k < 4; ++k) EXPECT_EQ(last.bounds[k], box[k]);
  const char* cols[] = {"/state/x",  "/state/y",     nullptr,     nullptr,    "/state/vx",
                        "/state/vy", "/state/omega", "/state/fx", "/state/fy"};
  for (int c = 0; c < 9; ++c) {
    if (!cols[c]) continue;
    const auto v = f.doubles(cols[c]);
    for (std::size_t a = 0; a < 80; ++a) ASSERT_EQ(num(last.rows[a][c + 2]), v[a]) << cols[c] << " of disk " << a;
  }
  // the gas moved: the first frame is not the last
  EXPECT_NE(frames.front().rows[0][2], last.rows[0][2]);
  EXPECT_FALSE(fs::exists(d.path() / "gas.dump.partial"));
}

TEST(Trajectory, ContactDumpHoldsTheRunsDiskContactsAtTheEnd) {
  const TempDir d("traj_contacts");
  run_in_process(d, kCompact,
                 {set_path(d, "dump_contacts", "c.dump"), set_path(d, "dump", "a.dump"), "output.snapshot_every=500"},
                 "run.h5");
  const auto frames = parse_dump(slurp(d.path() / "c.dump"), "NUMBER OF ENTRIES", kEntries);
  const auto atoms = parse_dump(slurp(d.path() / "a.dump"), "NUMBER OF ATOMS", kAtoms);
  ASSERT_GE(frames.size(), 3u);
  ASSERT_EQ(frames.size(), atoms.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].step, atoms[k].step) << "frame " << k;
    EXPECT_EQ(frames[k].bounds, atoms[k].bounds) << "frame " << k;
    if (k > 0) {
      EXPECT_GE(frames[k].step, frames[k - 1].step) << "the step clock only grows";
    }
    for (const auto& r : frames[k].rows) {  // ids of the atoms dump, never a wall
      EXPECT_GE(std::stoll(r[0]), 1);
      EXPECT_LE(std::stoll(r[0]), 120);
      EXPECT_GE(std::stoll(r[1]), 1);
      EXPECT_LE(std::stoll(r[1]), 120);
      EXPECT_TRUE(r[5] == "0" || r[5] == "1") << r[5];
    }
  }
  const H5File f((d.path() / "run.h5").string());
  const auto ci = f.ints("/contacts/i"), cj = f.ints("/contacts/j");
  const auto fn = f.doubles("/contacts/fn"), ft = f.doubles("/contacts/ft"), ut = f.doubles("/contacts/ut");
  const auto sl = f.uints("/contacts/sliding");
  std::vector<std::size_t> pairs;  // the disk-disk rows of /contacts, in order
  for (std::size_t k = 0; k < ci.size(); ++k)
    if (cj[k] >= 0) pairs.push_back(k);
  ASSERT_GT(pairs.size(), 100u) << "a compacted packing has a contact network";
  const DumpFrame& last = frames.back();
  ASSERT_EQ(last.rows.size(), pairs.size());
  for (std::size_t e = 0; e < pairs.size(); ++e) {
    const std::size_t k = pairs[e];
    const auto& r = last.rows[e];
    ASSERT_EQ(r[0], std::to_string(ci[k] + 1)) << "entry " << e;
    ASSERT_EQ(r[1], std::to_string(cj[k] + 1)) << "entry " << e;
    EXPECT_EQ(num(r[2]), fn[k]);
    EXPECT_EQ(num(r[3]), ft[k]);
    EXPECT_EQ(num(r[4]), ut[k]);
    EXPECT_EQ(r[5], std::to_string(sl[k]));
  }
}

TEST(Trajectory, FramesComeExactlyAtTheMultiplesOfSnapshotEvery) {
  const TempDir d("traj_every");
  for (std::uint64_t every : {40u, 0u, 1u}) {
    run_in_process(d, kGas,
                   {set_path(d, "trajectory", "t.h5"), set_path(d, "dump", "t.dump"), "run.steps=230",
                    "output.snapshot_every=" + std::to_string(every)});
    std::vector<std::int64_t> want{0};
    for (std::uint64_t s = every; every > 0 && s <= 230; s += every) want.push_back(static_cast<std::int64_t>(s));
    if (want.back() != 230) want.push_back(230);  // the end
    const H5File f((d.path() / "t.h5").string());
    ASSERT_TRUE(f.ok()) << every;
    EXPECT_EQ(f.ints("/particles/all/position/step"), want) << "snapshot_every = " << every;
    EXPECT_EQ(f.ints("/frames/state_step"), want);
    EXPECT_EQ(f.doubles("/particles/all/position/time").size(), want.size());
    const auto dump = parse_dump(slurp(d.path() / "t.dump"), "NUMBER OF ATOMS", kAtoms);
    ASSERT_EQ(dump.size(), want.size());
    for (std::size_t k = 0; k < want.size(); ++k) EXPECT_EQ(dump[k].step, static_cast<std::uint64_t>(want[k]));
  }
}

TEST(Trajectory, WritingFramesLeavesTheStateHash) {
  const TempDir d("traj_hash");
  const std::vector<std::string> all{set_path(d, "trajectory", "t.h5"),      set_path(d, "dump", "t.dump"),
                                     set_path(d, "dump_contacts", "c.dump"), "output.snapshot_every=13",
                                     "output.snapshot_jumps=true",           "output.snapshot_measured=true"};
  // with friction, and without it (no tangential history to read: a frame must not look)
  for (const std::string& scene : {std::string(kGas), std::string(kCompact), std::string(kCompact) + kFrictionless}) {
    const std::string plain = run_in_process(d, scene, {});
    ASSERT_EQ(plain.size(), 16u);
    EXPECT_EQ(run_in_process(d, scene, all), plain) << scene;
    EXPECT_TRUE(fs::exists(d.path() / "t.h5"));
    EXPECT_TRUE(fs::exists(d.path() / "t.h5.xdmf"));
    EXPECT_GT(fs::file_size(d.path() / "c.dump"), 0u);
  }
  // the threaded backend too
  jamdem::RunOptions o;
  o.scene_path = d.file("gas.toml", kGas);
  o.overrides = all;
  o.quiet = true;
  o.out = "";
  o.png = "";
  o.backend = "omp";
  o.threads = 2;
  o.parallel_min = 8;
  EXPECT_EQ(jamdem::run_scene(o).state_hash, run_in_process(d, kGas, {}));
}

TEST(Trajectory, SnapshotWritesTheEventsTheSceneAsksFor) {
  const TempDir d("traj_events");
  jamdem::Scene sc = jamdem::parse_scene(
      kGas, "gas.toml",
      {set_path(d, "dump", "e.dump"), set_path(d, "trajectory", "e.h5"), "output.snapshot_jumps=true"});
  jamdem::System s;
  jamdem::build_system(sc, s);
  auto backend = jamdem::make_backend("scalar", 1);
  jamdem::Trajectory traj(sc);
  EXPECT_TRUE(traj.takes("jump"));
  EXPECT_FALSE(traj.takes("measured"));
  EXPECT_TRUE(traj.takes("end"));
  {
    jamdem::StepLoop bare(*backend, {});
    bare.snapshot(s, "jump");  // no trajectory: nothing
    EXPECT_EQ(bare.trajectory(), nullptr);
  }
  jamdem::StepHooks hooks;
  hooks.trajectory = &traj;
  jamdem::StepLoop loop(*backend, hooks);
  loop.snapshot(s, "jump");
  EXPECT_EQ(traj.frames(), 1u);
  loop.snapshot(s, "measured");  // not asked for
  EXPECT_EQ(traj.frames(), 1u);
  loop.snapshot(s, "end");  // the same state at the same clock: the reason goes to the frame before
  EXPECT_EQ(traj.frames(), 1u);
  for (int k = 0; k < 5; ++k) loop.step(s);  // snapshot_every = 0: no frames from steps
  EXPECT_EQ(traj.frames(), 1u);
  loop.snapshot(s, "jump");
  EXPECT_EQ(traj.frames(), 2u);
  traj.close("complete");
  const H5File f((d.path() / "e.h5").string());
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.ints("/particles/all/position/step"), (std::vector<std::int64_t>{0, 5}));
  EXPECT_EQ(f.string_attr("/parameters", "status"), "complete");
  const auto dump = parse_dump(slurp(d.path() / "e.dump"), "NUMBER OF ATOMS", kAtoms);
  EXPECT_EQ(dump.size(), 2u);
}

// A protocol run takes a frame after every jump of its compaction and at every measured
// packing: as many "jump" frames as /compaction rows, as many "measured" as relaxations,
// each at the step its row names.
TEST(Trajectory, AProtocolRunFramesEveryJumpAndEveryMeasuredPacking) {
  const TempDir d("traj_protocol");
  d.file("c.toml", std::string(kCompact) + "[biaxial]\nenabled = true\nincrements = 2\n");
  const auto r = jamdem::test::run_bin(d,
                                       "run c.toml --out run.h5 --png '' --quiet --set output.trajectory='\"t.h5\"' "
                                       "--set output.snapshot_jumps=true --set output.snapshot_measured=true");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::vector<std::string> reasons;
  {
    const hid_t f = H5Fopen((d.path() / "t.h5").string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t ds = H5Dopen2(f, "/frames/reason", H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    const hid_t sp = H5Dget_space(ds);
    std::vector<char*> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);  // as jamdem writes its strings
    ASSERT_GE(H5Dread(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
    for (char* c : v) reasons.emplace_back(c ? c : "");
    H5Dvlen_reclaim(t, sp, H5P_DEFAULT, v.data());
    H5Tclose(t);
    H5Sclose(sp);
    H5Dclose(ds);
    H5Fclose(f);
  }
  const H5File run((d.path() / "run.h5").string());
  ASSERT_TRUE(run.ok());
  const H5File traj((d.path() / "t.h5").string());
  const auto state_steps = traj.ints("/frames/state_step");
  ASSERT_EQ(state_steps.size(), reasons.size());
  auto count = [&](const std::string& what, std::vector<std::int64_t>& at) {
    for (std::size_t k = 0; k < reasons.size(); ++k)
      if (("," + reasons[k] + ",").find("," + what + ",") != std::string::npos) at.push_back(state_steps[k]);
  };
  std::vector<std::int64_t> jumps, measured;
  count("jump", jumps);
  count("measured", measured);
  const auto jump_steps = run.ints("/compaction/step");
  ASSERT_GT(jump_steps.size(), 10u);
  EXPECT_EQ(jumps, jump_steps);
  std::vector<std::int64_t> relaxed = run.ints("/measurements/step");
  for (std::int64_t st : run.ints("/biaxial/step")) relaxed.push_back(st);
  relaxed.erase(relaxed.begin() + 1);  // biaxial row 0 is the measured packing itself
  EXPECT_EQ(measured, relaxed);
}

TEST(Trajectory, OutputPolicyKeepsForeignFilesAndReplacesJamdemsOwn) {
  const TempDir d("traj_policy");
  d.file("gas.toml", kGas);
  for (const char* key : {"dump", "dump_contacts", "trajectory"}) {
    const std::string foreign = d.file(std::string("foreign_") + key, "ITEM: TIMESTEP\n0\nsomeone else's data\n");
    const auto r = jamdem::test::run_bin(
        d, std::string("run gas.toml --out '' --png '' --quiet --set output.") + key + "='\"" + foreign + "\"'");
    EXPECT_EQ(r.rc, 2) << key << ": " << r.err;
    EXPECT_NE(r.err.find(std::string("output.") + key), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(foreign), "ITEM: TIMESTEP\n0\nsomeone else's data\n") << "left as it was";
    // jamdem's own file of that kind is replaced
    const std::string own = (d.path() / (std::string("own_") + key)).string();
    const std::string set = std::string(" --set output.") + key + "='\"" + own + "\"'";
    ASSERT_EQ(jamdem::test::run_bin(d, "run gas.toml --out '' --png '' --quiet" + set).rc, 0) << key;
    const auto again = jamdem::test::run_bin(d, "run gas.toml --out '' --png '' --quiet --set run.steps=20" + set);
    EXPECT_EQ(again.rc, 0) << key << ": " << again.err;
  }
  // a foreign file where the XDMF sidecar goes
  d.file("t.h5.xdmf", "<Xdmf/>\n");
  const auto x = jamdem::test::run_bin(d, "run gas.toml --out '' --png '' --quiet --set 'output.trajectory=\"t.h5\"'");
  EXPECT_EQ(x.rc, 2) << x.err;
  EXPECT_NE(x.err.find("XDMF"), std::string::npos) << x.err;
  // two outputs of one run at one path
  const auto two = jamdem::test::run_bin(d, "run gas.toml --out run.h5 --png '' --set 'output.dump=\"run.h5\"'");
  EXPECT_EQ(two.rc, 2);
  EXPECT_NE(two.err.find("two outputs of the run are one file"), std::string::npos) << two.err;
}

// A resumed run writes the trajectories its scene or --set names, from the resumed step on
// (docs/trajectories.md: they start again, they are not appended to), with the same bits.
TEST(Trajectory, ResumedRunStartsItsFramesAtTheResumedStep) {
  const TempDir d("traj_resume");
  jamdem::RunOptions o;
  o.scene_path = d.file("gas.toml", kGas);
  o.overrides = {"run.steps=100"};
  o.quiet = true;
  o.out = "";
  o.png = "";
  o.checkpoint.path = (d.path() / "c.ckpt.h5").string();
  o.checkpoint.every_steps = 50;
  ASSERT_EQ(jamdem::run_scene(o).status, 0);
  jamdem::RunOptions r;
  r.resume = o.checkpoint.path;
  r.overrides = {"run.steps=200", set_path(d, "dump", "r.dump"), "output.snapshot_every=40"};
  r.quiet = true;
  r.out = "";
  r.png = "";
  const jamdem::RunOutcome res = jamdem::run_scene(r);
  ASSERT_EQ(res.status, 0);
  EXPECT_EQ(res.state_hash, run_in_process(d, kGas, {}));  // the uninterrupted 200 steps
  const auto frames = parse_dump(slurp(d.path() / "r.dump"), "NUMBER OF ATOMS", kAtoms);
  std::vector<std::uint64_t> steps;
  for (const auto& f : frames) steps.push_back(f.step);
  EXPECT_EQ(steps, (std::vector<std::uint64_t>{120, 160, 200}));
}

// LAMMPS itself reads the dump (read_dump, as a rerun would) and writes back the positions
// and velocities it read: the same numbers, to the last bit.
TEST(Trajectory, LammpsReadDumpReadsTheDump) {
  if (!fs::exists("/usr/bin/lmp")) GTEST_SKIP() << "no /usr/bin/lmp (Debian's lammps, .ci/setup installs it)";
  const TempDir d("traj_lammps");
  run_in_process(d, kGas, {set_path(d, "dump", "gas.dump"), "output.snapshot_every=100"});
  const auto ours = parse_dump(slurp(d.path() / "gas.dump"), "NUMBER OF ATOMS", kAtoms);
  ASSERT_EQ(ours.size(), 3u);
  d.file("in.read",
         "units lj\ndimension 2\nboundary f f p\natom_style sphere\nregion box block 0 20 0 20 -0.5 0.5\n"
         "create_box 2 box\nread_dump gas.dump 200 x y vx vy add yes box yes\n"
         "write_dump all custom back.dump id x y vx vy modify sort id format float %.17g\n");
  const auto c =
      jamdem::run_child({"/usr/bin/lmp", "-in", "in.read", "-log", "none"},
                        {d.path().string(), (d.path() / "lmp.out").string(), (d.path() / "lmp.err").string()});
  ASSERT_TRUE(c.ok()) << slurp(d.path() / "lmp.out") << slurp(d.path() / "lmp.err");
  const std::string back = slurp(d.path() / "back.dump");
  const std::string head = "ITEM: ATOMS id x y vx vy\n";
  const auto at = back.find(head);
  ASSERT_NE(at, std::string::npos) << back;
  std::istringstream rows(back.substr(at + head.size()));
  const DumpFrame& last = ours.back();
  for (std::size_t a = 0; a < last.rows.size(); ++a) {
    std::string id, x, y, vx, vy;
    rows >> id >> x >> y >> vx >> vy;
    ASSERT_EQ(id, last.rows[a][0]);
    EXPECT_EQ(num(x), num(last.rows[a][2])) << "x of atom " << id;
    EXPECT_EQ(num(y), num(last.rows[a][3])) << "y of atom " << id;
    EXPECT_EQ(num(vx), num(last.rows[a][6])) << "vx of atom " << id;
    EXPECT_EQ(num(vy), num(last.rows[a][7])) << "vy of atom " << id;
  }
  EXPECT_NE(back.find("ITEM: NUMBER OF ATOMS\n80\n"), std::string::npos) << back.substr(0, 200);
}

TEST(Trajectory, H5mdAndXdmfPassThePythonChecker) {
  if (!jamdem::test::python_imports("h5py, numpy"))
    GTEST_SKIP() << "/usr/bin/python3 lacks h5py or numpy (.ci/setup installs them)";
  const TempDir d("traj_h5md");
  for (const char* scene : {kGas, kCompact}) {
    run_in_process(d, scene, {set_path(d, "trajectory", "t.h5"), "output.snapshot_every=60"}, "run.h5");
    const auto c = jamdem::run_child({"/usr/bin/python3", JAMDEM_SOURCE_DIR "/tests/check_trajectory.py",
                                      (d.path() / "t.h5").string(), (d.path() / "run.h5").string()},
                                     {"", (d.path() / "check.out").string(), (d.path() / "check.err").string()});
    EXPECT_TRUE(c.ok()) << slurp(d.path() / "check.out") << slurp(d.path() / "check.err");
    EXPECT_NE(slurp(d.path() / "check.out").find("trajectory ok"), std::string::npos) << slurp(d.path() / "check.out");
  }
}

}  // namespace
