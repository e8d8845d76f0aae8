#pragma once
// The run loop's guards (docs/stability.md): the dt refusal before a run and
// the runtime guards during it. A failed guard stops the run; with --out, the last state
// that passed every guard (the last time-series sample) is written with the root
// attribute status = "aborted" and the reason.
#include <optional>
#include <string>

#include "driver/output/hdf5_out.hpp"
#include "driver/scene/scene.hpp"
#include "kernels/guards.hpp"

namespace jamdem {

// Nonzero exit status (2) with the message on stderr when the scene's dt is above the
// stability limit of its integrator and force is false; 0 otherwise.
int refuse_unstable_dt(const Scene& scene, const System& s, bool force);

class RunGuard {
 public:
  // Checks at steps that are multiples of lim.every or of sample_every, and at last_step.
  RunGuard(const GuardLimits& lim, std::uint64_t sample_every, std::uint64_t last_step)
      : lim_(lim), sample_(sample_every), last_(last_step) {}
  std::optional<GuardFailure> check(const System& s) {
    const std::uint64_t k = s.step;
    if (lim_.enabled)
      if (auto f = osc_.observe(s)) return f;
    if (k % lim_.every != 0 && k % sample_ != 0 && k != last_) return std::nullopt;
    return check_guards(s, lim_);
  }
  // A state that passed the guards at a sample: kept as the last good state.
  void keep(const System& s);
  // Reports the failure, writes the last good state marked aborted (with --out; none when
  // the guards are off or nothing passed them), and returns the exit status of a failed run (3).
  int abort(const std::string& kind, const std::string& message, std::uint64_t step, const std::string& out,
            const Scene& scene, const TimeSeries& ts) const;

 private:
  GuardLimits lim_;
  std::uint64_t sample_, last_;
  System good_;
  OscillationWatch osc_;
  bool have_good_ = false;
};

// Writes path as write_run_h5 does, then marks it: status ("aborted" after a failed guard,
// "interrupted" after a stop request), abort_kind, abort_reason, abort_step (the step that
// failed or was reached; /state holds the good state).
void write_aborted_h5(const std::string& path, const Scene& scene, const System& good, const TimeSeries& ts,
                      const std::string& kind, const std::string& reason, std::uint64_t abort_step,
                      const std::string& status = "aborted");

}  // namespace jamdem
