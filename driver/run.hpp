#pragma once
#include <string>
#include <vector>

#include "kernels/guards.hpp"

namespace jamdem {

struct RunOptions {
  std::string scene_path;  // empty: the embedded default scene
  std::vector<std::string> overrides;
  std::string backend = "scalar";
  int threads = 1;
  std::string out;  // HDF5 path, empty: none
  bool json = false;
  bool quiet = false;
  bool force = false;   // run even when dt is above the stability limit (jamdem check)
  GuardLimits guards;   // runtime guards (kernels/guards.hpp)
};

// `jamdem run`: returns the process exit status (0 ok, 2 bad input or dt above the
// stability limit, 3 run failed: a guard or an error stopped it).
int run_command(const RunOptions& opt);

}  // namespace jamdem
