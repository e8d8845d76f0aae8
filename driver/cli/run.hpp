#pragma once
#include <optional>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/output/checkpoint.hpp"
#include "kernels/guards.hpp"

namespace jamdem {

struct RunOptions {
  std::string scene_path;  // empty: the embedded default scene
  std::vector<std::string> overrides;
  std::string backend = "auto";  // the fastest this CPU runs; every backend gives the same bits
  int threads = 1;
  std::string kernel;  // empty: the scene's run.kernel; "auto" or "general" overrides it
  // HDF5 path and PNG of the final packing; not given: output.hdf5 and output.png of the
  // scene; given empty (--out '', --png ''): none.
  std::optional<std::string> out, png;
  bool json = false;
  bool quiet = false;
  bool force = false;            // run even when dt is above the stability limit (jamdem check)
  bool overwrite = false;        // --overwrite: replace what is at an output path (docs/reliability.md)
  GuardLimits guards;            // runtime guards (kernels/guards.hpp)
  CheckpointOptions checkpoint;  // --checkpoint FILE, --every-steps K, --every-seconds T
  std::string resume;            // --resume FILE: continue the run of this checkpoint (docs/checkpoint.md)
  // --parallel-min: threaded backends run shorter ranges on one thread (the schedule only,
  // never the bits; backends/backend.hpp, BackendOptions)
  std::size_t parallel_min = BackendOptions{}.parallel_min;
};

struct RunOutcome {
  int status = 0;            // as run_command
  std::string summary_json;  // the --json line (empty unless the run finished)
  std::string state_hash;    // of the final state (empty unless the run finished)
};

// The run of `jamdem run` as a library call: with opt.checkpoint.path the state is
// checkpointed there, with opt.resume a checkpoint is continued (docs/checkpoint.md).
RunOutcome run_scene(const RunOptions& opt);

// `jamdem run`: returns the process exit status (0 ok, 2 bad input or dt above the
// stability limit, 3 run failed: a guard or an error stopped it).
int run_command(const RunOptions& opt);

}  // namespace jamdem
