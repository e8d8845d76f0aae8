#pragma once
// Shared by sweep.cpp, sweep_h5.cpp and sweep_mpi.cpp: the columns of a task result (one
// table, so that the HDF5 writer, its reader and the MPI messages cannot disagree) and the
// coordinator that hands out tasks and records results.
#include <atomic>
#include <chrono>
#include <exception>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "driver/protocol/protocol.hpp"
#include "driver/sweep/sweep.hpp"

namespace jamdem::sweep_detail {

template <class S>
struct RealField {
  const char* name;
  double S::*p;
};
template <class S>
struct IntField {
  const char* name;
  std::int64_t S::*p;
};

// /summary columns (docs/sweep.md), in file order.
inline constexpr RealField<TaskResult> kTaskReals[] = {
    {"phi", &TaskResult::phi},
    {"pressure", &TaskResult::pressure},
    {"pressure_wall", &TaskResult::pressure_wall},
    {"pressure_virial", &TaskResult::pressure_virial},
    {"z", &TaskResult::z},
    {"z_no_rattlers", &TaskResult::z_no_rattlers},
    {"rattler_fraction", &TaskResult::rattler_fraction},
    {"psi6", &TaskResult::psi6},
    {"E", &TaskResult::E},
    {"nu", &TaskResult::nu},
    {"phi_c_fit", &TaskResult::phi_c_fit},
    {"phi_c_fit_error", &TaskResult::phi_c_fit_error},
    {"phi_c_threshold", &TaskResult::phi_c_threshold},
    {"phi_c_threshold_error", &TaskResult::phi_c_threshold_error},
    {"dt_over_limit", &TaskResult::dt_over_limit},
};
inline constexpr IntField<TaskResult> kTaskInts[] = {
    {"n_particles", &TaskResult::n_particles},
    {"static", &TaskResult::is_static},
    {"pressure_bracketed", &TaskResult::pressure_bracketed},
    {"phi_c_fit_points", &TaskResult::phi_c_fit_points},
    {"relaxations", &TaskResult::relaxations},
    {"relax_guard_hits", &TaskResult::relax_guard_hits},
    {"relax_steps_total", &TaskResult::relax_steps_total},
    {"relax_unjammed", &TaskResult::relax_unjammed},
    {"relax_steps_median", &TaskResult::relax_steps_median},
    {"relax_steps_max", &TaskResult::relax_steps_max},
    {"steps", &TaskResult::steps},
    {"steps_total", &TaskResult::steps_total},
};
inline constexpr RealField<CurveRow> kCurveReals[] = {
    {"phi_target", &CurveRow::phi_target},
    {"phi", &CurveRow::phi},
    {"pressure", &CurveRow::pressure},
    {"pressure_wall", &CurveRow::pressure_wall},
    {"pressure_virial", &CurveRow::pressure_virial},
    {"z", &CurveRow::z},
    {"z_no_rattlers", &CurveRow::z_no_rattlers},
    {"psi6", &CurveRow::psi6},
    {"force_imbalance", &CurveRow::force_imbalance},
    {"dt_over_limit", &CurveRow::dt_over_limit},
};
inline constexpr IntField<CurveRow> kCurveInts[] = {
    {"jump", &CurveRow::jump},
    {"static", &CurveRow::is_static},
    {"relax_steps", &CurveRow::relax_steps},
    {"unjammed", &CurveRow::unjammed},
};
inline constexpr RealField<BiaxialRow> kBiaxialReals[] = {
    {"eps_yy", &BiaxialRow::eps_yy},
    {"sigma_xx", &BiaxialRow::sigma_xx},
    {"sigma_yy", &BiaxialRow::sigma_yy},
    {"eps_xx_interior", &BiaxialRow::eps_xx_interior},
    {"eps_yy_interior", &BiaxialRow::eps_yy_interior},
    {"phi", &BiaxialRow::phi},
    {"pressure", &BiaxialRow::pressure},
    {"z", &BiaxialRow::z},
    {"psi6", &BiaxialRow::psi6},
    {"force_imbalance", &BiaxialRow::force_imbalance},
    {"dt_over_limit", &BiaxialRow::dt_over_limit},
};
inline constexpr IntField<BiaxialRow> kBiaxialInts[] = {
    {"static", &BiaxialRow::is_static},
    {"relax_steps", &BiaxialRow::relax_steps},
};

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

// Holds an exclusive lock (flock) on `out.lock` for as long as it lives, so that two sweeps
// never write one result file; a second gets InputError naming the file. Nothing with an
// empty path.
class OutLock {
 public:
  explicit OutLock(const std::string& out);
  ~OutLock();
  OutLock(const OutLock&) = delete;
  OutLock& operator=(const OutLock&) = delete;

 private:
  int fd_ = -1;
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
// identifies a task's scene), the calling thread's CPU time, and a finished protocol's
// measurements into a task result.
std::string without_comment_lines(const std::string& toml);
double thread_cpu_seconds();
void fill_result(const Scene& sc, const ProtocolResult& pres, TaskResult& r);

}  // namespace jamdem::sweep_detail
