// jamdem sweep (docs/sweep.md): the sweep file, task seeds, identical results whatever the
// worker count, rank count or interruption, resume and its refusal, the result file.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <set>
#include <atomic>
#include <sstream>
#include <thread>

#include "bin_util.hpp"
#include "stop_util.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem {
namespace {

using test::TempDir;

const std::string kCurveScene = JAMDEM_SOURCE_DIR "/driver/scenes/pressure_curve_mu0.toml";

// 8 tasks of 60 disks, p(phi) with three forks: a fraction of a second in all.
std::string curve_sweep(const std::string& rates = "[1e-2, 5e-3]", int samples = 2) {
  return "[sweep]\nscene = \"" + kCurveScene + "\"\nsamples = " + std::to_string(samples) +
         "\n\n[set]\n\"particles.count\" = 60\n\"protocol.max_relax_steps\" = 500\n"
         "\"protocol.phi_targets\" = [0.74, 0.78, 0.82]\n\n[grid]\ncontact.mu = [0.0, 0.4]\n"
         "\"protocol.strain_rate\" = " +
         rates + "\n";
}

// Compaction to a static pressure and the biaxial test, both slip rules.
std::string pressure_sweep() {
  return "[sweep]\nscene = \"default\"\nsamples = 2\n[set]\n\"particles.count\" = 60\n"
         "\"protocol.max_relax_steps\" = 400\n\"protocol.pressure_target\" = 0.002\n\"biaxial.increments\" = 2\n"
         "[grid]\n\"protocol.strain_rate\" = [1e-2, 4e-3]\n\"contact.slip\" = [\"literal\", \"truncate\"]\n";
}

std::string parse_error(const std::string& text, bool plan = false) {
  try {
    const SweepSpec sp = parse_sweep(text, "bad.toml");
    if (plan) plan_sweep(sp);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SweepParse, ErrorsNameFileLineKeyAndWhatIsAllowed) {
  struct Case {
    std::string text, want1, want2;
    bool plan;
  };
  const std::string ok_head = "[sweep]\nscene = \"" + kCurveScene + "\"\n";
  const std::vector<Case> cases = {
      {"[grids]\n\"contact.mu\" = [0.1]\n", "bad.toml:1", "allowed sections: grid, set, sweep", false},
      {"[sweep]\nsamples = 0\n", "bad.toml:2: key 'sweep.samples'", "[1, 1000000]", false},
      {"[sweep]\nsampels = 2\n", "key 'sweep.sampels'", "allowed keys in [sweep]: samples, scene", false},
      {ok_head + "[grid]\n\"contact.mu\" = 0.4\n", "bad.toml:4: key 'grid.contact.mu'", "expected an array", false},
      {ok_head + "[grid]\n\"contact.mu\" = []\n", "key 'grid.contact.mu'", "the axis is empty", false},
      {ok_head + "[grid]\nmu = [0.1]\n", "key 'grid.mu'", "section.key", false},
      {ok_head + "[grid]\n\"contact.mu\" = [0.1, 0.1]\n", "key 'grid.contact.mu'", "given twice", false},
      {ok_head + "[set]\n\"contact.mu\" = 0.1\n[grid]\n\"contact.mu\" = [0.2]\n", "bad.toml:6",
       "also given under [set]", false},
      {ok_head + "[grid]\n\"protocol.samples\" = [1, 2]\n", "key 'grid.protocol.samples'", "sweep.samples", false},
      {ok_head + "[set]\n\"output.hdf5\" = \"x.h5\"\n", "key 'set.output.hdf5'", "--out", false},
      {"[sweep]\nscene = \"no_such_scene.toml\"\n", "bad.toml:2: key 'sweep.scene'", "cannot read the scene file",
       false},
      {ok_head + "[grid]\n\"contact.mu\" = [0.4, -1.0]\n",
       "bad.toml:4: [grid] contact.mu: grid point 1 (contact.mu = -1.0)", "out of range; allowed range [0, inf)", true},
      {ok_head + "[grid]\n\"contact.slip\" = [\"literal\", \"bogus\"]\n", "bad.toml:4: [grid] contact.slip",
       "one of: literal, truncate", true},
      {ok_head + "[grid]\n\"contact.muu\" = [0.4]\n", "[grid] contact.muu", "unknown key; allowed keys in [contact]",
       true},
      {ok_head + "[set]\n\"run.dt\" = 0.5\n", "bad.toml: grid point 0", "--force", true},
      {ok_head + "[sweep]\n", "bad.toml", "TOML syntax error", false},
  };
  for (const auto& c : cases) {
    const std::string err = parse_error(c.text, c.plan);
    EXPECT_NE(err.find(c.want1), std::string::npos) << c.text << "\n-> " << err;
    EXPECT_NE(err.find(c.want2), std::string::npos) << c.text << "\n-> " << err;
  }
  // the base scene refusing several samples per task, and samples from a particle file
  const std::string multi = ok_head + "[set]\n\"protocol.samples\" = 3\n";
  EXPECT_NE(parse_error(multi).find("sweep.samples"), std::string::npos);
  const std::string relax = "[sweep]\nscene = \"" JAMDEM_SOURCE_DIR "/driver/scenes/relax.toml\"\nsamples = 2\n";
  EXPECT_NE(parse_error(relax, true).find("needs generated particles"), std::string::npos) << parse_error(relax, true);
}

TEST(SweepParse, DottedKeysAxesInFileOrderAndTheDefinitionReadsBack) {
  const SweepSpec a = parse_sweep(curve_sweep(), "a.toml");
  ASSERT_EQ(a.axes.size(), 2u);
  EXPECT_EQ(a.axes[0].key, "contact.mu");  // bare dotted key, first in the file
  EXPECT_EQ(a.axes[1].key, "protocol.strain_rate");
  EXPECT_EQ(a.axes[1].literals, (std::vector<std::string>{"0.01", "0.005"}));
  EXPECT_EQ(a.axes[0].type, GridAxis::Type::Real);
  EXPECT_EQ(a.points(), 4u);
  EXPECT_EQ(a.tasks(), 8u);
  const SweepSpec b = parse_sweep(a.definition(), "def.toml");  // the canonical form parses to itself
  EXPECT_EQ(b.definition(), a.definition());
  // row-major over the axes, the last fastest
  EXPECT_EQ(a.levels(1), (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(a.levels(2), (std::vector<std::size_t>{1, 0}));
  const auto ov = a.overrides(3);
  ASSERT_EQ(ov.size(), 5u);
  EXPECT_EQ(ov[3], "contact.mu=0.4");
  EXPECT_EQ(ov[4], "protocol.strain_rate=0.005");
  const SweepSpec s =
      parse_sweep("[grid]\n\"contact.slip\" = [\"literal\", \"truncate\"]\n\"particles.seed\" = [3, 9]\n", "s.toml");
  EXPECT_EQ(s.scene_name, "<default scene>");
  EXPECT_EQ(s.axes[0].type, GridAxis::Type::String);
  EXPECT_EQ(s.axes[1].type, GridAxis::Type::Integer);
}

// A task counts its particle-steps as it runs them (the sweep's live rate): every step of
// its main path and forks, n each, the same total as its own count at the end.
TEST(SweepRun, ATaskCountsItsParticleStepsAsItRuns) {
  const SweepPlan plan = plan_sweep(parse_sweep(curve_sweep("[1e-2]", 1), "a.toml"));
  for (const std::size_t t : {std::size_t{0}, plan.tasks.size() - 1}) {
    std::atomic<std::uint64_t> live{0};
    const TaskResult r = run_task(plan.tasks[t], "scalar", 1, {}, {}, &live);
    ASSERT_EQ(r.status, TaskStatus::Ok) << r.message;
    ASSERT_GT(r.m.integer("steps_total"), 0);
    EXPECT_EQ(live.load(), static_cast<std::uint64_t>(r.m.integer("steps_total")) * r.n_particles) << "task " << t;
  }
}

TEST(SweepSeeds, FromTheTaskIndexAlone) {
  const SweepPlan plan = plan_sweep(parse_sweep(curve_sweep("[1e-2, 5e-3]", 3), "a.toml"));
  ASSERT_EQ(plan.tasks.size(), 12u);
  std::set<std::uint64_t> first_positions;
  for (const TaskInfo& t : plan.tasks) {
    EXPECT_EQ(t.point, t.index / 3);
    EXPECT_EQ(t.sample, t.index % 3);
    EXPECT_EQ(t.seed, 1 + static_cast<std::int64_t>(t.sample));  // the scene's seed 1 + sample
    EXPECT_EQ(t.scene.seed, static_cast<std::uint64_t>(t.seed));
    EXPECT_NE(t.set.find("particles.seed=" + std::to_string(t.seed)), std::string::npos) << t.set;
    System s;
    build_system(t.scene, s);
    std::uint64_t bits;
    std::memcpy(&bits, &s.p.x[0], sizeof bits);
    first_positions.insert(bits);
  }
  EXPECT_EQ(first_positions.size(), 3u);  // one start per sample, the same at every grid point
  // a seed axis: the grid value is the base seed
  const SweepPlan ps =
      plan_sweep(parse_sweep("[sweep]\nsamples = 2\n[set]\n\"particles.count\" = 50\n"
                             "[grid]\n\"particles.seed\" = [10, 20]\n",
                             "s.toml"));
  std::vector<std::int64_t> seeds;
  for (const auto& t : ps.tasks) seeds.push_back(t.seed);
  EXPECT_EQ(seeds, (std::vector<std::int64_t>{10, 11, 20, 21}));
}

// A task is the scene `jamdem run` runs with the task's overrides: same state hash.
TEST(SweepSeeds, TaskEqualsJamdemRunWithItsOverrides) {
  TempDir d("sweep_run");
  SweepOptions opt;
  opt.quiet = true;
  const SweepResult r = run_sweep(parse_sweep(curve_sweep(), "a.toml"), opt);
  ASSERT_EQ(r.done(), 8u);
  const std::size_t t = 7;  // mu 0.4, rate 5e-3, sample 1
  std::string args = "run '" + kCurveScene + "' --json --quiet";
  std::istringstream is(r.sets[t]);
  for (std::string ov; is >> ov;) args += " --set '" + ov + "'";
  const auto res = test::run_bin(d, args);
  ASSERT_EQ(res.rc, 0) << res.err;
  EXPECT_NE(res.out.find("\"state_hash\":\"" + r.tasks[t].state_hash + "\""), std::string::npos) << r.sets[t] << "\n"
                                                                                                 << res.out;
  EXPECT_NE(r.tasks[6].state_hash, r.tasks[7].state_hash);  // the samples differ
}

void expect_same_datasets(const std::string& a, const std::string& b, std::size_t more_than = 40) {
  const auto ca = h5_dataset_contents(a), cb = h5_dataset_contents(b);
  ASSERT_GT(ca.size(), more_than);
  ASSERT_EQ(ca.size(), cb.size());
  for (const auto& [k, v] : ca) {
    ASSERT_TRUE(cb.count(k)) << k;
    EXPECT_TRUE(cb.at(k) == v) << "dataset " << k << " differs between " << a << " and " << b;
  }
  EXPECT_TRUE(ca.count("/summary/contact.mu") || ca.count("/summary/contact.slip"));
}

TEST(SweepRun, WorkersOneAndTwoGiveTheSameDatasets) {
  TempDir d("sweep_workers");
  for (const std::string& text : {curve_sweep(), pressure_sweep()}) {
    const SweepSpec sp = parse_sweep(text, "a.toml");
    SweepOptions o1, o2;
    o1.quiet = o2.quiet = true;
    o1.workers = 1;
    o2.workers = 2;
    o1.out = (d.path() / "w1.h5").string();
    o2.out = (d.path() / "w2.h5").string();
    std::filesystem::remove(o1.out);
    std::filesystem::remove(o2.out);
    const SweepResult r1 = run_sweep(sp, o1);
    const SweepResult r2 = run_sweep(sp, o2);
    ASSERT_EQ(r1.done(), sp.tasks());
    EXPECT_EQ(r1.failed(), 0u);
    std::set<std::string> workers;
    for (const auto& t : r2.tasks) workers.insert(t.worker);
    EXPECT_EQ(workers.size(), 2u) << "both workers should have run tasks";
    expect_same_datasets(o1.out, o2.out);
    // what was written is what the result holds, and reads back
    const SweepResult back = read_sweep_h5(o2.out);
    ASSERT_EQ(back.tasks.size(), r2.tasks.size());
    for (std::size_t t = 0; t < back.tasks.size(); ++t) {
      EXPECT_EQ(back.tasks[t].state_hash, r2.tasks[t].state_hash);
      EXPECT_EQ(back.tasks[t].m.integer("steps_total"), r2.tasks[t].m.integer("steps_total"));
      EXPECT_EQ(std::isnan(back.tasks[t].m.real("E")), std::isnan(r2.tasks[t].m.real("E")));
      EXPECT_EQ(back.tasks[t].curve.size(), r2.tasks[t].curve.size());
      EXPECT_EQ(back.tasks[t].biaxial.size(), r2.tasks[t].biaxial.size());
      EXPECT_GT(back.tasks[t].wall_seconds, 0.0);
    }
    EXPECT_EQ(back.identity, r2.identity);
    EXPECT_EQ(back.spec.definition(), sp.definition());
  }
}

TEST(SweepRun, RecordsTheProtocolResults) {
  SweepOptions opt;
  opt.quiet = true;
  const SweepResult c = run_sweep(parse_sweep(curve_sweep(), "a.toml"), opt);
  for (const auto& t : c.tasks) {
    ASSERT_EQ(t.status, TaskStatus::Ok) << t.message;
    EXPECT_EQ(t.n_particles, 60);
    ASSERT_EQ(t.curve.size(), 3u);
    EXPECT_EQ(t.curve[2].m.real("phi_target"), 0.82);
    EXPECT_GT(t.curve[2].m.real("phi"), t.curve[0].m.real("phi"));  // relaxed: near the target, not above it
    EXPECT_GT(t.curve[2].m.real("pressure"), t.curve[0].m.real("pressure"));
    EXPECT_EQ(t.m.real("phi"), t.curve[2].m.real("phi"));  // the last point is the packing
    EXPECT_TRUE(std::isnan(t.m.real("E")));
    EXPECT_GT(t.m.integer("steps_total"), t.steps);  // forks counted
    EXPECT_EQ(t.m.integer("relaxations"), 3);
    EXPECT_EQ(t.m.integer("relax_guard_hits") +
                  (t.curve[0].m.integer("static") + t.curve[1].m.integer("static") + t.curve[2].m.integer("static")),
              3);
  }
  const SweepResult p = run_sweep(parse_sweep(pressure_sweep(), "p.toml"), opt);
  for (const auto& t : p.tasks) {
    ASSERT_EQ(t.status, TaskStatus::Ok) << t.message;
    EXPECT_TRUE(std::isfinite(t.m.real("E")));
    EXPECT_TRUE(std::isfinite(t.m.real("nu")));
    EXPECT_GE(t.m.real("pressure"), 0.002);
    EXPECT_EQ(t.biaxial.size(), 3u);
    EXPECT_EQ(t.m.integer("pressure_bracketed"), 1);
    EXPECT_TRUE(t.curve.empty());
    EXPECT_TRUE(std::isnan(t.m.real("phi_c_fit")));
  }
}

TEST(SweepRun, InterruptedAndResumedEqualsUninterrupted) {
  TempDir d("sweep_resume");
  const SweepSpec sp = parse_sweep(curve_sweep(), "a.toml");
  SweepOptions whole, part;
  whole.quiet = part.quiet = true;
  whole.out = (d.path() / "whole.h5").string();
  part.out = (d.path() / "part.h5").string();
  part.workers = 2;
  run_sweep(sp, whole);
  part.stop_after = 3;
  const SweepResult cut = run_sweep(sp, part);
  EXPECT_EQ(cut.done(), 3u);
  const SweepResult on_disk = read_sweep_h5(part.out);
  EXPECT_EQ(on_disk.done(), 3u);  // exactly the recorded tasks, the one in flight lost
  part.stop_after = 0;
  part.workers = 1;
  const SweepResult rest = run_sweep(sp, part);
  EXPECT_EQ(rest.done(), 8u);
  for (std::size_t t = 0; t < 8; ++t)
    if (on_disk.tasks[t].status != TaskStatus::Pending) {  // kept, not rerun
      EXPECT_EQ(rest.tasks[t].wall_seconds, on_disk.tasks[t].wall_seconds);
    }
  expect_same_datasets(whole.out, part.out);
  // the command line: 4 when stopped, 0 when resumed to the end
  const std::string sweep = d.file("c.toml", curve_sweep());
  auto r = test::run_bin(d, "sweep c.toml --out c.h5 --stop-after 2");
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.out.find("2 of 8 tasks done"), std::string::npos) << r.out;
  r = test::run_bin(d, "sweep c.toml --out c.h5");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("8/8 tasks"), std::string::npos) << r.err;
  // the results on stdout: one row per grid point (mu, rate) with its tasks and phi_c
  {
    const auto head = r.out.find("results by grid point");
    ASSERT_NE(head, std::string::npos) << r.out;
    std::istringstream lines(r.out.substr(head));
    std::string line;
    std::getline(lines, line);
    std::getline(lines, line);  // the column names
    EXPECT_NE(line.find("contact.mu"), std::string::npos) << line;
    EXPECT_NE(line.find("protocol.strain_rate"), std::string::npos) << line;
    EXPECT_NE(line.find("phi_c_fit"), std::string::npos) << line;
    const char* points[] = {"0.0 ", "0.0 ", "0.4 ", "0.4 "};
    for (const char* mu : points) {
      std::getline(lines, line);
      EXPECT_EQ(line.rfind(std::string("  ") + mu, 0), 0u) << line;
      EXPECT_NE(line.find("2/2"), std::string::npos) << line;
      EXPECT_NE(line.find("+-"), std::string::npos) << "two samples give a spread: " << line;
    }
  }
  EXPECT_NE(r.err.find("particle-steps/s"), std::string::npos) << r.err;
  expect_same_datasets(whole.out, (d.path() / "c.h5").string());
}

// A real kill: SIGKILL while tasks run, then the same command again.
TEST(SweepRun, KilledAndResumedEqualsUninterrupted) {
  TempDir d("sweep_kill");
  // 16 tasks of 150 disks: long enough to be killed midway
  const std::string text = "[sweep]\nscene = \"" + kCurveScene +
                           "\"\nsamples = 4\n[set]\n\"particles.count\" = 150\n"
                           "\"protocol.max_relax_steps\" = 1500\n\"protocol.phi_targets\" = [0.74, 0.78, 0.82]\n"
                           "[grid]\ncontact.mu = [0.0, 0.4]\n\"protocol.strain_rate\" = [1e-2, 5e-3]\n";
  d.file("k.toml", text);
  const std::string out = (d.path() / "k.h5").string();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (chdir(d.path().c_str()) != 0) _exit(127);
    execl(JAMDEM_BIN, JAMDEM_BIN, "sweep", "k.toml", "--out", "k.h5", "--quiet", "--workers", "2", (char*)nullptr);
    _exit(127);
  }
  std::size_t done_at_kill = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!std::filesystem::exists(out)) continue;
    done_at_kill = read_sweep_h5(out).done();
    if (done_at_kill >= 2) break;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  const SweepResult killed = read_sweep_h5(out);  // whole, whatever the moment of the kill
  EXPECT_GE(killed.done(), done_at_kill);
  if (killed.done() == killed.tasks.size()) GTEST_SKIP() << "the sweep finished before the kill";
  EXPECT_TRUE(WIFSIGNALED(status));
  auto r = test::run_bin(d, "sweep k.toml --out k.h5 --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out + ".tmp"));
  auto w = test::run_bin(d, "sweep k.toml --out whole.h5 --quiet --workers 1");
  ASSERT_EQ(w.rc, 0) << w.err;
  expect_same_datasets(out, (d.path() / "whole.h5").string());
}

TEST(SweepRun, RefusesToResumeAnotherSweepOrAForeignFile) {
  TempDir d("sweep_refuse");
  SweepOptions opt;
  opt.quiet = true;
  opt.out = (d.path() / "a.h5").string();
  run_sweep(parse_sweep(curve_sweep("[1e-2, 5e-3]"), "a.toml"), opt);
  const auto before = h5_dataset_contents(opt.out);
  try {
    run_sweep(parse_sweep(curve_sweep("[1e-2, 4e-3]"), "b.toml"), opt);
    ADD_FAILURE() << "a different sweep was resumed";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("holds a different sweep"), std::string::npos) << m;
    EXPECT_NE(m.find("\"protocol.strain_rate\" = [0.01, 0.004]"), std::string::npos) << m;
    EXPECT_NE(m.find("line 12"), std::string::npos) << m;
  }
  EXPECT_TRUE(before == h5_dataset_contents(opt.out));  // untouched
  {                                                     // a second sweep on a file being written
    const sweep_detail::OutLock held(opt.out);
    try {
      run_sweep(parse_sweep(curve_sweep("[1e-2, 5e-3]"), "a.toml"), opt);
      ADD_FAILURE() << "two sweeps wrote one file";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("being written by another jamdem sweep"), std::string::npos) << e.what();
    }
  }
  // not a sweep file: a text file and a `jamdem run` output are left alone
  d.file("c.toml", curve_sweep());
  d.file("junk.h5", "not hdf5\n");
  auto r = test::run_bin(d, "sweep c.toml --out junk.h5");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not a jamdem sweep result"), std::string::npos) << r.err;
  EXPECT_EQ(test::slurp(d.path() / "junk.h5"), "not hdf5\n");
  r = test::run_bin(d, "run '" JAMDEM_SOURCE_DIR "/driver/scenes/head_on.toml' --out run.h5 --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  r = test::run_bin(d, "sweep c.toml --out run.h5");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not a jamdem sweep result"), std::string::npos) << r.err;
  r = test::run_bin(d, "sweep missing.toml");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("missing.toml: cannot read the sweep file"), std::string::npos) << r.err;
}

TEST(SweepRun, AFailedTaskIsRecordedAndNotRetried) {
  TempDir d("sweep_fail");
  // phi_max = 0.6: the compaction passes it before the target pressure and gives up
  d.file("f.toml",
         "[sweep]\nscene = \"default\"\n[set]\n\"particles.count\" = 60\n"
         "\"protocol.max_relax_steps\" = 300\n\"protocol.pressure_target\" = 0.002\n"
         "\"biaxial.enabled\" = false\n[grid]\n\"protocol.phi_max\" = [0.6, 0.9]\n");
  auto r = test::run_bin(d, "sweep f.toml --out f.h5");
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.out.find("task 0 failed: compaction passed protocol.phi_max"), std::string::npos) << r.out;
  const SweepResult a = read_sweep_h5((d.path() / "f.h5").string());
  EXPECT_EQ(a.tasks[0].status, TaskStatus::Failed);
  EXPECT_EQ(a.tasks[1].status, TaskStatus::Ok);
  r = test::run_bin(d, "sweep f.toml --out f.h5");
  EXPECT_EQ(r.rc, 3);
  const SweepResult b = read_sweep_h5((d.path() / "f.h5").string());
  EXPECT_EQ(b.tasks[0].wall_seconds, a.tasks[0].wall_seconds);  // not run again
}

TEST(SweepRun, TaskResultsSurviveTheirByteForm) {
  SweepOptions opt;
  opt.quiet = true;
  const SweepResult p = run_sweep(parse_sweep(pressure_sweep(), "p.toml"), opt);
  const SweepResult c = run_sweep(parse_sweep(curve_sweep(), "c.toml"), opt);
  for (const TaskResult* t : {&p.tasks[1], &c.tasks[5]}) {
    const std::string bytes = serialize_task(5, *t);
    TaskResult back;
    EXPECT_EQ(deserialize_task(bytes, back), 5u);
    EXPECT_EQ(serialize_task(5, back), bytes);
    EXPECT_EQ(back.state_hash, t->state_hash);
    EXPECT_EQ(back.biaxial.size(), t->biaxial.size());
    EXPECT_EQ(back.curve.size(), t->curve.size());
    EXPECT_THROW(deserialize_task(bytes.substr(0, bytes.size() - 3), back), std::runtime_error);
  }
}

TEST(SweepRun, Python3H5pyReadsTheFile) {
  if (!test::python_imports("h5py")) GTEST_SKIP() << "/usr/bin/python3 without h5py (.ci/setup installs python3-h5py)";
  TempDir d("sweep_py");
  SweepOptions opt;
  opt.quiet = true;
  opt.out = (d.path() / "c.h5").string();
  const SweepResult r = run_sweep(parse_sweep(curve_sweep(), "c.toml"), opt);
  d.file("read.py",
         "import h5py, numpy as np\n"
         "f = h5py.File('c.h5')\n"
         "s = f['summary']\n"
         "ok = s['status'].asstr()[:] == 'ok'\n"
         "mu = s['contact.mu'][:]\n"
         "print('ok', int(ok.sum()), 'status', f.attrs['status'])\n"
         "print('mu04', int((mu == 0.4).sum()))\n"
         "print('hash7', s['state_hash'].asstr()[7])\n"
         "c = f['tasks/000003/curve']\n"
         "print('phi3 %.17g' % c['phi'][2])\n"
         "print('cpu', bool(np.isfinite(f['timing/cpu_seconds'][:]).all()))\n"
         "bare = []\n"
         "f.visititems(lambda n, o: bare.append(n) if isinstance(o, h5py.Dataset) and not "
         "('unit' in o.attrs and 'description' in o.attrs) else None)\n"
         "print('undescribed', len(bare), bare[:5])\n");
  const std::string py = (d.path() / "py.txt").string();
  ASSERT_TRUE(run_child({"/usr/bin/python3", "read.py"}, {d.path().string(), py, py}).ok()) << test::slurp(py);
  const std::string out = test::slurp(d.path() / "py.txt");
  EXPECT_NE(out.find("ok 8 status complete"), std::string::npos) << out;
  EXPECT_NE(out.find("mu04 4"), std::string::npos) << out;
  EXPECT_NE(out.find("hash7 " + r.tasks[7].state_hash), std::string::npos) << out;
  char phi[64];
  std::snprintf(phi, sizeof phi, "phi3 %.17g", r.tasks[3].curve[2].m.real("phi"));
  EXPECT_NE(out.find(phi), std::string::npos) << out;
  EXPECT_NE(out.find("cpu True"), std::string::npos) << out;
  EXPECT_NE(out.find("undescribed 0 []"), std::string::npos) << "every dataset has a unit and a description: " << out;
}

// ---- resume within a task (docs/sweep.md, "Resume within a task") ----

// Two tasks of 60 disks with three p(phi) forks (about 7400 steps each), and two plain
// runs of 100 disks (3000 steps): several checkpoints each at kCkSteps.
constexpr std::uint64_t kCkSteps = 700;
std::string ck_curve_sweep() {
  return "[sweep]\nscene = \"" + kCurveScene +
         "\"\n[set]\n\"particles.count\" = 60\n\"protocol.max_relax_steps\" = 500\n"
         "\"protocol.phi_targets\" = [0.74, 0.78, 0.82]\n[grid]\ncontact.mu = [0.0, 0.4]\n";
}
std::string ck_run_sweep() {
  return "[sweep]\nscene = \"" JAMDEM_SOURCE_DIR
         "/driver/scenes/gas.toml\"\n[set]\n\"particles.count\" = 100\n"
         "\"run.steps\" = 3000\n\"run.dt\" = 0.01\n[grid]\ncontact.mu = [0.4, 0.2]\n";
}

// The task that has a checkpoint in the folder (exactly one, with its .prev).
std::size_t checkpointed_task(const std::string& out, std::size_t tasks) {
  TaskCheckpoints ck;
  ck.dir = task_checkpoint_dir(out);
  std::size_t found = tasks;
  for (std::size_t t = 0; t < tasks; ++t)
    if (std::filesystem::exists(ck.path(t))) {
      EXPECT_EQ(found, tasks) << "more than one task has a checkpoint";
      EXPECT_TRUE(std::filesystem::exists(ck.path(t) + ".prev")) << "fewer than two checkpoints of task " << t;
      found = t;
    }
  return found;
}

// Options of two sweeps in d, one task at a time: whole.h5 without checkpoints, part.h5
// with one every kCkSteps.
void ck_options(const TempDir& d, SweepOptions& whole, SweepOptions& part) {
  whole.out = (d.path() / "whole.h5").string();
  part.out = (d.path() / "part.h5").string();
  whole.quiet = part.quiet = true;
  whole.workers = part.workers = 1;
  whole.checkpoint_every_seconds = part.checkpoint_every_seconds = 0;
  part.checkpoint_every_steps = kCkSteps;
}

// Runs spec uninterrupted into whole, and halted after 3 checkpoints of its first task into
// part (ck_options); returns the halted task.
std::size_t halt_one_task(const SweepSpec& sp, SweepOptions& whole, SweepOptions& part) {
  run_sweep(sp, whole);
  EXPECT_FALSE(std::filesystem::exists(task_checkpoint_dir(whole.out)));
  SweepResult cut;
  {
    test::StopAfterCheckpoints stop(3);
    cut = run_sweep(sp, part);
  }
  EXPECT_EQ(cut.done(), 0u);  // the halted task is lost, the sweep stopped with it
  EXPECT_EQ(read_sweep_h5(part.out).done(), 0u);
  return checkpointed_task(part.out, sp.tasks());
}

TEST(SweepCheckpoint, AHaltedTaskResumesFromItsCheckpointToTheUninterruptedResult) {
  TempDir d("sweep_ck_halt");
  for (const std::string& text : {ck_curve_sweep(), ck_run_sweep()}) {
    const SweepSpec sp = parse_sweep(text, "a.toml");
    SweepOptions whole, part;
    ck_options(d, whole, part);
    std::filesystem::remove(whole.out);
    std::filesystem::remove(part.out);
    const std::size_t halted = halt_one_task(sp, whole, part);
    ASSERT_LT(halted, 2u);
    const SweepResult rest = run_sweep(sp, part);
    ASSERT_EQ(rest.done(), 2u);
    expect_same_datasets(whole.out, part.out, 30);  // plain runs: no /tasks groups
    const SweepResult back = read_sweep_h5(part.out), ref = read_sweep_h5(whole.out);
    for (std::size_t t = 0; t < 2; ++t) {
      EXPECT_EQ(back.tasks[t].state_hash, ref.tasks[t].state_hash);
      EXPECT_EQ(ref.tasks[t].resumes, 0);
      EXPECT_EQ(ref.tasks[t].checkpoints, 0);
      EXPECT_EQ(ref.tasks[t].resumed_from, -1);
    }
    // the halted task went on from its third checkpoint, a multiple of the pace; the other ran once
    const TaskResult& h = back.tasks[halted];
    EXPECT_EQ(h.resumes, 1);
    EXPECT_GT(h.resumed_from, 0);
    EXPECT_EQ(h.resumed_from % static_cast<std::int64_t>(kCkSteps), 0);
    EXPECT_LT(h.resumed_from, h.m.integer("steps_total"));
    EXPECT_GT(h.checkpoints, 3);  // the halted run's three and the resumed run's
    const TaskResult& o = back.tasks[1 - halted];
    EXPECT_EQ(o.resumes, 0);
    EXPECT_EQ(o.resumed_from, -1);
    EXPECT_GE(o.checkpoints, 4);
    EXPECT_FALSE(std::filesystem::exists(task_checkpoint_dir(part.out)));  // removed with the results in
  }
}

// A real SIGKILL of `jamdem sweep` after a task wrote two checkpoints, then the same command.
TEST(SweepCheckpoint, AKilledTaskResumesFromItsCheckpointToTheUninterruptedResult) {
  TempDir d("sweep_ck_kill");
  // one task of 800 disks compacted slowly: about 1 s, 12 checkpoints at 5000 steps
  d.file("k.toml", "[sweep]\nscene = \"" + kCurveScene +
                       "\"\n[set]\n\"particles.count\" = 800\n"
                       "\"protocol.max_relax_steps\" = 3000\n\"protocol.phi_targets\" = [0.74, 0.78, 0.82]\n"
                       "\"protocol.strain_rate\" = 1e-4\n[grid]\ncontact.mu = [0.4]\n");
  const std::string out = (d.path() / "k.h5").string();
  const std::string ckpt = task_checkpoint_dir(out) + "/000000.h5";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (chdir(d.path().c_str()) != 0) _exit(127);
    execl(JAMDEM_BIN, JAMDEM_BIN, "sweep", "k.toml", "--out", "k.h5", "--quiet", "--checkpoint-every-steps", "5000",
          (char*)nullptr);
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (!std::filesystem::exists(ckpt + ".prev") && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the sweep ended before the kill";
  ASSERT_TRUE(std::filesystem::exists(ckpt) || std::filesystem::exists(ckpt + ".prev"));
  EXPECT_FALSE(std::filesystem::exists(out) && read_sweep_h5(out).done() > 0);  // killed mid-task
  auto r = test::run_bin(d, "sweep k.toml --out k.h5 --checkpoint-every-steps 5000");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("task 0: resumes from its checkpoint " + ckpt), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(task_checkpoint_dir(out)));
  auto w = test::run_bin(d, "sweep k.toml --out whole.h5 --quiet --checkpoint-every-seconds 0");
  ASSERT_EQ(w.rc, 0) << w.err;
  expect_same_datasets(out, (d.path() / "whole.h5").string());
  const SweepResult res = read_sweep_h5(out);
  EXPECT_EQ(res.tasks[0].resumes, 1);
  EXPECT_GT(res.tasks[0].resumed_from, 0);
  EXPECT_EQ(res.tasks[0].resumed_from % 5000, 0);
  EXPECT_EQ(read_sweep_h5((d.path() / "whole.h5").string()).tasks[0].resumes, 0);
  // --help tells of it
  r = test::run_bin(d, "sweep --help");
  EXPECT_NE(r.out.find("--checkpoint-every-seconds"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--checkpoint-every-steps"), std::string::npos) << r.out;
}

// A checkpoint that is corrupted, another task's or another sweep's is not used: .prev, or
// the task starts over, with a message; the result is the uninterrupted one every time.
TEST(SweepCheckpoint, ARefusedCheckpointFallsBackToPrevOrTheTaskStartsOver) {
  TempDir d("sweep_ck_bad");
  const SweepSpec sp = parse_sweep(ck_curve_sweep(), "a.toml");
  SweepOptions whole, part;
  ck_options(d, whole, part);
  const std::size_t halted = halt_one_task(sp, whole, part);
  ASSERT_LT(halted, 2u);
  const std::string dir = task_checkpoint_dir(part.out);
  TaskCheckpoints ck;
  ck.dir = dir;
  const std::string file = ck.path(halted), prev = file + ".prev";
  Bag file_bag = read_checkpoint_file(file), prev_bag = read_checkpoint_file(prev);
  const std::uint64_t file_at = checkpoint_header(file_bag).counter, prev_at = checkpoint_header(prev_bag).counter;
  ASSERT_LT(prev_at, file_at);
  const std::filesystem::path saved = d.path() / "saved";
  std::filesystem::copy(dir, saved);
  // Garbage in the middle of the raw data of the largest dataset (the checksum covers the
  // contents; bytes elsewhere, in unused space, may change nothing the reader sees).
  auto corrupt = [](const std::string& path) {
    haddr_t at = HADDR_UNDEF;
    {
      const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      ASSERT_GE(f, 0) << path;
      struct Best {
        hsize_t size = 0;
        haddr_t offset = HADDR_UNDEF;
      } best;
      H5Ovisit(
          f, H5_INDEX_NAME, H5_ITER_NATIVE,
          [](hid_t root, const char* name, const H5O_info_t* info, void* data) -> herr_t {
            if (info->type != H5O_TYPE_DATASET) return 0;
            const hid_t ds = H5Dopen2(root, name, H5P_DEFAULT);
            const hsize_t size = H5Dget_storage_size(ds);
            const haddr_t off = H5Dget_offset(ds);
            auto* b = static_cast<Best*>(data);
            if (off != HADDR_UNDEF && size > b->size) *b = {size, off + size / 2};
            H5Dclose(ds);
            return 0;
          },
          &best);
      H5Fclose(f);
      at = best.offset;
    }
    ASSERT_NE(at, HADDR_UNDEF) << path;
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(at));
    f.write("garbage!", 8);
  };
  struct Case {
    std::string name;
    std::function<void()> spoil;
    std::string message;
    std::int64_t resumed_from;  // of the halted task, -1 started over
  };
  const std::vector<Case> cases = {
      {"corrupted", [&] { corrupt(file); }, "falling back to the previous checkpoint " + prev,
       static_cast<std::int64_t>(prev_at)},
      {"both corrupted",
       [&] {
         corrupt(file);
         corrupt(prev);
       },
       "the task starts over", -1},
      {"another task's",
       [&] {
         std::filesystem::rename(file, ck.path(1 - halted));
         std::filesystem::rename(prev, ck.path(1 - halted) + ".prev");
       },
       "belongs to task " + std::to_string(halted), -1},
      {"another sweep's",
       [&] {
         Bag b = read_checkpoint_file(file);
         Bag::Entry& id = b.entries.at("sweep_task/identity");
         id.bytes.assign(16, '0');
         write_checkpoint_file(file, b, file_at);  // whole, with its checksum
       },
       "belongs to another sweep (identity 0000000000000000", -1},
  };
  for (const Case& c : cases) {
    std::filesystem::remove_all(dir);
    std::filesystem::copy(saved, dir);
    c.spoil();
    testing::internal::CaptureStderr();
    const SweepResult res = run_sweep(sp, part);
    const std::string err = testing::internal::GetCapturedStderr();
    ASSERT_EQ(res.done(), 2u) << c.name;
    EXPECT_NE(err.find(c.message), std::string::npos) << c.name << ":\n" << err;
    EXPECT_EQ(res.tasks[halted].resumed_from, c.resumed_from) << c.name;
    EXPECT_EQ(res.tasks[halted].resumes, c.resumed_from >= 0 ? 1 : 0) << c.name;
    EXPECT_EQ(res.tasks[1 - halted].resumes, 0) << c.name;
    expect_same_datasets(whole.out, part.out);
    EXPECT_FALSE(std::filesystem::exists(dir)) << c.name;
    std::filesystem::remove(part.out);  // the next case resumes the halted sweep again
  }
}

// A checkpoint that cannot be written (here its FILE.tmp is a folder that cannot be
// removed) does not fail the task: it goes on without, to the same result.
TEST(SweepCheckpoint, ACheckpointThatCannotBeWrittenDoesNotFailTheTask) {
  TempDir d("sweep_ck_nowrite");
  const SweepSpec sp = parse_sweep(ck_curve_sweep(), "a.toml");
  SweepOptions whole, part;
  ck_options(d, whole, part);
  run_sweep(sp, whole);
  TaskCheckpoints ck;
  ck.dir = task_checkpoint_dir(part.out);
  std::filesystem::create_directories(ck.path(1) + ".tmp/blocked");
  testing::internal::CaptureStderr();
  const SweepResult res = run_sweep(sp, part);
  const std::string err = testing::internal::GetCapturedStderr();
  ASSERT_EQ(res.done(), 2u);
  EXPECT_EQ(res.failed(), 0u);
  EXPECT_NE(err.find("task 1: checkpoint not written"), std::string::npos) << err;
  EXPECT_NE(err.find("the task goes on without writing checkpoints"), std::string::npos) << err;
  EXPECT_EQ(res.tasks[1].checkpoints, 0);
  EXPECT_GT(res.tasks[0].checkpoints, 3);
  expect_same_datasets(whole.out, part.out);
}

#ifdef JAMDEM_HAVE_MPI
// `jamdem sweep ARGS` under mpirun with np ranks in d; the exit status.
int mpi_sweep(const TempDir& d, int np, const std::string& args) {
  std::vector<std::string> argv{
      JAMDEM_MPIEXEC, "--allow-run-as-root", "--oversubscribe", "-np", std::to_string(np), JAMDEM_BIN, "sweep"};
  for (auto& w : test::shell_words(args)) argv.push_back(w);
  const std::string log = (d.path() / "mpi.txt").string();
  const ChildResult c = run_child(argv, {d.path().string(), log, log});
  return c.started && c.signal == 0 ? c.exit_code : -1;
}
#endif

// ctest runs this with mpirun when the build found MPI: 1 and 2 ranks against the threads.
TEST(SweepMpi, OneAndTwoRanksGiveTheThreadPoolsDatasets) {
#ifndef JAMDEM_HAVE_MPI
  GTEST_SKIP() << "built without MPI (Debian libopenmpi-dev and openmpi-bin, then reconfigure)";
#else
  TempDir d("sweep_mpi");
  d.file("p.toml", pressure_sweep());
  auto r = test::run_bin(d, "sweep p.toml --out threads.h5 --quiet --workers 2");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const int np : {1, 2}) {
    const std::string out = "ranks" + std::to_string(np) + ".h5";
    ASSERT_EQ(mpi_sweep(d, np, "p.toml --out " + out), 0) << test::slurp(d.path() / "mpi.txt");
    const std::string log = test::slurp(d.path() / "mpi.txt");
    EXPECT_NE(log.find("8 of 8 tasks done (8 ok, 0 failed)"), std::string::npos) << log;
    expect_same_datasets((d.path() / "threads.h5").string(), (d.path() / out).string());
    const SweepResult res = read_sweep_h5((d.path() / out).string());
    std::set<std::string> workers;
    for (const auto& t : res.tasks) workers.insert(t.worker);
    if (np == 2) {
      EXPECT_TRUE(workers.count("rank 1")) << "rank 1 ran no task";
    } else {
      EXPECT_EQ(workers, std::set<std::string>{"rank 0 thread 0"});
    }
  }
  // interrupted under MPI, resumed by the thread pool: the same file again
  EXPECT_EQ(mpi_sweep(d, 2, "p.toml --out mixed.h5 --stop-after 3"), 4) << test::slurp(d.path() / "mpi.txt");
  EXPECT_EQ(read_sweep_h5((d.path() / "mixed.h5").string()).done(), 3u);
  r = test::run_bin(d, "sweep p.toml --out mixed.h5 --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  expect_same_datasets((d.path() / "threads.h5").string(), (d.path() / "mixed.h5").string());
#endif
}

// The processes below pid (children, their children, ...).
void descendants(pid_t pid, std::vector<pid_t>& out) {
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos || close + 2 >= line.size()) continue;
    std::istringstream rest(line.substr(close + 2));
    char state;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid != pid) continue;
    const auto child = static_cast<pid_t>(std::stol(name));
    out.push_back(child);
    descendants(child, out);
  }
}

// SIGKILL to pid and every process below it, found before any is killed (mpiexec puts its
// ranks in process groups of their own, so a kill of its group would leave them running).
void kill_tree(pid_t pid) {
  std::vector<pid_t> below;
  descendants(pid, below);
  kill(pid, SIGKILL);
  for (const pid_t c : below) kill(c, SIGKILL);
}

// Under MPI a task killed on rank 1 (SIGKILL of the whole job once the task has written two
// checkpoints) leaves its checkpoint in rank 0's folder, and the resumed sweep continues it
// there (docs/sweep.md, MPI).
TEST(SweepMpi, ATaskKilledOnARankResumesFromItsCheckpoint) {
#ifndef JAMDEM_HAVE_MPI
  GTEST_SKIP() << "built without MPI (Debian libopenmpi-dev and openmpi-bin, then reconfigure)";
#else
  TempDir d("sweep_mpi_ck");
  d.file("c.toml", ck_curve_sweep());
  auto r = test::run_bin(d, "sweep c.toml --out threads.h5 --quiet --checkpoint-every-seconds 0");
  ASSERT_EQ(r.rc, 0) << r.err;
  // --workers 0: rank 0 only hands out tasks, rank 1 runs them
  const std::string args = "c.toml --out m.h5 --workers 0 --checkpoint-every-steps " + std::to_string(kCkSteps);
  const std::string out = (d.path() / "m.h5").string();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (chdir(d.path().c_str()) != 0) _exit(127);
    std::vector<std::string> words{JAMDEM_MPIEXEC, "--allow-run-as-root", "--oversubscribe", "-np", "2", JAMDEM_BIN,
                                   "sweep"};
    for (auto& w : test::shell_words(args)) words.push_back(w);
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    const int log = open("mpi.txt", O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(log, 1);
    dup2(log, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  TaskCheckpoints ck;
  ck.dir = task_checkpoint_dir(out);
  auto two_checkpoints = [&] {
    return std::filesystem::exists(ck.path(0) + ".prev") || std::filesystem::exists(ck.path(1) + ".prev");
  };
  const auto t0 = std::chrono::steady_clock::now();
  while (!two_checkpoints() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill_tree(pid);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the sweep ended before the kill: " << test::slurp(d.path() / "mpi.txt");
  const std::size_t halted = checkpointed_task(out, 2);
  ASSERT_LT(halted, 2u);
  const int rc = mpi_sweep(d, 2, args);
  const std::string log = test::slurp(d.path() / "mpi.txt");
  ASSERT_EQ(rc, 0) << log;
  EXPECT_NE(log.find("task " + std::to_string(halted) + ": resumes from its checkpoint"), std::string::npos) << log;
  expect_same_datasets((d.path() / "threads.h5").string(), out);
  const SweepResult res = read_sweep_h5(out);
  EXPECT_EQ(res.tasks[halted].resumes, 1);
  EXPECT_EQ(res.tasks[halted].worker, "rank 1");
  EXPECT_EQ(res.tasks[1 - halted].resumes, 0);
  EXPECT_FALSE(std::filesystem::exists(task_checkpoint_dir(out)));
#endif
}

}  // namespace
}  // namespace jamdem
