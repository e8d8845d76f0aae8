#pragma once
// The one step loop. A plain run, every step of a protocol (its compaction, its relaxations
// on the main path and in forks) and a sweep task advance their System through
// StepLoop::step, which runs the hooks around Backend::step in a fixed order:
//   before the step  a stop request (SIGINT, SIGTERM) or a due checkpoint: the owner's state
//                    is saved (Checkpointer); after a stop request Interrupted is thrown;
//   the step         counted by steps_run(), the checkpoint counter;
//   after the step   the runtime guards (RunGuard; a failure throws GuardStop); on the main
//                    path at each sample the observables go into the time series (a
//                    non-finite value throws RunFailure) and the guard keeps the state as
//                    the last good one; at each multiple of snapshot_every on the main
//                    path a trajectory frame (StepHooks::trajectory); every 5 s the owner's
//                    progress report.
// Between steps an owner asks for a frame of an event with snapshot() (a jump, a measured
// packing); the loop hands it to the trajectory, which keeps the events the scene asked for.
// The owner says what its checkpoints hold and how its progress reads; the loop decides
// when. Taking the checkpoint before a step puts it where every loop of the owner has its
// counters up to date, so that a resumed run repeats the uninterrupted run's steps.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>

#include "backends/backend.hpp"
#include "driver/base/errors.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/run/guard_words.hpp"
#include "kernels/guards.hpp"

namespace jamdem {

class Archive;
class Checkpointer;
class RunGuard;
class Trajectory;  // driver/output/trajectory.hpp
struct Snapshot;   // driver/output/snapshot.hpp

// The run began and cannot go on (non-finite state, phi_max passed): exit status 3.
class RunFailure : public Error {
 public:
  explicit RunFailure(const std::string& what) : Error(what, Exit::Failed) {}
};

// Thrown when a guard stops a run.
struct GuardStop : Error {
  GuardFailure failure;
  explicit GuardStop(const GuardFailure& f) : Error(guard_message(f), Exit::Failed), failure(f) {}
};

struct StepHooks {
  RunGuard* guard = nullptr;                                            // the runtime guards (none: unchecked)
  Checkpointer* checkpoints = nullptr;                                  // none: no checkpoints
  std::function<void(Archive&)> save;                                   // what a checkpoint holds (with checkpoints)
  TimeSeries* series = nullptr;                                         // main-path samples (none: not sampled)
  std::uint64_t sample_every = 1;                                       // a sample at every multiple of this step count
  std::uint64_t last_step = std::numeric_limits<std::uint64_t>::max();  // and at this step
  double dt = 0;                                                        // named in the message about a non-finite state
  bool progress = false;                                                // reports every 5 s (to stderr)
  // Frames of the run (none: not written, and snapshot() does nothing): one after each
  // main-path step whose s.step is a multiple of the scene's output.snapshot_every, and
  // those snapshot() asks for.
  Trajectory* trajectory = nullptr;
  // Counts the particle-steps run (n after each step), for a rate while the owner runs (a
  // sweep's progress line); none: not counted.
  std::atomic<std::uint64_t>* particle_steps = nullptr;
};

class StepLoop {
 public:
  // steps_run: the checkpoint counter at the start (0, or the value a run resumed from).
  StepLoop(Backend& backend, StepHooks hooks, std::uint64_t steps_run = 0);

  // One step of s with every hook; main: s is the run's own system (sampled), not a fork.
  // A fork's samples (at the same steps as the main path's) go into fork_series when given:
  // the relaxation of a fork that may become the run's state (a probe, a p(phi) point).
  void step(System& s, bool main = true, TimeSeries* fork_series = nullptr);
  // A main-path sample of s now (the start of a path that begins again).
  void sample_now(System& s) { sample(s); }
  // Steps s until s.step reaches last (a plain run, a sweep's run task).
  void run_until(System& s, std::uint64_t last);

  // A trajectory frame of s for an event between steps, tagged with reason; does nothing
  // without a trajectory (StepHooks::trajectory), so an owner calls it unconditionally where
  // the event happens:
  //   loop.snapshot(s, "jump");      after each compaction jump (affine_jump), the state
  //                                  remapped; written with output.snapshot_jumps
  //   loop.snapshot(s, "measured");  at each measured relaxed packing, main path or fork,
  //                                  after its measurement; written with
  //                                  output.snapshot_measured
  // Any other reason (for instance "end") is always written. The frame's step is the loop's
  // step clock, steps_run(), which only grows across the main path and forks (H5MD asks for
  // growing steps); the state's own step goes beside it. A frame of the same clock and state
  // as the one before it only adds its reason to that one. Reads s only: the run's bits are
  // the same with and without frames.
  // made: a snapshot of s already taken (a measured packing's), used instead of a new one.
  void snapshot(const System& s, const char* reason, const Snapshot* made = nullptr);
  Trajectory* trajectory() const { return hooks_.trajectory; }

  // The checkpoint written now (a run's end), unless the last one is at this counter.
  void checkpoint_now();
  // The words of a progress report, called after a step when one is due; returns the
  // previous reporter (a phase installs its own and puts the previous one back).
  std::function<void(const System&)> set_reporter(std::function<void(const System&)> r);
  // A report is due (every 5 s with progress on); for an owner that reports between steps.
  bool report_due();

  std::uint64_t steps_run() const { return steps_run_; }
  double elapsed() const;  // seconds since the loop began
  Backend& backend() { return backend_; }
  const StepHooks& hooks() const { return hooks_; }
  [[noreturn]] void nonfinite(const System& s) const;

 private:
  void sample(System& s);

  Backend& backend_;
  StepHooks hooks_;
  std::uint64_t steps_run_, start_;
  std::function<void(const System&)> reporter_;
  std::chrono::steady_clock::time_point t0_, last_report_;
};

// The words of a plain run's progress: step, share done, particle-steps/s and ETA.
std::function<void(const System&)> run_progress(const StepLoop& loop, std::uint64_t first, std::uint64_t last);

// "12 s", "3.5 min", "2.1 h"; "unknown" for a negative or non-finite time.
std::string fmt_seconds(double s);

}  // namespace jamdem
