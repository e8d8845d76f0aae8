#pragma once
// What this binary is: the engine's version (CMake's project version) and the commit its
// sources were built from (`git describe --always --dirty`, "unknown" outside a repository),
// written by driver/base/build_info.cmake at every build. `jamdem --version` prints them; every
// run and sweep output file records them (docs/hdf5.md, docs/sweep.md).
#include <string>

namespace jamdem {

const char* engine_version();  // "0.1.0"
const char* engine_commit();   // "3c99f7f1a2b4", "3c99f7f1a2b4-dirty" or "unknown"
// "jamdem 0.1.0 (commit 3c99f7f1a2b4)": the --version line.
inline std::string engine_id() {
  return std::string("jamdem ") + engine_version() + " (commit " + engine_commit() + ")";
}

}  // namespace jamdem
