// `jamdem sweep` under mpirun (docs/sweep.md, "MPI"): rank 0 hands out tasks one at a time,
// slowest first, to whichever rank asks (dynamic load balancing), runs --workers tasks
// itself in threads, and is the only writer of the result file; every other rank runs one
// task at a time. Compiled only when CMake finds MPI (JAMDEM_HAVE_MPI).
#include <mpi.h>

#include <atomic>
#include <cstdio>
#include <exception>
#include <memory>
#include <thread>

#include "driver/sweep.hpp"
#include "driver/sweep_internal.hpp"

namespace jamdem::sweep_detail {

namespace {

constexpr int kTagRequest = 1;  // worker -> 0: give me a task (no payload)
constexpr int kTagResult = 2;   // worker -> 0: a serialised TaskResult, and give me the next
constexpr int kTagTask = 3;     // 0 -> worker: int64 task index, -1: no more

void worker_rank(const SweepPlan& plan, const SweepOptions& opt, int rank) {
  const int threads = opt.threads > 0 ? opt.threads : 1;
  MPI_Send(nullptr, 0, MPI_BYTE, 0, kTagRequest, MPI_COMM_WORLD);
  for (;;) {
    std::int64_t t = -1;
    MPI_Recv(&t, 1, MPI_INT64_T, 0, kTagTask, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (t < 0) return;
    TaskResult r = run_task(plan.tasks.at(static_cast<std::size_t>(t)), opt.backend, threads, opt.guards);
    r.worker = "rank " + std::to_string(rank);
    const std::string bytes = serialize_task(static_cast<std::size_t>(t), r);
    MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, 0, kTagResult, MPI_COMM_WORLD);
  }
}

int coordinator_rank(SweepPlan plan, SweepResult res, const SweepOptions& opt, int size) {
  Coordinator coord(std::move(plan), std::move(res), opt);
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
      if (rcs[static_cast<std::size_t>(r)] != 0) go = 2;
      else if (go == 0 && ids[static_cast<std::size_t>(r)] != ids[0]) {
        std::fprintf(stderr, "jamdem: error: rank %d planned another sweep (identity %016llx, rank 0 %016llx): "
                             "every rank must read the same sweep and scene files\n", r, ids[static_cast<std::size_t>(r)], ids[0]);
        go = 2;
      }
    if (go == 0) try {
        lock = std::make_unique<OutLock>(opt.out);
        res = initial_result(plan, opt);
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
  if (rank == 0) {
    try {
      rc = coordinator_rank(std::move(plan), std::move(res), opt, size);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "jamdem: error: %s\n", e.what());
      MPI_Abort(MPI_COMM_WORLD, 3);
    }
  } else {
    worker_rank(plan, opt, rank);
  }
  MPI_Bcast(&rc, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return rc;
}

}  // namespace jamdem::sweep_detail
