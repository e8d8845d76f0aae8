#include "driver/run/step_loop.hpp"

#include <cmath>
#include <cstdio>
#include <utility>

#include "driver/output/checkpoint.hpp"
#include "driver/output/trajectory.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"

namespace jamdem {

namespace {
using Clock = std::chrono::steady_clock;
constexpr auto kReportEvery = std::chrono::seconds(5);
}  // namespace

StepLoop::StepLoop(Backend& backend, StepHooks hooks, std::uint64_t steps_run)
    : backend_(backend),
      hooks_(std::move(hooks)),
      steps_run_(steps_run),
      start_(steps_run),
      t0_(Clock::now()),
      last_report_(t0_) {
  if (hooks_.sample_every == 0) hooks_.sample_every = 1;
  if (hooks_.checkpoints && !hooks_.checkpoints->enabled()) hooks_.checkpoints = nullptr;
}

void StepLoop::step(System& s, bool main, TimeSeries* fork_series) {
  Checkpointer* cp = hooks_.checkpoints;
  // none is due where the loop began: that state is the one the run started or resumed from
  if (cp && !stop_requested() && steps_run_ != start_ && cp->due(steps_run_)) cp->save(steps_run_, hooks_.save);
  if (stop_requested()) {  // also one made while that checkpoint was written
    if (cp && !cp->saved_at(steps_run_)) cp->save(steps_run_, hooks_.save);
    throw Interrupted(stop_signal());
  }
  backend_.step(s);
  ++steps_run_;
  if (hooks_.particle_steps) hooks_.particle_steps->fetch_add(s.p.n, std::memory_order_relaxed);
  if (hooks_.guard)
    if (auto f = hooks_.guard->check(s)) throw GuardStop(*f);
  if (s.step % hooks_.sample_every == 0 || s.step == hooks_.last_step) {
    if (main) {
      sample(s);
    } else if (fork_series) {
      const Observables o = backend_.observe(s);
      if (!std::isfinite(o.kinetic_energy) || !std::isfinite(o.pressure_wall)) nonfinite(s);
      fork_series->add(s.step, s.time(), o);
    }
  }
  if (main && hooks_.trajectory && hooks_.trajectory->due(s.step)) hooks_.trajectory->frame(s, "every", steps_run_);
  if (reporter_ && report_due()) reporter_(s);
}

void StepLoop::run_until(System& s, std::uint64_t last) {
  while (s.step < last) step(s, true);
}

void StepLoop::snapshot(const System& s, const char* reason, const Snapshot* made) {
  if (!hooks_.trajectory || !hooks_.trajectory->takes(reason)) return;
  if (made)
    hooks_.trajectory->frame(*made, reason, steps_run_, s.integ.dt);
  else
    hooks_.trajectory->frame(s, reason, steps_run_);
}

void StepLoop::sample(System& s) {
  if (!hooks_.series) return;
  const Observables o = backend_.observe(s);
  if (!std::isfinite(o.kinetic_energy) || !std::isfinite(o.pressure_wall)) nonfinite(s);
  hooks_.series->add(s.step, s.time(), o);
  if (hooks_.guard) hooks_.guard->keep(s);
}

void StepLoop::checkpoint_now() {
  Checkpointer* cp = hooks_.checkpoints;
  if (cp && !cp->saved_at(steps_run_)) cp->save(steps_run_, hooks_.save);
}

std::function<void(const System&)> StepLoop::set_reporter(std::function<void(const System&)> r) {
  return std::exchange(reporter_, std::move(r));
}

bool StepLoop::report_due() {
  if (!hooks_.progress) return false;
  const auto now = Clock::now();
  if (now - last_report_ < kReportEvery) return false;
  last_report_ = now;
  return true;
}

double StepLoop::elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

void StepLoop::nonfinite(const System& s) const {
  char dt[32];
  std::snprintf(dt, sizeof dt, "%.6g", hooks_.dt);
  throw RunFailure("the state became non-finite (NaN or Inf) by step " + std::to_string(s.step) + "; run.dt = " + dt +
                   " may be too large for this scene");
}

std::function<void(const System&)> run_progress(const StepLoop& loop, std::uint64_t first, std::uint64_t last) {
  return [&loop, first, last](const System& s) {
    const double rate = static_cast<double>(s.step - first) / loop.elapsed();
    std::fprintf(stderr, "jamdem: step %llu/%llu (%.0f%%), %.2f M particle-steps/s, ETA %s\n",
                 static_cast<unsigned long long>(s.step), static_cast<unsigned long long>(last),
                 100.0 * static_cast<double>(s.step) / static_cast<double>(last),
                 rate * static_cast<double>(s.p.n) / 1e6,
                 fmt_seconds(static_cast<double>(last - s.step) / rate).c_str());
  };
}

std::string fmt_seconds(double s) {
  char b[32];
  if (!std::isfinite(s) || s < 0) return "unknown";
  if (s < 120)
    std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s < 7200)
    std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else
    std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

}  // namespace jamdem
