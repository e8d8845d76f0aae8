// One task of a sweep on the calling thread: its checkpoints (written at the sweep's pace,
// resumed when they belong to the task), its run through the one step loop or the
// protocol, and its result; a checkpoint that cannot be written or read never fails the
// task (it goes on without, or starts over).
#include <chrono>
#include <exception>
#include <memory>
#include <optional>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "driver/output/checkpoint.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep_internal.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace fs = std::filesystem;
using namespace sweep_detail;

std::string task_checkpoint_dir(const std::string& out) { return out + ".tasks"; }

std::string TaskCheckpoints::path(std::size_t task) const {
  char name[32];
  std::snprintf(name, sizeof name, "%06zu.h5", task);
  return (fs::path(dir) / name).string();
}

namespace {

// What a task checkpoint carries besides the state of its run (Checkpointer::set_extra):
// whose it is, and what the runs that led to it did and took (/timing).
struct TaskMark {
  std::string identity;
  std::uint64_t task = 0, resumes = 0, checkpoints = 0;
  std::int64_t resumed_from = -1;
  double wall_seconds = 0, cpu_seconds = 0;
};

void io(Archive& a, TaskMark& m) {
  a.push("sweep_task");
  a.text("identity", m.identity);
  a.u64("task", m.task);
  a.u64("resumes", m.resumes);
  a.val("resumed_from", m.resumed_from);
  a.u64("checkpoints", m.checkpoints);
  a.f64("wall_seconds", m.wall_seconds);
  a.f64("cpu_seconds", m.cpu_seconds);
  a.pop();
}

void task_note(const TaskInfo& task, const std::string& what) {
  std::fprintf(stderr, "jamdem sweep: task %zu: %s\n", task.index, what.c_str());
}

// Loads the task's checkpoint (its .prev when it is refused) into sys, ts and bag (which a
// protocol resumes from) when there is one that belongs to this task: this sweep's
// identity, the task's index and resolved scene, this engine. False, with the reason on
// stderr when there was a checkpoint, to start the task over.
bool load_task_checkpoint(const TaskInfo& task, const TaskCheckpoints& ck, System& sys, TimeSeries& ts, Bag& bag,
                          TaskMark& mark, std::uint64_t& counter) {
  const std::string path = ck.path(task.index);
  if (!fs::exists(path) && !fs::exists(previous_checkpoint(path))) return false;
  std::string used = path;
  try {
    bag = read_checkpoint(path, &used);
    const CheckpointHeader h = checkpoint_header(bag);
    TaskMark m;
    Archive a(bag, true);
    io(a, m);  // absent: not the checkpoint of a sweep task
    if (m.identity != ck.identity)
      throw CheckpointError(used + " belongs to another sweep (identity " + m.identity + ", this one " + ck.identity +
                            ")");
    if (m.task != task.index) throw CheckpointError(used + " belongs to task " + std::to_string(m.task));
    if (h.engine != "jamdem " JAMDEM_VERSION)
      throw CheckpointError(used + " was written by " + h.engine + ", this is jamdem " JAMDEM_VERSION);
    if (without_comment_lines(h.scene_toml) != without_comment_lines(task.scene.resolved_toml()))
      throw CheckpointError(used + " holds another scene than the task's");
    io_run_state(a, sys, ts);
    mark = m;
    counter = h.counter;
  } catch (const CheckpointError& e) {
    task_note(task, std::string("checkpoint not used: ") + e.what() + "; the task starts over");
    sys = System();
    ts = TimeSeries();
    return false;
  }
  ++mark.resumes;
  mark.resumed_from = static_cast<std::int64_t>(counter);
  if (!ck.quiet)
    task_note(task, "resumes from its checkpoint " + used + " at step counter " + std::to_string(counter) +
                        " (resume " + std::to_string(mark.resumes) + ")");
  return true;
}

// One run of a task: from its checkpoint when resume finds one, else from the start.
// Throws CheckpointError (a checkpoint not written, or one that cannot be loaded).
// A task's time, over the runs that led to its result (the earlier ones from its mark).
struct TaskClock {
  const TaskMark& mark;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double c0 = thread_cpu_seconds();
  double wall() const {
    return mark.wall_seconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  double cpu() const { return mark.cpu_seconds + (thread_cpu_seconds() - c0); }
};

// The task's checkpointer at the sweep's pace (none without one); each checkpoint carries
// the task's mark, with the checkpoints and the time so far.
std::unique_ptr<Checkpointer> task_checkpointer(const TaskInfo& task, const TaskCheckpoints& ck,
                                                const std::string& backend, const TaskMark& mark,
                                                const TaskClock& clock, std::optional<std::uint64_t> resumed_at) {
  if (!ck.writes()) return nullptr;
  CheckpointOptions co;
  co.path = ck.path(task.index);
  co.every_steps = ck.every_steps;
  co.every_seconds = ck.every_seconds;
  auto cp = std::make_unique<Checkpointer>(co, task.scene.resolved_toml(), backend);
  if (resumed_at) cp->resumed_at(*resumed_at);
  cp->set_extra([&mark, &clock, c = cp.get()](Archive& a) {
    TaskMark m = mark;
    m.checkpoints = mark.checkpoints + c->written() + 1;
    m.wall_seconds = clock.wall();
    m.cpu_seconds = clock.cpu();
    io(a, m);
  });
  return cp;
}

// The task's steps: a plain run through the step loop (no samples: a task keeps its
// measurements, not a time series), or the protocol. Throws GuardStop, Interrupted and
// what a run throws.
ProtocolResult run_steps(const Scene& sc, System& sys, TimeSeries& ts, Backend& backend, RunGuard& guard,
                         Checkpointer* cp, Bag* resume, std::atomic<std::uint64_t>* live) {
  ProtocolResult pres;
  if (sc.protocol.kind != Scene::Kind::Run) {
    Scene task = sc;
    task.packings = Scene::Packings::None;  // a task keeps its measurements, not its states
    return run_protocol(task, sys, backend, ts, sc.sample_interval(), false, &guard, cp, resume, nullptr, live);
  }
  if (!resume) {
    backend.rebuild(sys);
    if (auto f = guard.check(sys)) throw GuardStop(*f);
  }
  StepHooks hooks;
  hooks.guard = &guard;
  hooks.checkpoints = cp;
  hooks.save = [&](Archive& a) { io_run_state(a, sys, ts); };
  hooks.sample_every = sc.sample_interval();
  hooks.dt = sc.dt;
  hooks.particle_steps = live;
  StepLoop loop(backend, std::move(hooks), sys.step);
  loop.run_until(sys, sc.steps);
  pres.steps_total = sc.steps;
  return pres;
}

// A task that stopped before its end: pending (a stop request; its checkpoints kept) or
// failed, keeping only what says where it stopped. Rethrows CheckpointError (run_task
// retries without what failed).
TaskResult stopped_task(std::exception_ptr error, const TaskResult& partial, const System& sys) {
  TaskResult f;
  f.threads = partial.threads;
  try {
    std::rethrow_exception(error);
  } catch (const Interrupted& e) {
    f.status = TaskStatus::Pending;
    f.message = std::string("interrupted by ") + e.signal_name();
    return f;
  } catch (const CheckpointError&) {
    throw;
  } catch (const GuardStop& g) {
    f.message = "guard (" + g.failure.kind + "): " + g.what();
  } catch (const std::exception& e) {
    f.message = e.what();
  }
  f.status = TaskStatus::Failed;
  f.n_particles = partial.n_particles;
  f.steps = static_cast<std::int64_t>(sys.step);
  return f;
}

// One run of a task: from its checkpoint when resume finds one, else from the start.
// Throws CheckpointError (a checkpoint not written, or one that cannot be loaded).
TaskResult run_task_once(const TaskInfo& task, const std::string& backend_name, int threads, const GuardLimits& guards,
                         const TaskCheckpoints& ck, bool resume, std::atomic<std::uint64_t>* live) {
  const Scene& sc = task.scene;
  TaskResult r;
  r.threads = threads;
  System sys;
  TaskMark mark;
  mark.identity = ck.identity;
  mark.task = task.index;
  const TaskClock clock{mark};
  std::unique_ptr<Checkpointer> cp;
  try {
    auto backend = make_backend(backend_name, threads);
    TimeSeries ts;
    Bag bag;
    std::uint64_t counter = 0;
    const bool resumed = resume && load_task_checkpoint(task, ck, sys, ts, bag, mark, counter);
    if (!resumed) build_system(sc, sys);
    r.n_particles = static_cast<std::int64_t>(sys.p.n);
    cp = task_checkpointer(task, ck, backend->name(), mark, clock,
                           resumed ? std::optional<std::uint64_t>(counter) : std::nullopt);
    RunGuard guard(guards, sc.sample_interval(), sc.steps);
    const ProtocolResult pres = run_steps(sc, sys, ts, *backend, guard, cp.get(), resumed ? &bag : nullptr, live);
    if (auto f = check_guards(sys, guards)) throw GuardStop(*f);
    fill_result(pres, r);
    r.steps = static_cast<std::int64_t>(sys.step);
    r.state_hash = hash_hex(state_hash(sys));
    r.status = TaskStatus::Ok;
  } catch (...) {
    r = stopped_task(std::current_exception(), r, sys);
  }
  r.resumes = static_cast<std::int64_t>(mark.resumes);
  r.resumed_from = mark.resumed_from;
  r.checkpoints = static_cast<std::int64_t>(mark.checkpoints + (cp ? cp->written() : 0));
  r.wall_seconds = clock.wall();
  r.thread_cpu_seconds = clock.cpu();
  return r;
}

}  // namespace

TaskResult run_task(const TaskInfo& task, const std::string& backend_name, int threads, const GuardLimits& guards,
                    const TaskCheckpoints& ck_in, std::atomic<std::uint64_t>* live) {
  TaskCheckpoints ck = ck_in;
  bool resume = !ck.dir.empty();
  // Each retry turns off what failed, so this ends: writes after a write failure, the
  // resume after a checkpoint that passed its checks but could not be loaded.
  for (;;) {
    try {
      return run_task_once(task, backend_name, threads, guards, ck, resume, live);
    } catch (const CheckpointWriteError& e) {
      task_note(task, std::string(e.what()) +
                          "; the task goes on without writing checkpoints, from its last one if "
                          "there is one");
      ck.every_steps = 0;
      ck.every_seconds = 0;
    } catch (const CheckpointError& e) {
      task_note(task, std::string("checkpoint not used: ") + e.what() + "; the task starts over");
      resume = false;
    }
  }
}

}  // namespace jamdem
