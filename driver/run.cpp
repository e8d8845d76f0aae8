#include "driver/run.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/hdf5_out.hpp"
#include "driver/run_guard.hpp"
#include "driver/setup.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace {

using Clock = std::chrono::steady_clock;

std::string json_num(double x) {
  if (!std::isfinite(x)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", x);
  return b;
}

std::string fmt_seconds(double s) {
  char b[32];
  if (s < 120) std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s < 7200) std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

class RunFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace

int run_command(const RunOptions& opt) {
  Scene scene;
  System sys;
  std::unique_ptr<Backend> backend;
  try {
    scene = load_scene_or_default(opt.scene_path, opt.overrides);
    backend = make_backend(opt.backend, opt.threads);
    build_system(scene, sys);
  } catch (const InputError& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 2;
  }
  // issue 6 hook: refuse a dt above the stability limit unless --force (driver/run_guard.hpp)
  if (const int rc = refuse_unstable_dt(scene, sys, opt.force)) return rc;

  const std::uint64_t every = scene.sample_interval();
  TimeSeries ts;
  Observables obs = backend->observe(sys);
  const double ke0 = obs.kinetic_energy;
  ts.add(sys.step, sys.time(), obs);
  const bool show_progress = !opt.quiet;
  const auto t0 = Clock::now();
  auto last_report = t0;
  double wall_seconds = 0.0;
  // issue 6 hook: runtime guards on the initial state (list built: same bits) and every
  // --guard-every steps; the last good sample is kept for the aborted output (run_guard.hpp)
  RunGuard guard(opt.guards, every, scene.steps);
  try {
    backend->rebuild(sys);
    if (auto f = guard.check(sys)) return guard.abort(f->kind, f->message, sys.step, opt, scene, ts);
    guard.keep(sys);
    for (std::uint64_t k = 0; k < scene.steps; ++k) {
      backend->step(sys);
      if (auto f = guard.check(sys)) return guard.abort(f->kind, f->message, sys.step, opt, scene, ts);
      if (sys.step % every == 0 || k + 1 == scene.steps) {
        obs = backend->observe(sys);
        if (!std::isfinite(obs.kinetic_energy) || !std::isfinite(obs.pressure_wall))
          throw RunFailure("the state became non-finite (NaN or Inf) by step " +
                           std::to_string(sys.step) + "; dt = " + json_num(scene.dt) +
                           " may be too large for this scene");
        ts.add(sys.step, sys.time(), obs);
        guard.keep(sys);
        const auto now = Clock::now();
        if (show_progress && now - last_report > std::chrono::seconds(5)) {
          const double el = std::chrono::duration<double>(now - t0).count();
          const double rate = static_cast<double>(k + 1) / el;
          std::fprintf(stderr, "jamdem: step %llu/%llu (%.0f%%), %.2f M particle-steps/s, ETA %s\n",
                       static_cast<unsigned long long>(k + 1),
                       static_cast<unsigned long long>(scene.steps),
                       100.0 * static_cast<double>(k + 1) / static_cast<double>(scene.steps),
                       rate * static_cast<double>(sys.p.n) / 1e6,
                       fmt_seconds(static_cast<double>(scene.steps - k - 1) / rate).c_str());
          last_report = now;
        }
      }
    }
    wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  } catch (const std::exception& e) {
    return guard.abort("exception", e.what(), sys.step, opt, scene, ts);  // issue 6 hook
  }

  const double psps = wall_seconds > 0
                          ? static_cast<double>(scene.steps) * static_cast<double>(sys.p.n) / wall_seconds
                          : 0.0;
  const std::string hash = hash_hex(state_hash(sys));
  std::ostringstream js;
  js << "{\"steps\":" << scene.steps << ",\"n_particles\":" << sys.p.n
     << ",\"wall_seconds\":" << json_num(wall_seconds)
     << ",\"particle_steps_per_second\":" << json_num(psps)
     << ",\"kinetic_energy\":" << json_num(obs.kinetic_energy)
     << ",\"potential_energy\":" << json_num(obs.potential_energy)
     << ",\"n_contacts\":" << obs.n_contacts() << ",\"n_wall_contacts\":" << obs.n_wall_contacts
     << ",\"pressure_wall\":" << json_num(obs.pressure_wall) << ",\"time\":" << json_num(sys.time())
     << ",\"list_builds\":" << sys.nl.builds << ",\"backend\":\"" << backend->name()
     << "\",\"threads\":" << backend->threads() << ",\"state_hash\":\"" << hash << "\"}";

  if (!opt.out.empty()) {
    try {
      write_run_h5(opt.out, scene, sys, ts, js.str());
    } catch (const std::exception& e) {
      std::cerr << "jamdem: error: " << e.what() << "\n";
      return 3;
    }
  }

  if (!opt.quiet) {
    std::printf("jamdem run: %s\n", scene.origin.c_str());
    std::printf("  particles        %zu in a %.6g x %.6g box (phi %.4f)\n", sys.p.n, sys.box.width(),
                sys.box.height(), scene.phi);
    std::printf("  contact law      kn %g kt %g eta_n %g eta_t %g mu %g, slip %s%s\n", scene.law.kn,
                scene.law.kt, scene.law.eta_n, scene.law.eta_t, scene.law.mu,
                scene.law.slip == SlipRule::Literal ? "literal" : "truncate",
                scene.law.normal_clamp ? ", normal force clamped" : "");
    if (scene.integrator == IntegratorKind::Adams)
      std::printf("  integrator       Adams-Bashforth-Moulton, %d-step (order %d), dt %g\n",
                  scene.adams_order, scene.adams_order + 1, scene.dt);
    else
      std::printf("  integrator       velocity Verlet, dt %g\n", scene.dt);
    std::printf("  steps            %llu (time %.6g), %llu neighbour-list builds\n",
                static_cast<unsigned long long>(scene.steps), sys.time(),
                static_cast<unsigned long long>(sys.nl.builds));
    std::printf("  kinetic energy   %.6e -> %.6e\n", ke0, obs.kinetic_energy);
    std::printf("  contacts         %zu (%zu with walls)\n", obs.n_contacts(), obs.n_wall_contacts);
    std::printf("  wall pressure    %.6e\n", obs.pressure_wall);
    std::printf("  wall time        %.3f s, %.3g particle-steps/s (backend %s, %d thread%s)\n",
                wall_seconds, psps, backend->name().c_str(), backend->threads(),
                backend->threads() == 1 ? "" : "s");
    std::printf("  state hash       %s\n", hash.c_str());
    if (!opt.out.empty()) std::printf("  output           %s\n", opt.out.c_str());
  }
  if (opt.json) std::printf("%s\n", js.str().c_str());
  return 0;
}

}  // namespace jamdem
