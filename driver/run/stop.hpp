#pragma once
// Stop requests from the terminal or the system: the first SIGINT or SIGTERM asks the run to
// stop at its next step, where it writes what it has (the state marked interrupted, a
// checkpoint where checkpoints are on) and exits 130 or 143 (README, "Exit status"); a
// second signal ends the process at once (the handler restores the default action).
#include <string>

#include "driver/base/errors.hpp"

namespace jamdem {

// Installs the handlers for SIGINT and SIGTERM (`jamdem run`).
void install_stop_handlers();

// The signal that asked for a stop, or 0. Read by the step loops before each step.
int stop_signal();
inline bool stop_requested() { return stop_signal() != 0; }

// As if the signal sig had arrived (0 withdraws the request): tests, and nothing else.
void request_stop(int sig);

// Thrown by a step loop that saw a stop request; status 128 + the signal (130, 143).
class Interrupted : public Error {
 public:
  explicit Interrupted(int sig);
  int signal() const { return sig_; }
  const char* signal_name() const;  // "SIGINT", "SIGTERM", ...

 private:
  int sig_;
};

}  // namespace jamdem
