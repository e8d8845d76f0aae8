#pragma once
// What this binary is: the engine's version (CMake's project version) and the commit its
// sources were built from (`git describe --always --dirty`, "unknown" outside a repository),
// written by driver/base/build_info.cmake at every build. `jamdem --version` prints them; every
// run and sweep output file records them (docs/hdf5.md, docs/sweep.md).
#include <string>
#include <string_view>

namespace jamdem {

const char* engine_version();  // "0.1.0"
const char* engine_commit();   // "3c99f7f1a2b4", "3c99f7f1a2b4-dirty" or "unknown"
// "jamdem 0.1.0 (commit 3c99f7f1a2b4)": the --version line.
inline std::string engine_id() {
  return std::string("jamdem ") + engine_version() + " (commit " + engine_commit() + ")";
}

// The command line of this process as a shell would take it back (arguments with spaces
// or quotes single-quoted), recorded by main() and written into every output file.
inline std::string& command_line_storage() {
  static std::string line;
  return line;
}
inline void set_command_line(int argc, char** argv) {
  std::string line;
  for (int k = 0; k < argc; ++k) {
    const std::string_view a(argv[k]);
    if (k) line += ' ';
    if (!a.empty() && a.find_first_of(" \t\n'\"\\$`*?[]{}()<>|&;#~!") == std::string_view::npos) {
      line += a;
      continue;
    }
    line += '\'';
    for (char c : a) line += c == '\'' ? std::string("'\\''") : std::string(1, c);
    line += '\'';
  }
  command_line_storage() = line;
}
inline const std::string& command_line() { return command_line_storage(); }

}  // namespace jamdem
