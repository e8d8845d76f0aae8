#pragma once
// `jamdem sweep` (docs/sweep.md): one base scene over a grid of scene keys crossed with a
// number of samples. Each task (grid point x sample) is independent and seeded from its
// index alone; tasks run in a thread pool (or over MPI ranks, driver/sweep/sweep_mpi.cpp) and
// every finished task is written into one HDF5 result file atomically, so a sweep can be
// interrupted and resumed and its datasets do not depend on how the tasks were spread.
// Running tasks checkpoint themselves beside the file (TaskCheckpoints), so a resumed
// sweep also continues the tasks that were in flight, with the same bits.
#include <atomic>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "driver/output/quantities.hpp"
#include "driver/scene/scene.hpp"
#include "kernels/guards.hpp"

namespace jamdem {

// One [grid] axis: the scene key and its values as TOML literals (what --set takes).
struct GridAxis {
  std::string key;                    // "contact.mu"
  std::vector<std::string> literals;  // "0.40000000000000002" -> shortest round trip: "0.4"
  enum class Type { Real, Integer, Boolean, String, Other } type = Type::Real;  // column type
  std::vector<double> reals;           // Type::Real (integers given among reals too)
  std::vector<std::int64_t> integers;  // Type::Integer and Boolean (0/1)
  std::vector<std::string> strings;    // Type::String (the value), Other (the literal)
  std::size_t line = 0;                // in the sweep file
};

struct SweepSpec {
  std::string origin;      // the sweep file's name (messages)
  std::string scene;       // [sweep] scene as given ("default": the embedded scene)
  std::string scene_name;  // the scene's path as read, or "<default scene>"
  std::string scene_dir;   // absolute folder of the scene (resolves particles.file)
  std::string scene_text;  // the base scene's TOML text
  std::uint64_t samples = 1;
  std::vector<std::pair<std::string, std::string>> set;  // [set]: key, TOML literal
  std::vector<std::size_t> set_lines;
  std::vector<GridAxis> axes;

  std::size_t points() const;  // product of the axis lengths (1 without axes)
  std::size_t tasks() const { return points() * samples; }
  // The canonical sweep as TOML ([sweep], [set], [grid], values as literals): what a
  // result file records and a resume compares.
  std::string definition() const;
  // Axis levels of a grid point (row-major, last axis fastest).
  std::vector<std::size_t> levels(std::size_t point) const;
  // The --set overrides of a grid point: [set], then its grid values.
  std::vector<std::string> overrides(std::size_t point) const;
};

// Parses SWEEP.toml text; base_dir resolves [sweep] scene. Throws InputError naming the
// file, line, key and what is allowed.
SweepSpec parse_sweep(const std::string& text, const std::string& name, const std::string& base_dir = ".");
SweepSpec load_sweep_file(const std::string& path);

enum class TaskStatus { Pending, Ok, Failed };
const char* status_name(TaskStatus s);  // "pending", "ok", "failed"

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The tables of a sweep result: a task's /summary row, and its curve/ and biaxial/ rows.
enum class SweepTable { Task, Curve, Biaxial };

// The values a sweep keeps in one row of a table: those of the declared quantities that go
// to it (driver/protocol/relaxed_quantities.hpp, path_quantities.hpp), in declaration
// order, reals and integers (counts, 0/1 flags) apart; NaN and -1 until recorded, and
// where the run has no such result (E without a biaxial test). The table's columns are
// made from the same declarations, so a quantity declared for it needs no member here.
//   Task:    the run's own results, its phi_c estimate, its final packing's (kSweepTask)
//   Curve:   the fork's target and jump, its packing's (kSweepCurve)
//   Biaxial: the increment's strains and stresses, its packing's (kSweepBiaxial)
struct Measured {
  explicit Measured(SweepTable t);
  SweepTable table;
  std::vector<double> reals;
  std::vector<std::int64_t> ints;
  // The value of the quantity `name` (std::out_of_range when this table does not keep it).
  double real(std::string_view name) const;
  std::int64_t integer(std::string_view name) const;
};

struct CurveRow {  // one relaxed fork of a pressure_curve task
  Measured m{SweepTable::Curve};
};

struct BiaxialRow {  // one increment of the biaxial test (row 0: the start)
  Measured m{SweepTable::Biaxial};
};

// What one task recorded (docs/sweep.md, /summary and /tasks/<t>). Pending: NaN and -1.
struct TaskResult {
  TaskStatus status = TaskStatus::Pending;
  std::string message;  // failed: why
  std::int64_t n_particles = -1;
  std::int64_t steps = -1;       // main-path steps
  Measured m{SweepTable::Task};  // the protocol's results and the final packing's (pressure_curve: its last point)
  std::string state_hash;
  std::vector<CurveRow> curve;
  std::vector<BiaxialRow> biaxial;
  // /timing only: never compared, never part of the identity of a result. A task resumed
  // from its checkpoint counts the wall and CPU time of the runs that led to it.
  double wall_seconds = kNaN, thread_cpu_seconds = kNaN;
  std::int64_t threads = -1;
  std::string worker;
  std::int64_t resumes = -1;       // times it continued from its checkpoint (0: ran in one go)
  std::int64_t resumed_from = -1;  // the step counter the last resume continued from (-1: none)
  std::int64_t checkpoints = -1;   // checkpoints written on the way, in every run of it
};

struct SweepResult {
  SweepSpec spec;
  std::string identity;             // 16 hex digits (docs/sweep.md)
  std::vector<TaskResult> tasks;    // spec.tasks() entries, index = task
  std::vector<std::int64_t> seeds;  // per task: particles.seed (-1: particles.file)
  std::vector<std::string> sets;    // per task: its overrides, "key=value ..." (TaskInfo::set)
  std::size_t done() const;         // ok or failed
  std::size_t failed() const;
};

// A task, ready to run: its grid point, sample and scene (seed applied).
struct TaskInfo {
  std::size_t index = 0, point = 0, sample = 0;
  std::int64_t seed = -1;  // particles.seed of the task (-1: particles.file)
  std::string set;         // its overrides as "key=value key=value ..." (seed last)
  double cost = 0;         // estimated particle-steps (order of execution only)
  Scene scene;
};

// Builds and checks every task's scene (and the dt of every grid point against its stability
// limit unless force). Throws InputError.
struct SweepPlan {
  SweepSpec spec;
  std::string identity;
  std::vector<TaskInfo> tasks;
  std::size_t max_particles = 0;
};
SweepPlan plan_sweep(const SweepSpec& spec, bool force = false);

// Checkpoints of running tasks (docs/sweep.md, "Resume within a task"): task t writes
// dir/NNNNNN.h5 (t as six digits) at the pace below; a task with a checkpoint there that
// belongs to it (this sweep's identity, its index and scene, this engine) continues from
// it, else it starts over. Nothing without a dir.
struct TaskCheckpoints {
  std::string dir;                // the folder ("": no checkpoints and no resume)
  std::string identity;           // of the sweep: stored in each checkpoint, checked on resume
  std::uint64_t every_steps = 0;  // checkpoint when the step counter is a multiple of this
  double every_seconds = 0;       // or when this much wall time has passed since the last
  bool quiet = false;             // no message on resume (refusals are always reported)
  bool writes() const { return !dir.empty() && (every_steps > 0 || every_seconds > 0); }
  std::string path(std::size_t task) const;
};
// Where the task checkpoints of the result file `out` are: out + ".tasks".
std::string task_checkpoint_dir(const std::string& out);

struct SweepOptions {
  std::string out;  // result file ("" : none, results only in memory)
  int workers = 0;  // 0: the rule of docs/sweep.md
  int threads = 0;  // per task; 0: the rule
  std::string backend = "auto";
  bool quiet = false;  // no progress on stderr
  bool force = false;  // run even with dt above a grid point's stability limit
  GuardLimits guards;
  // Stop after this many tasks were recorded in this run (a batch of a longer sweep, e.g.
  // under a scheduler's time limit): nothing more is handed out, tasks in flight are dropped
  // (their checkpoints kept), exit status 4. 0: off.
  std::size_t stop_after = 0;
  int mpi_local_workers = 1;  // MPI: tasks rank 0 runs itself (--workers under mpirun)
  // Checkpoints of running tasks, in task_checkpoint_dir(out) (none without out); both
  // 0: none written (those there are still resumed from).
  double checkpoint_every_seconds = 60;
  std::uint64_t checkpoint_every_steps = 0;
};

// Runs the tasks still pending (all, or those opt.out lacks when it holds this sweep) and
// returns every task's result. Throws InputError on a bad sweep or when opt.out holds a
// different sweep; a failing task is a result with status Failed.
SweepResult run_sweep(const SweepSpec& spec, const SweepOptions& opt);

// Tasks of the sweep not yet recorded in the result file out, by the sweep's own resume
// rule (all of them when out does not exist; throws InputError when out holds another sweep).
std::vector<std::size_t> pending_tasks(const SweepPlan& plan, const std::string& out);

// One task on the calling thread (threads: of its backend); with ck.dir it continues from
// its checkpoint there (else starts over) and, with a pace, writes checkpoints. A
// checkpoint that cannot be written does not fail the task: it goes on without (from its
// last checkpoint). Stopped by a stop request (driver/run/stop.hpp): a result with status
// Pending, its checkpoints kept.
// live: counts the particle-steps the task runs, as it runs them (none: not counted).
TaskResult run_task(const TaskInfo& task, const std::string& backend, int threads, const GuardLimits& guards,
                    const TaskCheckpoints& ck = {}, std::atomic<std::uint64_t>* live = nullptr);

// The result file (docs/sweep.md). write_sweep_h5 writes path.tmp, fsyncs it and renames it
// over path. read_sweep_h5 throws InputError when path is not a sweep result file.
void write_sweep_h5(const std::string& path, const SweepResult& r);
SweepResult read_sweep_h5(const std::string& path);
// Every dataset of an HDF5 file outside `/timing`: path -> raw contents (strings as their
// bytes). Two sweep files are the same result when these maps are equal.
std::map<std::string, std::string> h5_dataset_contents(const std::string& path,
                                                       const std::string& skip_prefix = "/timing");

// Byte serialisation of a result (MPI messages); deserialize throws on a malformed buffer.
std::string serialize_task(std::size_t index, const TaskResult& r);
std::size_t deserialize_task(const std::string& bytes, TaskResult& r);

// `jamdem sweep`: exit status 0 all tasks ok, 2 bad input or a refused resume, 3 some task
// failed (the file is complete), 4 stopped by stop_after or a stop request.
int sweep_command(const std::string& path, const SweepOptions& opt);

}  // namespace jamdem
