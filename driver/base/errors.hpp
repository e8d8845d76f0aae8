#pragma once
// One error base and one exit-status table for every subcommand (README, "Exit status").
// The driver throws jamdem::Error subclasses; a subcommand's front end turns an escaped one
// into its message on stderr and its status. Kernels throw nothing of this: they return
// structured results (kernels/guards.hpp GuardFailure) that the driver words.
#include <stdexcept>
#include <string>

namespace jamdem {

enum class Exit : int {
  Done = 0,
  Finding = 1,        // a diagnostic tool found what it looks for (a divergence between backends)
  BadInput = 2,       // the command line, a scene, a particle file, a sweep file, a checkpoint that
                      // cannot be resumed, a dt above the stability limit (without --force)
  Failed = 3,         // the work began and failed: a guard stopped it, an error, an output or
                      // checkpoint that could not be written, a sweep task that failed
  Incomplete = 4,     // stopped before the end with every result so far kept (a sweep with
                      // tasks not run); run it again to go on
  NoPlot = 5,         // the results are written, the pictures are not (no /usr/bin/python3 with
                      // matplotlib, or the plot script failed)
  Interrupted = 130,  // SIGINT (Ctrl-C) stopped `jamdem run` at a step: the state is written,
                      // marked interrupted, a checkpoint too where checkpoints are on
  Terminated = 143,   // the same for SIGTERM (128 + the signal's number, as a shell reports it)
};
constexpr int code(Exit e) { return static_cast<int>(e); }

// The text with what a terminal would act on written out: control characters other than
// newline and tab, DEL, the C1 controls and bytes that are not UTF-8 become \xNN. Messages
// quote input (a line of a file, a value, a path) that may hold them.
std::string printable(const std::string& s);

// Its message is printable() (it may quote any input).
class Error : public std::runtime_error {
 public:
  Error(const std::string& what, Exit status) : std::runtime_error(printable(what)), status_(status) {}
  Exit status() const { return status_; }

 private:
  Exit status_;
};

// Bad input: the message names the file, line, key and the allowed range.
class InputError : public Error {
 public:
  explicit InputError(const std::string& what) : Error(what, Exit::BadInput) {}
};

}  // namespace jamdem
