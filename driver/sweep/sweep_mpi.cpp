// `jamdem sweep` under mpirun (docs/sweep.md, "MPI"): rank 0 hands out tasks one at a time,
// slowest first, to whichever rank asks (dynamic load balancing), runs --workers tasks
// itself in threads, and is the only writer of the result file; every other rank runs one
// task at a time. Compiled only when CMake finds MPI (JAMDEM_HAVE_MPI).
#include <mpi.h>

#include <atomic>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <thread>
#include <unistd.h>

#include "driver/sweep/sweep.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem::sweep_detail {

namespace {

constexpr int kTagRequest = 1;  // worker -> 0: give me a task (no payload)
constexpr int kTagResult = 2;   // worker -> 0: a serialised TaskResult, and give me the next
constexpr int kTagTask = 3;     // 0 -> worker: int64 task index, -1: no more

// A worker's task checkpoints: in rank 0's folder (dir, absolute), which must be the same
// folder on every node (a shared file system) for a task to resume on another rank.
TaskCheckpoints worker_checkpoints(const SweepPlan& plan, const SweepOptions& opt, const std::string& dir, int rank) {
  TaskCheckpoints ck = checkpoint_pace(plan, opt);
  if (dir.empty()) return ck;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    if (ck.writes())
      std::fprintf(stderr,
                   "jamdem sweep: warning (rank %d): the task checkpoint folder %s of rank 0 is not here (not "
                   "a shared file system?): this rank's tasks run without checkpoints\n",
                   rank, dir.c_str());
    return ck;
  }
  ck.dir = dir;
  if (ck.writes() && ::access(dir.c_str(), W_OK | X_OK) != 0) {
    std::fprintf(stderr,
                 "jamdem sweep: warning (rank %d): cannot write task checkpoints in %s: this rank's tasks "
                 "run without writing them\n",
                 rank, dir.c_str());
    ck.every_steps = 0;
    ck.every_seconds = 0;
  }
  return ck;
}

void worker_rank(const SweepPlan& plan, const SweepOptions& opt, int rank, const TaskCheckpoints& ck) {
  const int threads = opt.threads > 0 ? opt.threads : 1;
  MPI_Send(nullptr, 0, MPI_BYTE, 0, kTagRequest, MPI_COMM_WORLD);
  for (;;) {
    std::int64_t t = -1;
    MPI_Recv(&t, 1, MPI_INT64_T, 0, kTagTask, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (t < 0) return;
    TaskResult r = run_task(plan.tasks.at(static_cast<std::size_t>(t)), opt.backend, threads, opt.guards, ck);
    r.worker = "rank " + std::to_string(rank);
    const std::string bytes = serialize_task(static_cast<std::size_t>(t), r);
    MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, 0, kTagResult, MPI_COMM_WORLD);
  }
}

int coordinator_rank(SweepPlan plan, SweepResult res, const SweepOptions& opt, int size, TaskCheckpoints ck) {
  Coordinator coord(std::move(plan), std::move(res), opt, std::move(ck));
  const int threads = opt.threads > 0 ? opt.threads : 1;
  WorkerPool pool(coord, std::max(0, opt.mpi_local_workers), threads, opt, "rank 0 thread");
  int active = size - 1;
  std::string buf;
  while (active > 0 || pool.running()) {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    if (!flag) {  // poll gently: rank 0 shares its core with a worker
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      coord.tick();
      continue;
    }
    int count = 0;
    MPI_Get_count(&st, MPI_BYTE, &count);
    buf.resize(static_cast<std::size_t>(count));
    MPI_Recv(buf.data(), count, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (st.MPI_TAG == kTagResult) {
      TaskResult r;
      const std::size_t t = deserialize_task(buf, r);
      coord.complete(t, std::move(r));
    }
    const auto next = coord.next();
    const std::int64_t t = next ? static_cast<std::int64_t>(*next) : -1;
    MPI_Send(&t, 1, MPI_INT64_T, st.MPI_SOURCE, kTagTask, MPI_COMM_WORLD);
    if (t < 0) --active;
  }
  pool.join();
  coord.finish();
  return sweep_exit_status(coord.take(), opt);
}

}  // namespace

int sweep_mpi_command(const SweepSpec& spec, const SweepOptions& opt) {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);

  // Every rank plans the sweep itself; rank 0 checks that they all agree on its identity.
  SweepPlan plan;
  SweepResult res;
  std::unique_ptr<OutLock> lock;  // rank 0, the writer
  TaskCheckpoints ck;             // rank 0: its folder made before the workers look for it
  int rc = 0;
  try {
    plan = plan_sweep(spec, opt.force);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "jamdem: error (rank %d): %s\n", rank, e.what());
    rc = 2;
  }
  unsigned long long id = rc == 0 ? std::stoull(plan.identity, nullptr, 16) : 0;
  std::vector<unsigned long long> ids(static_cast<std::size_t>(size));
  std::vector<int> rcs(static_cast<std::size_t>(size));
  MPI_Gather(&id, 1, MPI_UNSIGNED_LONG_LONG, ids.data(), 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
  MPI_Gather(&rc, 1, MPI_INT, rcs.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  int go = 0;
  if (rank == 0) {
    for (int r = 0; r < size; ++r)
      if (rcs[static_cast<std::size_t>(r)] != 0)
        go = 2;
      else if (go == 0 && ids[static_cast<std::size_t>(r)] != ids[0]) {
        std::fprintf(stderr,
                     "jamdem: error: rank %d planned another sweep (identity %016llx, rank 0 %016llx): "
                     "every rank must read the same sweep and scene files\n",
                     r, ids[static_cast<std::size_t>(r)], ids[0]);
        go = 2;
      }
    if (go == 0) try {
        lock = std::make_unique<OutLock>(opt.out);
        res = initial_result(plan, opt);
        ck = task_checkpoints(plan, opt);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "jamdem: error: %s\n", e.what());
        go = 2;
      }
  }
  MPI_Bcast(&go, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (go != 0) {
    MPI_Finalize();
    return go;
  }
  // Every rank uses rank 0's checkpoint folder (an absolute path), so that rank 0, which
  // removes a task's checkpoint once its result is written, and the rank that runs the
  // task agree on it.
  std::string dir = rank == 0 ? ck.dir : std::string();
  std::uint64_t len = dir.size();
  MPI_Bcast(&len, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  dir.resize(static_cast<std::size_t>(len));
  MPI_Bcast(dir.data(), static_cast<int>(len), MPI_CHAR, 0, MPI_COMM_WORLD);
  if (rank == 0) {
    try {
      rc = coordinator_rank(std::move(plan), std::move(res), opt, size, std::move(ck));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "jamdem: error: %s\n", e.what());
      MPI_Abort(MPI_COMM_WORLD, 3);
    }
  } else {
    worker_rank(plan, opt, rank, worker_checkpoints(plan, opt, dir, rank));
  }
  MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return rc;
}

}  // namespace jamdem::sweep_detail
