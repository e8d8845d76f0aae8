#include "driver/scene/memory.hpp"
#include "driver/sweep/sweep.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <stdexcept>
#include <sstream>
#include <thread>
#include <toml.hpp>

#include "backends/backend.hpp"
#include "driver/scene/check.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep_internal.hpp"
#include "driver/base/toml_text.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace fs = std::filesystem;
using namespace sweep_detail;

const char* status_name(TaskStatus s) {
  switch (s) {
    case TaskStatus::Ok:
      return "ok";
    case TaskStatus::Failed:
      return "failed";
    default:
      return "pending";
  }
}

std::size_t SweepResult::done() const {
  return static_cast<std::size_t>(
      std::count_if(tasks.begin(), tasks.end(), [](const TaskResult& t) { return t.status != TaskStatus::Pending; }));
}
std::size_t SweepResult::failed() const {
  return static_cast<std::size_t>(
      std::count_if(tasks.begin(), tasks.end(), [](const TaskResult& t) { return t.status == TaskStatus::Failed; }));
}

namespace sweep_detail {

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace sweep_detail

// ---------------------------------------------------------------------------------------
// Coordinator, workers

namespace sweep_detail {

Coordinator::Coordinator(SweepPlan plan, SweepResult res, const SweepOptions& opt, TaskCheckpoints ck)
    : plan_(std::move(plan)), res_(std::move(res)), opt_(opt), ck_(std::move(ck)) {
  remove_stale_checkpoints();
  for (std::size_t t = 0; t < res_.tasks.size(); ++t)
    if (res_.tasks[t].status == TaskStatus::Pending) {
      order_.push_back(t);
      cost_total_ += plan_.tasks[t].cost;
    }
  std::stable_sort(order_.begin(), order_.end(),
                   [&](std::size_t a, std::size_t b) { return plan_.tasks[a].cost > plan_.tasks[b].cost; });
  t0_ = last_report_ = std::chrono::steady_clock::now();
}

std::optional<std::size_t> Coordinator::next() {
  std::lock_guard<std::mutex> lk(mu_);
  if (stopped_ || handed_ == order_.size()) return std::nullopt;
  ++running_;
  return order_[handed_++];
}

bool Coordinator::stopped() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stopped_;
}

void Coordinator::complete(std::size_t task, TaskResult r) {
  std::lock_guard<std::mutex> lk(mu_);
  --running_;
  if (stopped_) return;                   // interrupted: a task in flight is lost, as it would be
  if (r.status == TaskStatus::Pending) {  // a stop request interrupted the task
    stopped_ = true;
    return;
  }
  cost_done_ += plan_.tasks[task].cost;
  const std::int64_t steps_total = r.m.integer("steps_total");
  if (steps_total > 0 && r.n_particles > 0)
    particle_steps_ += static_cast<double>(steps_total) * static_cast<double>(r.n_particles);
  res_.tasks[task] = std::move(r);
  ++recorded_;
  write_locked();
  if (!ck_.dir.empty()) remove_checkpoint(ck_.path(task));  // the result is on disk: no longer needed
  if (opt_.stop_after > 0 && recorded_ >= opt_.stop_after) stopped_ = true;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_report_ >= std::chrono::seconds(5)) progress_locked(false);
}

void Coordinator::tick() {
  std::lock_guard<std::mutex> lk(mu_);
  if (std::chrono::steady_clock::now() - last_report_ >= std::chrono::seconds(5)) progress_locked(false);
}

void Coordinator::finish() {
  std::lock_guard<std::mutex> lk(mu_);
  if (!written_) write_locked();
  std::error_code ec;
  if (!ck_.dir.empty() && fs::is_empty(ck_.dir, ec) && !ec) fs::remove(ck_.dir, ec);
  progress_locked(true);
}

// Checkpoints left beside tasks that are done (a kill between the result's write and the
// removal) and files of this naming beyond the sweep's tasks.
void Coordinator::remove_stale_checkpoints() {
  std::error_code ec;
  if (ck_.dir.empty() || !fs::is_directory(ck_.dir, ec)) return;
  std::vector<std::size_t> stale;
  for (const auto& e : fs::directory_iterator(ck_.dir, ec)) {
    const std::string name = e.path().filename().string();
    std::size_t task = 0;
    const auto [end, err] = std::from_chars(name.data(), name.data() + name.size(), task);
    if (err != std::errc() || end - name.data() < 6 || std::string(end).rfind(".h5", 0) != 0) continue;
    if (task >= res_.tasks.size() || res_.tasks[task].status != TaskStatus::Pending) stale.push_back(task);
  }
  for (const std::size_t t : stale) remove_checkpoint(ck_.path(t));
}

void Coordinator::write_locked() {
  if (opt_.out.empty()) return;
  write_sweep_h5(opt_.out, res_);
  written_ = true;
}

void Coordinator::progress_locked(bool final) {
  last_report_ = std::chrono::steady_clock::now();
  if (opt_.quiet) return;
  const double el = std::chrono::duration<double>(last_report_ - t0_).count();
  const std::size_t done = res_.done(), failed = res_.failed();
  std::string line = "jamdem sweep: " + std::to_string(done) + "/" + std::to_string(res_.tasks.size()) + " tasks";
  if (failed) line += " (" + std::to_string(failed) + " failed)";
  if (!final) line += ", " + std::to_string(running_) + " running";
  // the rate of what this process ran, counted as it runs (particle_steps_, the finished
  // tasks' own counts, would read 0 until the first task ends)
  const double live = static_cast<double>(live_.load(std::memory_order_relaxed));
  char b[96];
  std::snprintf(b, sizeof b, ", %.2f M particle-steps/s", el > 0 ? std::max(live, particle_steps_) / el / 1e6 : 0.0);
  line += b;
  if (final) {
    line += ", " + fmt_seconds(el);
    if (stopped_) line += " (stopped after " + std::to_string(recorded_) + " tasks)";
  } else {
    const double left = cost_total_ - cost_done_;
    if (cost_done_ > 0)
      line += ", ETA " + fmt_seconds(el * left / cost_done_);
    else if (live > 0)  // no task done yet: the planned particle-steps at the rate so far, a rough guess
      line += ", ETA ~" + fmt_seconds(el * std::max(0.0, cost_total_ - live) / live) + " (planned steps)";
    else
      line += ", ETA unknown";
  }
  std::fprintf(stderr, "%s\n", line.c_str());
}

WorkerPool::WorkerPool(Coordinator& coord, int workers, int threads, const SweepOptions& opt,
                       const std::string& prefix) {
  for (int w = 0; w < workers; ++w)
    pool_.emplace_back([&coord, &opt, this, w, threads, prefix] {
      try {
        while (auto t = coord.next()) {
          TaskResult r = run_task(coord.plan().tasks[*t], opt.backend, threads, opt.guards, coord.checkpoints(),
                                  coord.live_particle_steps());
          r.worker = prefix + " " + std::to_string(w);
          coord.complete(*t, std::move(r));
        }
      } catch (...) {
        std::lock_guard<std::mutex> lk(error_mu_);
        if (!error_) error_ = std::current_exception();
      }
      ++finished_;
    });
}

WorkerPool::~WorkerPool() {
  for (auto& t : pool_)
    if (t.joinable()) t.join();
}

void WorkerPool::join() {
  for (auto& t : pool_)
    if (t.joinable()) t.join();
  if (error_) std::rethrow_exception(error_);
}

OutLock::OutLock(const std::string& out) {
  if (out.empty()) return;
  try {
    lock_ = std::make_unique<FileLock>(out, "another jamdem sweep");
  } catch (const std::runtime_error& e) {
    throw InputError(std::string(e.what()) + " (--out)");
  }
}

SweepResult initial_result(const SweepPlan& plan, const SweepOptions& opt) {
  SweepResult res;
  res.spec = plan.spec;
  res.identity = plan.identity;
  res.tasks.resize(plan.tasks.size());
  for (const TaskInfo& t : plan.tasks) {
    res.seeds.push_back(t.seed);
    res.sets.push_back(t.set);
  }
  if (opt.out.empty()) return res;
  std::error_code ec;
  fs::remove(opt.out + ".tmp", ec);  // a write cut short; the file itself is whole
  if (!fs::exists(opt.out)) return res;
  SweepResult old = read_sweep_h5(opt.out);
  if (old.identity != plan.identity) {
    const std::string a = old.spec.definition(), b = plan.spec.definition();
    std::string what;
    if (a == b) {
      what = "the definitions are the same, but the resolved scenes differ (the base scene " + plan.spec.scene_name +
             " or the engine's defaults changed since the file was written)";
    } else {
      std::istringstream ia(a), ib(b);
      std::string la, lb;
      for (int line = 1;; ++line) {
        const bool ga = static_cast<bool>(std::getline(ia, la)), gb = static_cast<bool>(std::getline(ib, lb));
        if (!ga) la = "(end)";
        if (!gb) lb = "(end)";
        if (la != lb || (!ga && !gb)) {
          what =
              "line " + std::to_string(line) + " of the definition: the file has `" + la + "`, this sweep `" + lb + "`";
          break;
        }
      }
    }
    throw InputError(opt.out + " holds a different sweep (identity " + old.identity + ", this one " + plan.identity +
                     "): " + what + "; give another --out or remove the file to start again");
  }
  for (std::size_t t = 0; t < res.tasks.size(); ++t) res.tasks[t] = std::move(old.tasks[t]);
  return res;
}

TaskCheckpoints checkpoint_pace(const SweepPlan& plan, const SweepOptions& opt) {
  TaskCheckpoints ck;
  ck.identity = plan.identity;
  ck.every_steps = opt.checkpoint_every_steps;
  ck.every_seconds = opt.checkpoint_every_seconds > 0 ? opt.checkpoint_every_seconds : 0;
  ck.quiet = opt.quiet;
  return ck;
}

TaskCheckpoints task_checkpoints(const SweepPlan& plan, const SweepOptions& opt) {
  TaskCheckpoints ck = checkpoint_pace(plan, opt);
  if (opt.out.empty()) return ck;
  ck.dir = fs::absolute(task_checkpoint_dir(opt.out)).lexically_normal().string();
  if (!ck.writes()) return ck;
  std::error_code ec;
  fs::create_directories(ck.dir, ec);
  if (ec || ::access(ck.dir.c_str(), W_OK | X_OK) != 0) {
    std::fprintf(stderr, "jamdem sweep: warning: cannot write task checkpoints in %s (%s): tasks run without them\n",
                 ck.dir.c_str(), ec ? ec.message().c_str() : std::strerror(errno));
    ck.every_steps = 0;
    ck.every_seconds = 0;
  }
  return ck;
}

void choose_workers(const SweepPlan& plan, std::size_t pending, const SweepOptions& opt, int& workers, int& threads) {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const bool large = plan.max_particles >= 50000;
  if (opt.workers > 0)
    workers = opt.workers;
  else if (large)
    workers = 1;
  else
    workers = std::max(1, std::min(cores, static_cast<int>(std::max<std::size_t>(pending, 1))));
  if (opt.threads > 0)
    threads = opt.threads;
  else if (large && opt.workers <= 0)
    threads = cores;
  else
    threads = std::max(1, cores / workers);
}

}  // namespace sweep_detail

SweepResult run_sweep(const SweepSpec& spec, const SweepOptions& opt) {
  SweepPlan plan = plan_sweep(spec, opt.force);
  const OutLock lock(opt.out);
  SweepResult res = initial_result(plan, opt);
  int workers = 1, threads = 1;
  const std::size_t pending = res.tasks.size() - res.done();
  choose_workers(plan, pending, opt, workers, threads);
  make_backend(opt.backend, threads);  // a bad backend or thread count: an error now, not per task
  TaskCheckpoints ck = task_checkpoints(plan, opt);
  // The largest task, run by every worker at once, must fit before any starts.
  const TaskInfo* largest = nullptr;
  double most = -1;
  for (const TaskInfo& t : plan.tasks)
    if (const double b = memory_need(t.scene, true).bytes(); b > most) {
      most = b;
      largest = &t;
    }
  if (largest) check_memory(largest->scene, !ck.dir.empty(), workers);
  Coordinator coord(std::move(plan), std::move(res), opt, std::move(ck));
  WorkerPool pool(coord, workers, threads, opt, "thread");
  while (pool.running()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    coord.tick();
  }
  pool.join();
  coord.finish();
  return coord.take();
}

// ---------------------------------------------------------------------------------------
// `jamdem sweep`

namespace {

int mpi_world_size_from_env() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"})
    if (const char* e = std::getenv(v)) return std::atoi(e);
  return 0;
}

}  // namespace

int sweep_command(const std::string& path, const SweepOptions& opt_in) {
  SweepOptions opt = opt_in;
  SweepResult res;
  try {
    const SweepSpec spec = load_sweep_file(path);
    if (opt.out.empty()) opt.out = fs::path(path).stem().string() + ".h5";
    if (mpi_world_size_from_env() > 0) {
#ifdef JAMDEM_HAVE_MPI
      return sweep_mpi_command(spec, opt);
#else
      if (mpi_world_size_from_env() > 1)
        throw InputError(
            "jamdem was built without MPI (install libopenmpi-dev and rebuild): under mpirun every "
            "rank would run the whole sweep; run `jamdem sweep` without mpirun");
#endif
    }
    res = run_sweep(spec, opt);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    // bad input (the sweep, a scene, a backend name) is 2; a failure while running is 3
    const bool input = dynamic_cast<const InputError*>(&e) || dynamic_cast<const std::invalid_argument*>(&e);
    return input ? 2 : 3;
  }
  return sweep_exit_status(res, opt);
}

namespace sweep_detail {

// The results by grid point: its axis values, the tasks that ended ok, and the mean and
// sample SD over them of the main results the tasks have (columns no task has are left out).
void print_result_table(const SweepResult& res) {
  const SweepSpec& spec = res.spec;
  const std::size_t samples = std::max<std::uint64_t>(1, spec.samples);
  std::vector<std::string> cols;
  for (const char* c : {"phi", "pressure", "z", "z_no_rattlers", "phi_c_fit", "E", "nu"}) {
    bool any = false;
    for (const auto& t : res.tasks) try {
        any = any || (t.status == TaskStatus::Ok && std::isfinite(t.m.real(c)));
      } catch (const std::out_of_range&) {
        break;  // not a column of the task table
      }
    if (any) cols.push_back(c);
  }
  std::printf("\nresults by grid point (mean +- SD over the tasks that ended ok; %zu sample%s per point):\n", samples,
              samples == 1 ? "" : "s");
  std::string head = "  ";
  for (const auto& a : spec.axes) head += a.key + "  ";
  std::printf("%s%-7s", head.c_str(), "ok");
  for (const auto& c : cols) std::printf("  %-21s", c.c_str());
  std::printf("\n");
  for (std::size_t p = 0; p < spec.points(); ++p) {
    const auto lv = spec.levels(p);
    std::printf("  ");
    for (std::size_t a = 0; a < spec.axes.size(); ++a)
      std::printf("%-*s  ", static_cast<int>(spec.axes[a].key.size()), spec.axes[a].literals[lv[a]].c_str());
    std::vector<const TaskResult*> ok;
    for (std::size_t s = 0; s < samples && p * samples + s < res.tasks.size(); ++s)
      if (res.tasks[p * samples + s].status == TaskStatus::Ok) ok.push_back(&res.tasks[p * samples + s]);
    std::printf("%-7s", (std::to_string(ok.size()) + "/" + std::to_string(samples)).c_str());
    for (const auto& c : cols) {
      std::vector<double> v;
      for (const TaskResult* t : ok)
        if (std::isfinite(t->m.real(c))) v.push_back(t->m.real(c));
      char cell[64] = "-";
      if (!v.empty()) {
        double mean = 0, ss = 0;
        for (double x : v) mean += x;
        mean /= static_cast<double>(v.size());
        for (double x : v) ss += (x - mean) * (x - mean);
        if (v.size() > 1)
          std::snprintf(cell, sizeof cell, "%.5g +- %.2g", mean, std::sqrt(ss / static_cast<double>(v.size() - 1)));
        else
          std::snprintf(cell, sizeof cell, "%.5g", mean);
      }
      std::printf("  %-21s", cell);
    }
    std::printf("\n");
  }
}

int sweep_exit_status(const SweepResult& res, const SweepOptions& opt) {
  const std::size_t done = res.done(), failed = res.failed();
  if (!opt.quiet) {
    if (done > failed) print_result_table(res);
    std::printf("jamdem sweep: %s: %zu of %zu tasks done (%zu ok, %zu failed), identity %s\n", opt.out.c_str(), done,
                res.tasks.size(), done - failed, failed, res.identity.c_str());
    for (std::size_t t = 0; t < res.tasks.size(); ++t)
      if (res.tasks[t].status == TaskStatus::Failed)
        std::printf("  task %zu failed: %s\n", t, res.tasks[t].message.c_str());
  }
  if (done < res.tasks.size()) return code(Exit::Incomplete);
  return failed > 0 ? code(Exit::Failed) : code(Exit::Done);
}

}  // namespace sweep_detail

std::vector<std::size_t> pending_tasks(const SweepPlan& plan, const std::string& out) {
  SweepOptions so;
  so.out = out;
  const SweepResult r = sweep_detail::initial_result(plan, so);
  std::vector<std::size_t> todo;
  for (std::size_t t = 0; t < r.tasks.size(); ++t)
    if (r.tasks[t].status == TaskStatus::Pending) todo.push_back(t);
  return todo;
}

}  // namespace jamdem
