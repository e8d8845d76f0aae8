#pragma once
// Shared by sweep.cpp, sweep_h5.cpp and sweep_mpi.cpp: the columns of a task result (made
// once, so that the HDF5 writer, its reader and the MPI messages cannot disagree) and the
// coordinator that hands out tasks and records results.
#include <atomic>
#include <chrono>
#include <exception>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "driver/output/output_policy.hpp"
#include "driver/protocol/path_quantities.hpp"
#include "driver/protocol/relaxed_quantities.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/sweep/sweep.hpp"

namespace jamdem::sweep_detail {

// A column a row type holds as its own member: a fact of the task (its size, its steps),
// not a measured quantity (those are declared in driver/protocol/*_quantities.hpp and kept
// in the row's Measured).
template <class S>
struct IntField {
  const char* name;
  std::int64_t S::*p;
  const char* unit;
  const char* meaning;  // the dataset's `description`
};

// The own columns of each row type, for the writer, the reader and the byte form.
template <class Row>
struct OwnColumns {
  static constexpr std::span<const IntField<Row>> ints = {};
};
inline constexpr IntField<TaskResult> kTaskInts[] = {
    {"n_particles", &TaskResult::n_particles, "1", "disks in the task's system"},
    {"steps", &TaskResult::steps, "1", "main-path steps"},
};
template <>
struct OwnColumns<TaskResult> {
  static constexpr std::span<const IntField<TaskResult>> ints = kTaskInts;
};

// A column of a table made from a declared quantity.
struct ColumnDecl {
  const char* name;
  const char* unit;
  const char* meaning;
};
// The declared quantities a Measured of table t keeps, reals and integers apart, in
// declaration order: Measured::reals[k] is the value of reals[k].
struct MeasuredColumns {
  std::vector<ColumnDecl> reals, ints;
};
const MeasuredColumns& measured_columns(SweepTable t);

// What a finished protocol run gives a task's result: the run's own results, its phi_c
// estimate and final packing, and a row per curve point and biaxial increment.
void fill_result(const ProtocolResult& pres, TaskResult& r);

// One column of a row type: its own member, or the k-th real or integer of its Measured.
template <class Row>
struct Column {
  const char* name;
  const char* unit;
  const char* meaning;
  bool integral;
  std::int64_t Row::*own_int = nullptr;
  std::size_t k = 0;
  double& real(Row& r) const { return r.m.reals[k]; }
  std::int64_t& integer(Row& r) const { return own_int ? r.*own_int : r.m.ints[k]; }
  double real(const Row& r) const { return real(const_cast<Row&>(r)); }
  std::int64_t integer(const Row& r) const { return integer(const_cast<Row&>(r)); }
};

// Every column of a row type, in the order of the file and of the byte form: its own
// integers, then its measured reals and integers.
template <class Row>
const std::vector<Column<Row>>& columns() {
  static const std::vector<Column<Row>> cols = [] {
    std::vector<Column<Row>> c;
    for (const auto& f : OwnColumns<Row>::ints) c.push_back({f.name, f.unit, f.meaning, true, f.p});
    const MeasuredColumns& m = measured_columns(Row{}.m.table);
    for (std::size_t k = 0; k < m.reals.size(); ++k)
      c.push_back({m.reals[k].name, m.reals[k].unit, m.reals[k].meaning, false, nullptr, k});
    for (std::size_t k = 0; k < m.ints.size(); ++k)
      c.push_back({m.ints[k].name, m.ints[k].unit, m.ints[k].meaning, true, nullptr, k});
    for (std::size_t i = 0; i < c.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (std::string_view(c[i].name) == c[j].name)
          throw std::logic_error(std::string("two sweep columns named ") + c[i].name);
    return c;
  }();
  return cols;
}

// Hands out the pending tasks (slowest first) and records finished ones: into the result,
// into the file (atomically, after each), and into the progress line. Thread-safe.
class Coordinator {
 public:
  // res: every task's slot (done ones already filled from a resumed file); ck: the task
  // checkpoints (task_checkpoints()): those of tasks done are removed, now and as each
  // task is recorded.
  Coordinator(SweepPlan plan, SweepResult res, const SweepOptions& opt, TaskCheckpoints ck = {});
  const SweepPlan& plan() const { return plan_; }
  const TaskCheckpoints& checkpoints() const { return ck_; }
  // The particle-steps the workers have run so far, counted as they run (the live rate).
  std::atomic<std::uint64_t>* live_particle_steps() { return &live_; }
  // The next task to run, or none (all handed out, or stopped).
  std::optional<std::size_t> next();
  // Records a finished task (ignored once stopped: an interruption loses tasks in flight;
  // a Pending result, a task that a stop request interrupted, stops the sweep).
  void complete(std::size_t task, TaskResult r);
  bool stopped() const;
  // Writes the file when nothing has been written yet (a sweep with nothing left to do)
  // and prints the final progress line.
  void finish();
  // Prints the progress line when 5 s have passed since the last.
  void tick();
  SweepResult take() { return std::move(res_); }
  std::size_t pending_count() const { return order_.size() - handed_; }

 private:
  void write_locked();
  void progress_locked(bool final);
  void remove_stale_checkpoints();

  SweepPlan plan_;
  SweepResult res_;
  SweepOptions opt_;
  TaskCheckpoints ck_;
  std::vector<std::size_t> order_;  // pending tasks, slowest first
  std::size_t handed_ = 0, recorded_ = 0, running_ = 0;
  bool stopped_ = false, written_ = false;
  double cost_total_ = 0, cost_done_ = 0, particle_steps_ = 0;
  std::atomic<std::uint64_t> live_{0};
  std::chrono::steady_clock::time_point t0_, last_report_;
  mutable std::mutex mu_;
};

// Worker threads that take tasks from a coordinator until none is left; the worker of a
// result is named `prefix K`. An exception in a worker (the file cannot be written) stops
// that worker and is rethrown by join().
class WorkerPool {
 public:
  WorkerPool(Coordinator& coord, int workers, int threads, const SweepOptions& opt, const std::string& prefix);
  ~WorkerPool();
  bool running() const { return finished_.load() < static_cast<int>(pool_.size()); }
  void join();

 private:
  std::vector<std::thread> pool_;
  std::atomic<int> finished_{0};
  std::exception_ptr error_;
  std::mutex error_mu_;
};

// Holds the lock of the result file (FileLock, driver/output/output_policy.hpp: flock on
// `out.lock`) for as long as it lives, so that two sweeps never write one result file; a
// second gets InputError naming the file. Nothing with an empty path.
class OutLock {
 public:
  explicit OutLock(const std::string& out);

 private:
  std::unique_ptr<FileLock> lock_;
};

// Loads opt.out when it exists and holds this sweep (throws InputError when it holds
// another), else a result with every task pending.
SweepResult initial_result(const SweepPlan& plan, const SweepOptions& opt);

// The task checkpoints of opt.out (none without it), their folder made when they are
// written; a folder that cannot be made or written is reported and none are written.
TaskCheckpoints task_checkpoints(const SweepPlan& plan, const SweepOptions& opt);
// The same without a folder: the identity, pace and test hook.
TaskCheckpoints checkpoint_pace(const SweepPlan& plan, const SweepOptions& opt);

// Workers and threads per task by the rule of docs/sweep.md.
void choose_workers(const SweepPlan& plan, std::size_t pending, const SweepOptions& opt, int& workers, int& threads);

// The spec recorded in a result file: its definition, with the base scene's text as stored.
SweepSpec parse_sweep_with_scene(const std::string& text, const std::string& name, const std::string& scene_text);

// The summary on stdout and the exit status of `jamdem sweep` (sweep.hpp, sweep_command).
int sweep_exit_status(const SweepResult& res, const SweepOptions& opt);

#ifdef JAMDEM_HAVE_MPI
// `jamdem sweep` under mpirun (driver/sweep/sweep_mpi.cpp): the same exit statuses.
int sweep_mpi_command(const SweepSpec& spec, const SweepOptions& opt);
#endif

// Shared by the files of the sweep: the resolved scene without its comment lines (what
// identifies a task's scene) and the calling thread's CPU time.
std::string without_comment_lines(const std::string& toml);
double thread_cpu_seconds();

}  // namespace jamdem::sweep_detail
