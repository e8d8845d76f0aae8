#pragma once
// Shared by sweep.cpp, sweep_h5.cpp and sweep_mpi.cpp: the columns of a task result (one
// table, so that the HDF5 writer, its reader and the MPI messages cannot disagree) and the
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

// A column a row type holds as its own member (the measured quantities of a relaxed
// packing are declared in driver/protocol/relaxed_quantities.hpp and kept in Measured).
// A column that is a declared field (driver/protocol/path_quantities.hpp: of a curve
// point, a biaxial increment, phi_c) takes its unit and meaning from there (null here).
template <class S>
struct RealField {
  const char* name;
  double S::*p;
  const char* unit = nullptr;
  const char* meaning = nullptr;  // the dataset's `description`
};
template <class S>
struct IntField {
  const char* name;
  std::int64_t S::*p;
  const char* unit = nullptr;
  const char* meaning = nullptr;
};

// /summary columns of the protocol's own results (docs/sweep.md); the packing's come from
// TaskResult::m.
inline constexpr RealField<TaskResult> kTaskReals[] = {
    {"E", &TaskResult::E, "k_n", "Young's modulus of the biaxial test; NaN without it"},
    {"nu", &TaskResult::nu, "1", "Poisson ratio of the biaxial test; NaN without it"},
    {"phi_c_fit", &TaskResult::phi_c_fit},
    {"phi_c_fit_error", &TaskResult::phi_c_fit_error},
    {"phi_c_threshold", &TaskResult::phi_c_threshold},
    {"phi_c_threshold_error", &TaskResult::phi_c_threshold_error},
    {"dt_over_limit", &TaskResult::dt_over_limit, "1", "largest run.dt / dt_crit over the task's measured packings"},
};
inline constexpr IntField<TaskResult> kTaskInts[] = {
    {"n_particles", &TaskResult::n_particles, "1", "disks in the task's system"},
    {"pressure_bracketed", &TaskResult::pressure_bracketed, "1",
     "pressure_target: 1 when a probe below the target was kept (-1: no pressure_target)"},
    {"phi_c_fit_points", &TaskResult::phi_c_fit_points},
    {"relaxations", &TaskResult::relaxations, "1", "relaxations run (main path and forks)"},
    {"relax_guard_hits", &TaskResult::relax_guard_hits, "1", "relaxations stopped by protocol.max_relax_steps"},
    {"relax_steps_total", &TaskResult::relax_steps_total, "1", "steps of every relaxation"},
    {"relax_unjammed", &TaskResult::relax_unjammed, "1", "relaxations that ended unjammed"},
    {"relax_steps_median", &TaskResult::relax_steps_median, "1", "median steps of a relaxation"},
    {"relax_steps_max", &TaskResult::relax_steps_max, "1", "most steps of a relaxation"},
    {"steps", &TaskResult::steps, "1", "main-path steps"},
    {"steps_total", &TaskResult::steps_total, "1", "every step run, forks included"},
};
inline constexpr RealField<CurveRow> kCurveReals[] = {{"phi_target", &CurveRow::phi_target}};
inline constexpr IntField<CurveRow> kCurveInts[] = {{"jump", &CurveRow::jump}};
inline constexpr RealField<BiaxialRow> kBiaxialReals[] = {
    {"eps_yy", &BiaxialRow::eps_yy},
    {"sigma_xx", &BiaxialRow::sigma_xx},
    {"sigma_yy", &BiaxialRow::sigma_yy},
    {"eps_xx_interior", &BiaxialRow::eps_xx_interior},
    {"eps_yy_interior", &BiaxialRow::eps_yy_interior},
};

// The own columns of each row type, for the writer, the reader and the byte form.
template <class Row>
struct OwnColumns;
template <>
struct OwnColumns<TaskResult> {
  static constexpr std::span<const RealField<TaskResult>> reals = kTaskReals;
  static constexpr std::span<const IntField<TaskResult>> ints = kTaskInts;
  static std::span<const QuantitySpec<PhiC>> declared() { return phi_c_quantities(); }
};
template <>
struct OwnColumns<CurveRow> {
  static constexpr std::span<const RealField<CurveRow>> reals = kCurveReals;
  static constexpr std::span<const IntField<CurveRow>> ints = kCurveInts;
  static std::span<const QuantitySpec<CurvePoint>> declared() { return curve_point_quantities(); }
};
template <>
struct OwnColumns<BiaxialRow> {
  static constexpr std::span<const RealField<BiaxialRow>> reals = kBiaxialReals;
  static constexpr std::span<const IntField<BiaxialRow>> ints = {};
  static std::span<const QuantitySpec<BiaxialPoint>> declared() { return biaxial_point_quantities(); }
};

// The declared quantities a Measured of `place` keeps, reals and integers apart, in
// declaration order: Measured::reals[k] is the value of reals[k].
struct MeasuredColumns {
  std::vector<const QuantitySpec<Relaxed>*> reals, ints;
};
const MeasuredColumns& measured_columns(unsigned place);

// The values of r that a Measured of m.place keeps, into m.
void record(const Relaxed& r, Measured& m);

// What a finished protocol run gives a task's result: its final packing, the protocol's
// own results, and a row per curve point and biaxial increment.
void fill_result(const Scene& sc, const ProtocolResult& pres, TaskResult& r);

// One column of a row type: its own member, or the k-th real or integer of its Measured.
template <class Row>
struct Column {
  const char* name;
  const char* unit;
  const char* meaning;
  bool integral;
  double Row::*own_real = nullptr;
  std::int64_t Row::*own_int = nullptr;
  std::size_t k = 0;
  double& real(Row& r) const { return own_real ? r.*own_real : r.m.reals[k]; }
  std::int64_t& integer(Row& r) const { return own_int ? r.*own_int : r.m.ints[k]; }
  double real(const Row& r) const { return real(const_cast<Row&>(r)); }
  std::int64_t integer(const Row& r) const { return integer(const_cast<Row&>(r)); }
};

// Every column of a row type, in the order of the file and of the byte form: its own
// reals and integers, then its measured reals and integers.
template <class Row>
const std::vector<Column<Row>>& columns() {
  static const std::vector<Column<Row>> cols = [] {
    std::vector<Column<Row>> c;
    for (const auto& f : OwnColumns<Row>::reals) c.push_back({f.name, f.unit, f.meaning, false, f.p});
    for (const auto& f : OwnColumns<Row>::ints) c.push_back({f.name, f.unit, f.meaning, true, nullptr, f.p});
    if constexpr (requires { OwnColumns<Row>::declared(); })
      for (auto& col : c)
        for (const auto& q : OwnColumns<Row>::declared())
          if (std::string_view(q.name) == col.name) {
            col.unit = q.unit;
            col.meaning = q.meaning;
          }
    for (const auto& col : c)
      if (!col.unit || !col.meaning)
        throw std::logic_error(std::string("sweep column without a declaration: ") + col.name);
    const MeasuredColumns& m = measured_columns(Row{}.m.place);
    for (std::size_t k = 0; k < m.reals.size(); ++k)
      c.push_back({m.reals[k]->name, m.reals[k]->unit, m.reals[k]->meaning, false, nullptr, nullptr, k});
    for (std::size_t k = 0; k < m.ints.size(); ++k)
      c.push_back({m.ints[k]->name, m.ints[k]->unit, m.ints[k]->meaning, true, nullptr, nullptr, k});
    return c;
  }();
  return cols;
}

// The own columns of a row from the declared fields of the same name of p (a curve point,
// a biaxial increment, the task's phi_c).
template <class Row, class Point>
void copy_own(const Point& p, Row& row) {
  for (const auto& c : columns<Row>()) {
    if (!c.own_real && !c.own_int) continue;
    for (const auto& q : OwnColumns<Row>::declared()) {
      if (std::string_view(q.name) != c.name) continue;
      if (c.integral)
        c.integer(row) = static_cast<std::int64_t>(q.count(p));
      else
        c.real(row) = q.real(p);
    }
  }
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
