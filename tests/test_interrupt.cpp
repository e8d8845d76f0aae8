// A stop request (SIGINT, SIGTERM; docs/checkpoint.md, "Interrupting a run") stops
// `jamdem run` before its next step: the state reached goes to --out marked interrupted,
// a checkpoint is saved where checkpoints are on, the status is 130 or 143, and the
// checkpoint resumes to the bits of the uninterrupted run, plain runs and protocols alike.
// The binary with real signals: tests/kill_resume.sh --signal (ctest interrupt_resume).
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>

#include "bin_util.hpp"
#include "driver/cli/run.hpp"
#include "driver/run/stop.hpp"

namespace jamdem {
namespace {

namespace fs = std::filesystem;

const char* kGas = R"(
[particles]
count = 400
phi = 0.5
seed = 3
speed = 1.0
[contact]
mu = 0.4
[run]
steps = 20000
output_every = 100
)";

const char* kCompact = R"(
[particles]
count = 200
seed = 5
[protocol]
kind = "compact"
strain_rate = 2e-2
pressure_target = 0.005
probe_every = 3
keep_states = 8
max_relax_steps = 1500
min_relax_steps = 50
[biaxial]
enabled = true
increments = 2
)";

RunOptions options(const std::string& scene) {
  RunOptions o;
  o.scene_path = scene;
  o.backend = "scalar";
  o.quiet = true;
  return o;
}

// Runs o with a stop request `after` into the run (halved until the run is stopped before
// its end); returns the outcome of the stopped run.
RunOutcome run_stopped(const RunOptions& o, int sig, std::chrono::milliseconds after) {
  for (int attempt = 0; attempt < 8; ++attempt, after /= 2) {
    request_stop(0);
    std::thread timer([&] {
      std::this_thread::sleep_for(after);
      request_stop(sig);
    });
    RunOutcome r = run_scene(o);
    timer.join();
    request_stop(0);
    if (r.status != 0) return r;
    for (const auto& p : {o.out.value(), o.checkpoint.path, o.checkpoint.path + ".prev"}) fs::remove(p);
  }
  ADD_FAILURE() << "every run ended before its stop request";
  return RunOutcome{};
}

void expect_stop_and_exact_resume(const char* scene_text, int sig, int status) {
  test::TempDir d("interrupt");
  const std::string scene = d.file("s.toml", scene_text);
  const RunOutcome full = run_scene(options(scene));
  ASSERT_EQ(full.status, 0);
  RunOptions o = options(scene);
  o.out = (d.path() / "o.h5").string();
  o.checkpoint.path = (d.path() / "c.h5").string();
  o.checkpoint.every_seconds = 1e6;  // none on its own pace: the stop request saves the only one
  const RunOutcome stopped = run_stopped(o, sig, std::chrono::milliseconds(400));
  ASSERT_EQ(stopped.status, status);
  EXPECT_EQ(test::root_attr(o.out.value(), "status"), "interrupted");
  EXPECT_EQ(test::root_attr(o.out.value(), "abort_kind"), "interrupted");
  ASSERT_TRUE(fs::exists(o.checkpoint.path));
  RunOptions again = options("");
  again.resume = o.checkpoint.path;
  again.out = o.out;
  const RunOutcome resumed = run_scene(again);
  ASSERT_EQ(resumed.status, 0);
  EXPECT_EQ(resumed.state_hash, full.state_hash);
  EXPECT_EQ(test::root_attr(o.out.value(), "status"), "complete");
}

TEST(Interrupt, PlainRunStopsAtAStepAndResumesExactly) { expect_stop_and_exact_resume(kGas, SIGINT, 130); }

TEST(Interrupt, ProtocolStopsAtAStepAndResumesExactly) { expect_stop_and_exact_resume(kCompact, SIGTERM, 143); }

TEST(Interrupt, WithoutCheckpointsTheStateIsWrittenAndTheStatusSaysSo) {
  test::TempDir d("interrupt");
  RunOptions o = options(d.file("s.toml", kGas));
  o.out = (d.path() / "o.h5").string();
  request_stop(SIGINT);  // before the first step
  const RunOutcome r = run_scene(o);
  request_stop(0);
  EXPECT_EQ(r.status, 130);
  EXPECT_EQ(test::root_attr(o.out.value(), "status"), "interrupted");
  EXPECT_FALSE(fs::exists(d.path() / "c.h5"));
}

}  // namespace
}  // namespace jamdem
