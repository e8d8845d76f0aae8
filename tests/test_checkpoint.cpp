// Checkpoint, restart and crash safety (docs/checkpoint.md): a resumed run ends with the
// bits of the uninterrupted one on every backend and protocol; corrupted, truncated,
// foreign-version files are refused and the previous checkpoint is used; a full disk
// leaves the last checkpoint intact; a changed scene is refused unless the change is safe.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/mount.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "bin_util.hpp"
#include "stop_util.hpp"
#include "driver/base/sealed_file.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/cli/run.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"

using namespace jamdem;
namespace fs = std::filesystem;

namespace {

// 400 frictional disks, dense enough for contacts with the walls and each other.
const char* kGas = R"(
[particles]
count = 400
phi = 0.5
seed = 3
speed = 1.0
[contact]
mu = 0.4
[run]
steps = 2000
output_every = 100
)";

// A small compaction (protocol.kind and its stop come as overrides).
const char* kCompact = R"(
[particles]
count = 150
seed = 5
[protocol]
kind = "compact"
strain_rate = 2e-2
max_relax_steps = 1500
min_relax_steps = 50
)";

// The summary without what may differ between equal runs: timings and the backend name
// (every backend gives the same bits).
std::string without_timing(std::string json) {
  static const std::regex t("\"(wall_seconds|particle_steps_per_second|backend)\":[^,}]*,?");
  return std::regex_replace(json, t, "");
}

RunOptions options(const std::string& scene, const std::vector<std::string>& sets,
                   const std::string& backend = "scalar", int threads = 1) {
  RunOptions o;
  o.scene_path = scene;
  o.overrides = sets;
  o.backend = backend;
  o.threads = threads;
  o.quiet = true;
  o.parallel_min = 0;  // small systems through the threaded code too
  return o;
}

// Runs with checkpoints every `every` steps, stopping after each checkpoint (as if
// killed; test::StopAfterCheckpoints) and resuming, until the run finishes. Returns the
// final outcome and how many times it stopped; `inspect` sees the checkpoint after each
// stop. The checkpoint of a run's end stops nothing (no step follows it).
template <class F>
RunOutcome run_interrupted(RunOptions o, const std::string& cp, std::uint64_t every, int* stops, F inspect,
                           const std::vector<std::string>& backends = {}) {
  o.checkpoint.path = cp;
  o.checkpoint.every_steps = every;
  auto run = [](const RunOptions& opt) {
    test::StopAfterCheckpoints stop(1);
    return run_scene(opt);
  };
  RunOutcome r = run(o);
  *stops = 0;
  while (r.status == 130 && *stops < 10000) {
    ++*stops;
    inspect(cp);
    RunOptions again = o;
    again.scene_path.clear();
    again.overrides.clear();
    again.resume = cp;
    again.checkpoint.path.clear();  // go on at the checkpoint's file and pace
    again.checkpoint.every_steps = 0;
    if (!backends.empty()) again.backend = backends[*stops % backends.size()];
    r = run(again);
  }
  return r;
}

std::uint64_t bag_u64(Bag& bag, const std::string& path) {
  auto it = bag.entries.find(path);
  if (it == bag.entries.end() || it->second.bytes.size() < 8) return ~std::uint64_t{0};
  std::uint64_t v;
  std::memcpy(&v, it->second.bytes.data(), 8);
  return v;
}

// ---- the state itself ----

// Everything that goes into a checkpoint comes back with the same bits: the bag of the
// restored system equals the bag of the original, and both go on to the same hash.
TEST(Checkpoint, SystemRoundTripIsBitwiseAndContinuesIdentically) {
  for (const char* mu : {"0.4", "0.0"}) {
    const Scene sc = parse_scene(kGas, "gas.toml", {std::string("contact.mu=") + mu});
    System a;
    build_system(sc, a);
    auto b = make_backend("scalar", 1);
    for (int k = 0; k < 700; ++k) b->step(a);
    Bag bag;
    Archive save(bag, false);
    io(save, a);
    System r;
    Archive load(bag, true);
    io(load, r);
    Bag again;
    Archive save2(again, false);
    io(save2, r);
    EXPECT_EQ(bag.checksum(), again.checksum()) << "mu " << mu;
    EXPECT_EQ(state_hash(a), state_hash(r));
    EXPECT_EQ(r.history.capacity(), a.history.capacity());
    EXPECT_EQ(r.history.size(), a.history.size());
    EXPECT_EQ(r.nl.i, a.nl.i);
    EXPECT_EQ(r.variant.name(), a.variant.name());
    for (int k = 0; k < 700; ++k) {
      b->step(a);
      b->step(r);
    }
    EXPECT_EQ(state_hash(a), state_hash(r)) << "mu " << mu;
    EXPECT_EQ(a.nl.builds, r.nl.builds);
    if (std::string(mu) == "0.4") {
      EXPECT_GT(a.history.size(), 0u);  // there was history to carry
    }
  }
}

// ---- resume == uninterrupted, every backend ----

struct BackendCase {
  std::string backend;
  int threads;
};
std::vector<BackendCase> backend_cases() {
  std::vector<BackendCase> v;
  for (const auto& b : list_backends()) {
    if (!b.runs) continue;
    v.push_back({b.name, 1});
    if (b.name == "omp" || b.name == "omp-simd") v.push_back({b.name, 2});
    if (b.name == "simd" && b.note.find("AVX-512") != std::string::npos) v.push_back({"simd:avx2", 1});
  }
  return v;
}
void PrintTo(const BackendCase& c, std::ostream* os) { *os << c.backend << " x" << c.threads; }
class CheckpointBackends : public testing::TestWithParam<BackendCase> {};

TEST_P(CheckpointBackends, ResumedRunsEndWithTheUninterruptedHash) {
  const BackendCase& c = GetParam();
  test::TempDir d("cp_backend");
  const std::string scene = d.file("gas.toml", kGas);
  // frictional Adams, Verlet, the frictionless variant (no u^t, no spin integration) and
  // the leanest one (also undamped and monodisperse): the variant is carried, not re-chosen
  const std::vector<std::string> lean{
      "contact.mu=0",        "contact.eta_n=0",  "particles.diameters=[1.0]", "particles.fractions=[1.0]",
      "particles.speed=0.1", "run.adams_order=2"};
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{}, {"run.integrator=\"verlet\""}, {"contact.mu=0"}, lean}) {
    const RunOptions o = options(scene, sets, c.backend, c.threads);
    const RunOutcome full = run_scene(o);
    ASSERT_EQ(full.status, 0);
    int stops = 0;
    const RunOutcome res = run_interrupted(o, (d.path() / "c.h5").string(), 450, &stops, [](const std::string&) {});
    ASSERT_EQ(res.status, 0);
    EXPECT_EQ(stops, 4);  // 450, 900, 1350, 1800 (the end, 2000, is checkpointed too)
    if (sets == lean) {
      EXPECT_NE(full.summary_json.find("\"kernel\":\"frictionless-norotation-undamped-monodisperse\""),
                std::string::npos)
          << full.summary_json;
    }
    EXPECT_EQ(res.state_hash, full.state_hash) << c.backend << " " << (sets.empty() ? "" : sets[0]);
    EXPECT_EQ(without_timing(res.summary_json), without_timing(full.summary_json));
  }
}
INSTANTIATE_TEST_SUITE_P(AllBackends, CheckpointBackends, testing::ValuesIn(backend_cases()), [](const auto& info) {
  std::string n = info.param.backend + "_" + std::to_string(info.param.threads);
  for (auto& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
});

// A checkpoint written by one backend resumes on another (they give the same bits).
TEST(Checkpoint, ResumesOnAnotherBackend) {
  test::TempDir d("cp_cross");
  const std::string scene = d.file("gas.toml", kGas);
  const RunOptions o = options(scene, {});
  const RunOutcome full = run_scene(o);
  std::vector<std::string> others;
  for (const auto& b : list_backends())
    if (b.runs) others.push_back(b.name);
  int stops = 0;
  const RunOutcome res = run_interrupted(
      o, (d.path() / "c.h5").string(), 500, &stops, [](const std::string&) {}, others);
  ASSERT_EQ(res.status, 0);
  EXPECT_EQ(stops, 3);  // 500, 1000, 1500 (and 2000, the end, which stops nothing)
  EXPECT_EQ(res.state_hash, full.state_hash);
}

// The end of a run is checkpointed: it continues with more steps to the hash of the
// longer run.
TEST(Checkpoint, FinishedRunContinuesWithMoreSteps) {
  test::TempDir d("cp_more");
  const std::string scene = d.file("gas.toml", kGas);
  const RunOutcome longer = run_scene(options(scene, {"run.steps=2600"}));
  RunOptions first = options(scene, {"run.steps=1300"});
  first.checkpoint.path = (d.path() / "c.h5").string();
  first.checkpoint.every_seconds = 1e9;
  ASSERT_EQ(run_scene(first).status, 0);
  RunOptions more = options(scene, {"run.steps=2600"});
  more.resume = first.checkpoint.path;
  const RunOutcome r = run_scene(more);
  ASSERT_EQ(r.status, 0);
  EXPECT_EQ(r.state_hash, longer.state_hash);
}

// Paced by wall time the checkpoints fall at arbitrary steps; the resumed run still ends
// with the uninterrupted hash.
TEST(Checkpoint, EverySecondsPaceResumesToTheSameHash) {
  test::TempDir d("cp_seconds");
  const std::string scene = d.file("gas.toml", kGas);
  const RunOutcome full = run_scene(options(scene, {"run.steps=4000"}));
  RunOptions o = options(scene, {"run.steps=4000"});
  o.checkpoint.path = (d.path() / "c.h5").string();
  o.checkpoint.every_seconds = 0.005;
  RunOutcome first;
  {
    test::StopAfterCheckpoints stop(2);
    first = run_scene(o);
  }
  ASSERT_TRUE(first.status == 130 || first.status == 0) << first.status;
  if (first.status == 0) GTEST_SKIP() << "the run ended before two checkpoints were due";
  Bag b = read_checkpoint_file(o.checkpoint.path);
  std::printf("[every-seconds] halted at step %llu\n", static_cast<unsigned long long>(bag_u64(b, "system/step")));
  RunOptions again = options("", {});
  again.resume = o.checkpoint.path;
  const RunOutcome r = run_scene(again);
  ASSERT_EQ(r.status, 0);
  EXPECT_EQ(r.state_hash, full.state_hash);
}

TEST(Checkpoint, PaceWithoutAFileIsAnError) {
  test::TempDir d("cp_cli");
  const test::Result r = test::run_bin(d, "run --every-steps 10");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("need --checkpoint FILE"), std::string::npos) << r.err;
}

// The output files of the run (--out here) are written by the run that finishes it.
TEST(Checkpoint, ResumedRunWritesTheOutputFilesOfTheRun) {
  test::TempDir d("cp_out");
  const std::string scene = d.file("gas.toml", kGas);
  RunOptions o = options(scene, {});
  o.out = (d.path() / "run.h5").string();
  o.checkpoint.path = (d.path() / "c.h5").string();
  o.checkpoint.every_steps = 700;
  {
    test::StopAfterCheckpoints stop(1);
    ASSERT_EQ(run_scene(o).status, 130);
  }
  ASSERT_TRUE(fs::exists(o.out.value()));  // the state where it stopped, marked interrupted
  EXPECT_EQ(test::root_attr(o.out.value(), "status"), "interrupted");
  RunOptions again = options("", {});
  again.resume = o.checkpoint.path;
  const RunOutcome r = run_scene(again);
  ASSERT_EQ(r.status, 0);
  ASSERT_TRUE(fs::exists(o.out.value()));
  const hid_t f = H5Fopen(o.out.value().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t g = H5Gopen2(f, "state", H5P_DEFAULT);
  const hid_t a = H5Aopen(g, "state_hash", H5P_DEFAULT);
  const hid_t st = H5Tcopy(H5T_C_S1);
  H5Tset_size(st, H5T_VARIABLE);
  char* p = nullptr;
  H5Aread(a, st, &p);
  EXPECT_EQ(std::string(p ? p : ""), r.state_hash);
  H5free_memory(p);
  H5Tclose(st);
  H5Aclose(a);
  H5Gclose(g);
  H5Fclose(f);
}

// ---- protocols ----

struct ProtocolCase {
  std::string name;
  const char* scene;
  std::vector<std::string> sets;
  std::uint64_t every;
  std::vector<std::string> must_visit;  // kinds of checkpoint the interruptions must include
};

// Where a protocol checkpoint was taken: "fork" (a probe or p(phi) fork relaxing),
// "bisection", "biaxial", "compaction", "relax".
std::string where(Bag& bag) {
  if (bag_u64(bag, "protocol/stage") == 1) return "biaxial";
  if (bag_u64(bag, "protocol/fork_present") == 1) return bag_u64(bag, "protocol/phase") == 1 ? "bisection" : "fork";
  if (bag_u64(bag, "protocol/relax/active") == 1) return "relax";
  return "compaction";
}

void PrintTo(const ProtocolCase& c, std::ostream* os) { *os << c.name; }
class CheckpointProtocols : public testing::TestWithParam<ProtocolCase> {};

TEST_P(CheckpointProtocols, EveryInterruptionResumesToTheUninterruptedResult) {
  const ProtocolCase& c = GetParam();
  test::TempDir d("cp_protocol");
  const std::string scene = d.file("scene.toml", c.scene);
  const RunOptions o = options(scene, c.sets, "auto");
  const RunOutcome full = run_scene(o);
  ASSERT_EQ(full.status, 0);
  std::map<std::string, int> seen;
  int stops = 0;
  std::vector<std::string> backends;  // each resume on the next backend: they give the same bits
  for (const auto& b : list_backends())
    if (b.runs) backends.push_back(b.name);
  const RunOutcome res = run_interrupted(
      o, (d.path() / "c.h5").string(), c.every, &stops,
      [&](const std::string& p) {
        Bag b = read_checkpoint_file(p);
        ++seen[where(b)];
      },
      backends);
  ASSERT_EQ(res.status, 0);
  EXPECT_GE(stops, 5);
  EXPECT_EQ(res.state_hash, full.state_hash);
  EXPECT_EQ(without_timing(res.summary_json), without_timing(full.summary_json));
  std::string visited;
  for (const auto& [k, n] : seen) visited += k + ":" + std::to_string(n) + " ";
  for (const auto& k : c.must_visit) EXPECT_GT(seen[k], 0) << "no interruption in " << k << "; " << visited;
  std::printf("[%s] %d interruptions (%s), hash %s\n", c.name.c_str(), stops, visited.c_str(), full.state_hash.c_str());
}
INSTANTIATE_TEST_SUITE_P(
    Protocols, CheckpointProtocols,
    testing::Values(ProtocolCase{"compact_phi_biaxial",
                                 kCompact,
                                 {"protocol.phi_target=0.8", "biaxial.enabled=true", "biaxial.increments=2"},
                                 400,
                                 {"compaction", "relax", "biaxial"}},
                    ProtocolCase{"compact_pressure",
                                 kCompact,
                                 {"protocol.pressure_target=0.005", "protocol.probe_every=3", "protocol.keep_states=8"},
                                 700,
                                 {"compaction", "fork", "bisection"}},
                    ProtocolCase{"pressure_curve",
                                 kCompact,
                                 {"protocol.kind=\"pressure_curve\"", "protocol.phi_targets=[0.74, 0.78]",
                                  "protocol.samples=2", "contact.mu=0"},
                                 700,
                                 {"compaction", "fork"}},
                    ProtocolCase{
                        "relax", kGas, {"protocol.kind=\"relax\"", "protocol.max_relax_steps=1200"}, 150, {"relax"}}),
    [](const auto& info) { return info.param.name; });

// ---- bad files ----

// Makes c.h5 and c.h5.prev (at steps 1000 and 1500 of a 2000-step run) and the reference.
struct TwoCheckpoints {
  test::TempDir d{"cp_bad"};
  std::string scene, cp;
  RunOutcome full;
  TwoCheckpoints() {
    scene = d.file("gas.toml", kGas);
    cp = (d.path() / "c.h5").string();
    full = run_scene(options(scene, {}));
    RunOptions o = options(scene, {});
    o.checkpoint.path = cp;
    o.checkpoint.every_steps = 500;
    test::StopAfterCheckpoints stop(3);
    EXPECT_EQ(run_scene(o).status, 130);
  }
  RunOutcome resume(std::string* err) const {
    RunOptions o = options("", {});
    o.resume = cp;
    testing::internal::CaptureStderr();
    RunOutcome r = run_scene(o);
    *err = testing::internal::GetCapturedStderr();
    return r;
  }
};

std::uint64_t dataset_offset(const std::string& file, const char* name) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
  const haddr_t off = H5Dget_offset(ds);
  H5Dclose(ds);
  H5Fclose(f);
  return off;
}

void set_schema_version(const std::string& file, std::int64_t v) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t a = H5Aopen(f, "schema_version", H5P_DEFAULT);
  ASSERT_GE(a, 0) << file;
  H5Awrite(a, H5T_NATIVE_INT64, &v);
  H5Aclose(a);
  H5Fclose(f);
  seal_file(file, "checkpoint", kCheckpointSchema);  // edited in place: its bytes verify again
}

void flip_byte(const std::string& file, std::uint64_t offset) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c;
  f.read(&c, 1);
  c ^= 0x10;
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(&c, 1);
}

TEST(CheckpointFiles, CorruptedCheckpointIsRefusedAndThePreviousOneIsUsed) {
  TwoCheckpoints t;
  ASSERT_TRUE(fs::exists(t.cp + ".prev"));
  EXPECT_EQ(bag_u64(*std::make_unique<Bag>(read_checkpoint_file(t.cp)), "system/step"), 1500u);
  // one bit of one velocity
  flip_byte(t.cp, dataset_offset(t.cp, "system/p/vx") + 8 * 17 + 3);
  try {
    read_checkpoint_file(t.cp);
    ADD_FAILURE() << "the corrupted file was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos) << e.what();
  }
  std::string err;
  const RunOutcome r = t.resume(&err);
  ASSERT_EQ(r.status, 0) << err;
  EXPECT_NE(err.find("checksum mismatch"), std::string::npos) << err;
  EXPECT_NE(err.find("falling back to the previous checkpoint"), std::string::npos) << err;
  EXPECT_EQ(r.state_hash, t.full.state_hash);  // from step 1000 to the same end
}

TEST(CheckpointFiles, TruncatedCheckpointIsRefusedAndThePreviousOneIsUsed) {
  TwoCheckpoints t;
  fs::resize_file(t.cp, fs::file_size(t.cp) / 2);
  std::string err;
  const RunOutcome r = t.resume(&err);
  ASSERT_EQ(r.status, 0) << err;
  EXPECT_NE(err.find("checkpoint refused"), std::string::npos) << err;
  EXPECT_NE(err.find("truncated or corrupted"), std::string::npos) << err;
  EXPECT_EQ(r.state_hash, t.full.state_hash);
}

TEST(CheckpointFiles, BothBadIsAClearError) {
  TwoCheckpoints t;
  fs::resize_file(t.cp, 100);
  flip_byte(t.cp + ".prev", dataset_offset(t.cp + ".prev", "system/p/x") + 5);
  std::string err;
  const RunOutcome r = t.resume(&err);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(err.find("the previous one is refused too"), std::string::npos) << err;
  EXPECT_NE(err.find("checksum mismatch"), std::string::npos) << err;
}

TEST(CheckpointFiles, OtherSchemaVersionAndOutputFilesAreRefused) {
  TwoCheckpoints t;
  fs::remove(t.cp + ".prev");
  set_schema_version(t.cp, 99);
  std::string err;
  EXPECT_EQ(t.resume(&err).status, 2);
  EXPECT_NE(err.find("checkpoint schema version 99"), std::string::npos) << err;
  EXPECT_NE(err.find("reads schema version " + std::to_string(kCheckpointSchema)), std::string::npos) << err;
  // an output file (schema 3) given as a checkpoint
  RunOptions o = options(t.scene, {"run.steps=10"});
  o.out = (t.d.path() / "out.h5").string();
  ASSERT_EQ(run_scene(o).status, 0);
  try {
    read_checkpoint_file(o.out.value());
    ADD_FAILURE() << "an output file was read as a checkpoint";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("a jamdem output file (schema_version 3), not a checkpoint"),
              std::string::npos)
        << e.what();
  }
}

// h5py reads a checkpoint (docs/checkpoint.md shows how).
TEST(CheckpointFiles, H5pyReadsACheckpoint) {
  TwoCheckpoints t;
  if (!test::python_imports("h5py")) GTEST_SKIP() << "no h5py for /usr/bin/python3";
  const std::string script = t.d.file("read.py", R"(import sys, h5py
f = h5py.File(sys.argv[1], "r")
assert f.attrs["format"] == "jamdem checkpoint", f.attrs["format"]
print(f.attrs["schema_version"], f["system/step"][0], len(f["system/p/x"]), f["system/n"][0])
print(f["meta/scene"][()].decode().splitlines()[0])
)");
  ASSERT_TRUE(run_child({"/usr/bin/python3", script, t.cp}, {"", (t.d.path() / "py.txt").string(), ""}).ok());
  const std::string out = test::slurp(t.d.path() / "py.txt");
  EXPECT_NE(out.find(std::to_string(kCheckpointSchema) + " 1500 400 400"), std::string::npos) << out;
  EXPECT_NE(out.find("# resolved from"), std::string::npos) << out;
}

// The reader of output files (the plot script) refuses another schema version and a
// checkpoint with a message.
TEST(CheckpointFiles, PlotScriptRefusesOtherSchemaAndCheckpoints) {
  TwoCheckpoints t;
  if (!test::python_imports("h5py, matplotlib")) GTEST_SKIP() << "no h5py and matplotlib for /usr/bin/python3";
  const std::string script = (fs::path(JAMDEM_BIN).parent_path() / "jamdem_plot.py").string();
  RunOptions o = options(t.scene, {"run.steps=10"});
  o.out = (t.d.path() / "out.h5").string();
  ASSERT_EQ(run_scene(o).status, 0);
  auto plot = [&](const std::string& h5, std::string* err) {
    const std::string e = (t.d.path() / "plot_err.txt").string();
    const ChildResult c = run_child({"/usr/bin/python3", script, h5, (t.d.path() / "p.png").string()}, {"", "", e});
    *err = test::slurp(e);
    return c.ok() ? 0 : 1;
  };
  std::string err;
  EXPECT_EQ(plot(o.out.value(), &err), 0) << err;  // the current schema draws
  EXPECT_NE(plot(t.cp, &err), 0);
  EXPECT_NE(err.find("is a jamdem checkpoint, not an output file"), std::string::npos) << err;
  set_schema_version(o.out.value(), 1);
  EXPECT_NE(plot(o.out.value(), &err), 0);
  EXPECT_NE(err.find("has schema_version 1; this script reads schema_version 3"), std::string::npos) << err;
}

// ---- scenes ----

TEST(CheckpointScenes, ChangedSceneIsRefusedMoreStepsAreAccepted) {
  TwoCheckpoints t;
  auto resume_with = [&](const std::vector<std::string>& sets, std::string* err) {
    RunOptions o = options(t.scene, sets);
    o.resume = t.cp;
    testing::internal::CaptureStderr();
    const RunOutcome r = run_scene(o);
    *err = testing::internal::GetCapturedStderr();
    return r;
  };
  std::string err;
  EXPECT_EQ(resume_with({"contact.mu=0.3"}, &err).status, 2);
  EXPECT_NE(err.find("[contact]"), std::string::npos) << err;
  EXPECT_NE(err.find("mu = 0.40000000000000002"), std::string::npos) << err;
  EXPECT_NE(err.find("only run.steps"), std::string::npos) << err;
  EXPECT_EQ(resume_with({"run.dt=0.02"}, &err).status, 2);
  EXPECT_NE(err.find("dt = "), std::string::npos) << err;
  EXPECT_EQ(resume_with({"run.steps=1000"}, &err).status, 2);  // below the 1500 done
  EXPECT_NE(err.find("below the 1500 steps"), std::string::npos) << err;
  const RunOutcome same = resume_with({}, &err);
  EXPECT_EQ(same.status, 0) << err;
  EXPECT_EQ(same.state_hash, t.full.state_hash);
  const RunOutcome longer = resume_with({"run.steps=2600"}, &err);
  EXPECT_EQ(longer.status, 0) << err;
  EXPECT_EQ(longer.state_hash, run_scene(options(t.scene, {"run.steps=2600"})).state_hash);
}

// The stored scene parses back to the same resolved scene (a resume runs from it).
TEST(CheckpointScenes, StoredSceneParsesBackToItself) {
  const std::vector<std::string> none, compact{"protocol.phi_target=0.8", "biaxial.enabled=true"};
  for (const auto& [text, sets] : {std::pair{kGas, none}, std::pair{kCompact, compact}}) {
    const Scene a = parse_scene(text, "t.toml", sets);
    const Scene b = parse_scene(a.resolved_toml(), "stored", {});
    EXPECT_NO_THROW(check_resume_scene(a, b, 0));
  }
}

TEST(CheckpointFiles, UnwritableCheckpointDirectoryIsRefusedBeforeTheRun) {
  test::TempDir d("cp_dir");
  RunOptions o = options(d.file("gas.toml", kGas), {});
  o.checkpoint.path = (d.path() / "no/such/dir/c.h5").string();
  o.checkpoint.every_steps = 100;
  testing::internal::CaptureStderr();
  const RunOutcome r = run_scene(o);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(err.find("does not exist or is not writable"), std::string::npos) << err;
}

// ---- a full disk ----

// A checkpoint that does not fit (a file-size limit here; a tiny tmpfs below when this
// process may mount one) stops the run with the disk's message and leaves the last
// checkpoint whole.
void expect_intact_after_failed_write(const test::TempDir& d, const std::string& cp,
                                      const std::vector<std::string>& prefix, const std::string& disk_message) {
  const std::uint64_t step_before = bag_u64(*std::make_unique<Bag>(read_checkpoint_file(cp)), "system/step");
  std::vector<std::string> argv = prefix;
  argv.insert(argv.end(), {JAMDEM_BIN, "run", "--resume", cp, "--every-steps", "100", "--quiet"});
  const ChildResult c =
      run_child(argv, {d.path().string(), (d.path() / "stdout.txt").string(), (d.path() / "stderr.txt").string()});
  const int status = c.started && c.signal == 0 ? c.exit_code : -1;
  test::Result r{status, test::slurp(d.path() / "stdout.txt"), test::slurp(d.path() / "stderr.txt")};
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.err.find("checkpoint not written"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(disk_message), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the last checkpoint " + cp + " is intact"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(cp + ".tmp"));
  Bag after = read_checkpoint_file(cp);  // still whole, still the old one
  EXPECT_EQ(bag_u64(after, "system/step"), step_before);
}

TEST(CheckpointDisk, FileSizeLimitGivesAClearErrorAndKeepsTheLastCheckpoint) {
  TwoCheckpoints t;
  const auto kib = fs::file_size(t.cp) / 1024;
  // util-linux prlimit (no shell): room for at most half a checkpoint
  expect_intact_after_failed_write(t.d, t.cp, {"/usr/bin/prlimit", "--fsize=" + std::to_string(kib / 2 * 1024)},
                                   "File too large");
}

TEST(CheckpointDisk, FullTmpfsGivesAClearErrorAndKeepsTheLastCheckpoint) {
  TwoCheckpoints t;
  const fs::path mnt = t.d.path() / "small";
  fs::create_directories(mnt);
  const auto size = fs::file_size(t.cp) + fs::file_size(t.cp) / 2;  // one checkpoint fits, not two
  const std::string opts = "size=" + std::to_string((size + 4095) / 4096 * 4096);
  if (::geteuid() != 0 || ::mount("tmpfs", mnt.c_str(), "tmpfs", 0, opts.c_str()) != 0)
    GTEST_SKIP() << "cannot mount a tmpfs here (needs root); the file-size limit test covers the write failure";
  const std::string cp = (mnt / "c.h5").string();
  fs::copy_file(t.cp, cp);
  expect_intact_after_failed_write(t.d, cp, {}, "No space left on device");
  ::umount(mnt.c_str());
}

}  // namespace

// The outputs stored in a checkpoint are where the first run would write them: a resume
// started in another directory writes the first run's relative --out there, not in its own.
TEST(CheckpointOutputs, RelativeOutputsResumeToTheFirstRunsDirectory) {
  test::TempDir first("ckpt_first"), other("ckpt_other");
  first.file("s.toml", "[particles]\ncount = 50\nseed = 2\n[run]\nsteps = 300\n");
  const auto r1 = test::run_bin(first, "run s.toml --out o.h5 --checkpoint c.h5 --every-steps 100 --quiet");
  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_TRUE(fs::exists(first.path() / "o.h5"));
  fs::remove(first.path() / "o.h5");
  const auto r2 = test::run_bin(other, "run --resume " + (first.path() / "c.h5").string() + " --quiet");
  ASSERT_EQ(r2.rc, 0) << r2.err;
  EXPECT_TRUE(fs::exists(first.path() / "o.h5"));
  EXPECT_FALSE(fs::exists(other.path() / "o.h5"));
}

namespace {

// Every double dataset under the file, by path (h5 iteration over the whole tree).
std::map<std::string, std::vector<double>> all_doubles(const std::string& path) {
  std::map<std::string, std::vector<double>> out;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << path;
  if (f < 0) return out;
  struct Ctx {
    hid_t f;
    std::map<std::string, std::vector<double>>* out;
  } c{f, &out};
  H5Ovisit(
      f, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        auto* c = static_cast<Ctx*>(data);
        if (info->type != H5O_TYPE_DATASET) return 0;
        const hid_t ds = H5Dopen2(c->f, name, H5P_DEFAULT);
        const hid_t t = H5Dget_type(ds);
        if (H5Tget_class(t) == H5T_FLOAT) {
          const hid_t sp = H5Dget_space(ds);
          std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
          if (!v.empty()) H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
          (*c->out)[std::string("/") + name] = std::move(v);
          H5Sclose(sp);
        }
        H5Tclose(t);
        H5Dclose(ds);
        return 0;
      },
      &c);
  H5Fclose(f);
  return out;
}

}  // namespace

// A protocol run stopped inside a probe's relaxation and resumed writes the file of the
// uninterrupted run: the stored packings (state and contact network of every measured
// relaxation), the time series of the kept path and the discarded branch, value for value.
TEST(CheckpointOutputs, StoredPackingsAndTheKeptPathResumeExactly) {
  test::TempDir d("ckpt_packings");
  const std::string scene = d.file("cp.toml",
                                   "[particles]\ncount = 200\nseed = 4\n[protocol]\nkind = \"compact\"\n"
                                   "strain_rate = 1e-2\npressure_target = 3e-3\nmax_relax_steps = 3000\n"
                                   "[biaxial]\nenabled = true\nincrements = 2\n[run]\noutput_every = 5\n");
  RunOptions whole = options(scene, {});
  whole.out = (d.path() / "whole.h5").string();
  ASSERT_EQ(run_scene(whole).status, 0);
  RunOptions o = options(scene, {});
  o.out = (d.path() / "resumed.h5").string();
  o.checkpoint.path = (d.path() / "c.h5").string();
  o.checkpoint.every_steps = 2500;  // the probes' relaxations hold most of the steps
  {
    test::StopAfterCheckpoints stop(3);
    ASSERT_EQ(run_scene(o).status, 130);
  }
  RunOptions again = options("", {});
  again.resume = o.checkpoint.path;
  ASSERT_EQ(run_scene(again).status, 0);
  const auto a = all_doubles(*whole.out), b = all_doubles(*o.out);
  ASSERT_TRUE(a.count("/probes/packings/0/contacts/ut")) << "no stored probe packing";
  ASSERT_TRUE(a.count("/timeseries_discarded/kinetic_energy")) << "the scene no longer leaves a branch";
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, v] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_EQ(v, b.at(name)) << name;
  }
}
