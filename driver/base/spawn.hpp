#pragma once
// Child processes without a shell: the plot scripts are started with an argument vector
// (posix_spawn), so no path, however it is spelt (quotes, `$()`, `;`, spaces, newlines,
// non-ASCII), is ever read by /bin/sh.
#include <string>
#include <vector>

namespace jamdem {

struct ChildResult {
  bool started = false;  // false: the program could not be started (error says why)
  int exit_code = -1;    // the child's exit status when it exited normally
  int signal = 0;        // the signal that ended it, 0 if none
  std::string error;     // why it could not be started
  bool ok() const { return started && signal == 0 && exit_code == 0; }
};

// Where the child runs and writes: a working directory (empty: this process's), and files
// for its stdout and stderr (empty: inherited; the same path for both: one file).
struct ChildIo {
  std::string cwd, stdout_path, stderr_path;
};

// Runs argv[0] (an absolute path, not searched in PATH) with argv, waits for it and
// returns how it ended.
ChildResult run_child(const std::vector<std::string>& argv, const ChildIo& io = {});

// The argument vector as a reader can paste it into a shell: each argument quoted with
// '...' and every ' in it written '\''. Only for messages; never executed.
std::string shell_quoted(const std::vector<std::string>& argv);

}  // namespace jamdem
