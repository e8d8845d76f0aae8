#include "driver/cli/run.hpp"

#include <chrono>
#include <csignal>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/run/guard_words.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/base/spawn.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/protocol/protocol_h5.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"
#include "driver/scene/setup.hpp"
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

void print_relaxed(const char* label, const Relaxed& r) {
  const Measurement& m = r.m;
  std::printf("  %-16s phi %.4f, p %.4e (wall %.4e, virial %.4e), Z %.3f (%.3f without %.1f%% rattlers), psi_6 %.4f\n",
              label, m.phi, r.pressure, m.pressure_wall, m.pressure_virial, m.z, m.z_no_rattlers,
              100.0 * m.rattler_fraction, m.psi6);
  const RelaxResult& x = r.relax;
  std::printf(
      "  %-16s %s after %llu relaxation steps: network force imbalance %.1e, torque %.1e, KE %.1e;"
      " pressure drift %.1e\n",
      "",
      x.reached    ? "static"
      : x.unjammed ? "unjammed (no load-bearing network: static pressure 0)"
                   : "NOT static (the max_relax_steps guard stopped it)",
      static_cast<unsigned long long>(x.steps), x.force_imbalance, x.torque_imbalance, x.ke_network, x.pressure_drift);
  std::printf("  %-16s rattlers' KE %.1e; total KE %.3e: %s by the paper's criterion (KE < ke_threshold)%s\n", "",
              x.ke_rattlers, x.kinetic_energy, x.literal_static ? "static" : "NOT static", "");
  std::printf("  %-16s dt is %.2f of the stability limit %.4g of this packing%s\n", "", r.dt_over_limit, r.dt_crit,
              r.dt_over_limit > 1 ? ": UNSTABLE on it (docs/stability.md)" : "");
}

void print_protocol(const Scene& sc, const ProtocolResult& r) {
  const Scene::Protocol& pr = sc.protocol;
  std::printf("  protocol         %s", kind_name(pr.kind).c_str());
  if (pr.kind == Scene::Kind::Compact || pr.kind == Scene::Kind::PressureCurve)
    std::printf(", strain rate %.4g (delta_w %g every delta_tau %.4g), %zu jumps", pr.strain_rate, pr.delta_w,
                pr.delta_tau, r.compaction.size());
  if (pr.kind == Scene::Kind::Compact && pr.pressure_target > 0)
    std::printf(", stop at static %s pressure %g: %zu relaxed probes%s", pr.pressure_virial ? "virial" : "wall",
                pr.pressure_target, r.probes.size(),
                r.pressure_bracketed ? "" : " (no probe below the target was kept: open bracket)");
  if (pr.kind == Scene::Kind::Compact && pr.phi_target > 0) std::printf(", stop at phi %g", pr.phi_target);
  std::printf("\n");
  if (r.has_final) print_relaxed(pr.kind == Scene::Kind::PressureCurve ? "last point" : "packing", r.final);
  if (!r.curve.empty()) {
    const std::size_t ns = r.phi_c_samples.size();
    std::printf("  p(phi)           %zu points in %zu sample%s", r.curve.size(), ns, ns == 1 ? "" : "s");
    std::printf("; phi_c %.4f +- %.4f (fit of %zu points %g < p <= %g), %.4f +- %.4f (threshold p = %g)%s\n",
                r.phi_c.fit, r.phi_c.fit_error, r.phi_c.fit_points, pr.phi_c_threshold, pr.phi_c_fit_max_pressure,
                r.phi_c.threshold, r.phi_c.threshold_error, pr.phi_c_threshold,
                ns == 1 ? "; errors: fit residuals, half the phi interval" : "; errors: sample-to-sample SD");
  }
  if (!r.biaxial.empty())
    std::printf("  biaxial          eps_yy %g in %d increments (%s stress): E %.4f, nu %.4f\n", sc.biaxial.strain,
                sc.biaxial.increments, sc.biaxial.virial_stress ? "virial" : "wall", r.E, r.nu);
  const StepStats st = step_stats(r.relax_steps);
  std::printf(
      "  relaxations      %llu, %llu steps in all (min %llu, median %llu, max %llu), %llu stopped by the guard,"
      " %llu unjammed; %llu static by the paper's KE criterion too\n",
      static_cast<unsigned long long>(r.relaxations), static_cast<unsigned long long>(r.relax_steps_total),
      static_cast<unsigned long long>(st.min), static_cast<unsigned long long>(st.median),
      static_cast<unsigned long long>(st.max), static_cast<unsigned long long>(r.relax_guard_hits),
      static_cast<unsigned long long>(r.unjammed), static_cast<unsigned long long>(r.literal_static));
  std::printf("  stability        dt/dt_crit at most %.2f over the %llu measured packings%s\n", r.dt_over_limit,
              static_cast<unsigned long long>(r.relaxations),
              r.dt_over_limit > 1 ? ": a packing was past the limit of its integrator (docs/stability.md)" : "");
}

// Draws the packing and its contact forces with the plot script next to the binary
// (bin/jamdem_plot.py, /usr/bin/python3 with matplotlib and h5py). Returns "" or a note.
std::string draw_packing(const std::string& h5, const std::string& png) {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  const auto script = exe.parent_path() / "jamdem_plot.py";
  if (ec || !std::filesystem::exists(script)) {
    std::fprintf(stderr, "jamdem: warning: no PNG: the plot script %s is missing\n", script.c_str());
    return "not written (plot script missing)";
  }
  // The script draws into a temporary that keeps the picture's extension (matplotlib
  // takes the format from it), put in place only once it is complete.
  AtomicFile picture(png, ".partial" + std::filesystem::path(png).extension().string());
  const std::vector<std::string> argv{"/usr/bin/python3", script.string(), h5, picture.temp()};
  const ChildResult rc = run_child(argv);
  if (!rc.ok()) {
    std::fprintf(stderr,
                 "jamdem: warning: no PNG: `%s` failed%s%s (matplotlib and h5py for /usr/bin/python3: .ci/setup "
                 "installs them)\n",
                 shell_quoted(argv).c_str(), rc.started ? "" : ": ", rc.error.c_str());
    return "not written (plot script failed)";
  }
  try {
    picture.commit();
  } catch (const AtomicWriteError& e) {
    std::fprintf(stderr, "jamdem: warning: no PNG: %s\n", e.what());
    return "not written (cannot put it in place)";
  }
  return "";
}

}  // namespace

namespace {

// "# resolved from ORIGIN" of a resolved scene, so a resumed run reports the same origin.
std::string origin_of(const std::string& toml) {
  const std::string tag = "# resolved from ";
  if (toml.rfind(tag, 0) != 0) return "";
  return toml.substr(tag.size(), toml.find('\n') - tag.size());
}

// Bad input (a scene, a backend, a checkpoint that cannot be resumed): exit status 2.
RunOutcome bad_input(const std::exception& e, RunOutcome& outcome) {
  std::cerr << "jamdem: error: " << e.what() << "\n";
  outcome.status = 2;
  return outcome;
}

}  // namespace

namespace {

// A run stopped by SIGINT or SIGTERM: the state reached is written to out (when there is
// one) marked interrupted, with the time series so far; the checkpoint, where checkpoints
// are on, was saved before the step loop threw. Returns the exit status (130, 143).
int report_interrupted(const Interrupted& e, const std::string& out, const std::string& checkpoint, const Scene& scene,
                       const System& sys, const TimeSeries& ts) {
  std::cerr << "jamdem: " << e.signal_name() << ": the run stopped at step " << sys.step;
  if (!out.empty()) {
    try {
      write_aborted_h5(out, scene, sys, ts, "interrupted", e.what(), sys.step, "interrupted");
      std::cerr << "; the state of that step is in " << out << " (status = \"interrupted\")";
    } catch (const std::exception& w) {
      std::cerr << "; " << out << " could not be written: " << w.what();
    }
  }
  if (!checkpoint.empty())
    std::cerr << "; continue with `jamdem run --resume " << checkpoint << "`\n";
  else
    std::cerr << "; a run with --checkpoint FILE can be continued after an interruption\n";
  return code(e.status());
}

}  // namespace

namespace {

// What a run starts from: the scene, the system and its time series, built or read from a
// checkpoint, and the backend.
struct Start {
  Scene scene;
  System sys;
  TimeSeries ts;
  Bag resumed;  // the checkpoint's contents (a protocol resumes from them)
  CheckpointHeader header;
  bool resuming = false;
  std::unique_ptr<Backend> backend;
};

// --resume: the scene, the state and the time series come from the checkpoint (its .prev
// when it is refused); a scene given beside --resume may differ only in the safe keys.
void resume_start(const RunOptions& opt, const std::vector<std::string>& overrides, Start& st) {
  std::string used;
  st.resumed = read_checkpoint(opt.resume, &used);
  st.header = checkpoint_header(st.resumed);
  const CheckpointHeader& h = st.header;
  Scene& scene = st.scene;
  scene = parse_scene(h.scene_toml, "the scene of checkpoint " + used, {});
  if (const std::string o = origin_of(h.scene_toml); !o.empty()) scene.origin = o;
  scene.out_hdf5 = h.out;  // [output] is not part of the resolved scene
  scene.out_png = h.png;
  Archive a(st.resumed, true);
  io_run_state(a, st.sys, st.ts);
  if (!opt.scene_path.empty() || !overrides.empty()) {
    // --set without a scene applies to the checkpoint's scene
    const Scene given = opt.scene_path.empty() ? parse_scene(h.scene_toml, "the scene of checkpoint " + used, overrides)
                                               : load_scene_file(opt.scene_path, overrides);
    check_resume_scene(scene, given, st.sys.step);
    scene.steps = given.steps;
  }
  if (h.engine != "jamdem " JAMDEM_VERSION)
    std::fprintf(stderr,
                 "jamdem: warning: %s was written by %s, this is jamdem " JAMDEM_VERSION
                 "; the continuation has the uninterrupted run's bits only if the kernels are the same\n",
                 used.c_str(), h.engine.c_str());
  if (!opt.quiet)
    std::fprintf(stderr, "jamdem: resuming %s at step %llu (%s, written by %s with backend %s)\n", used.c_str(),
                 static_cast<unsigned long long>(st.sys.step), h.kind.c_str(), h.engine.c_str(), h.backend.c_str());
}

// The scene (from the file, the default or the checkpoint), the backend and the system.
// Throws what bad input throws (CheckpointError, InputError, std::invalid_argument).
void prepare(const RunOptions& opt, Start& st) {
  std::vector<std::string> overrides = opt.overrides;
  if (!opt.kernel.empty()) overrides.push_back("run.kernel=\"" + opt.kernel + "\"");
  st.resuming = !opt.resume.empty();
  if (st.resuming)
    resume_start(opt, overrides, st);
  else
    st.scene = load_scene_or_default(opt.scene_path, overrides);
  st.backend = make_backend(opt.backend, opt.threads);
  if (!st.resuming) build_system(st.scene, st.sys);
}

// The checkpoints of the run: a resumed run goes on to the same file at the same pace
// unless told otherwise. A folder that cannot take the file is refused before the run
// (false, with the message), not at its first checkpoint.
bool checkpoint_options(const RunOptions& opt, const Start& st, CheckpointOptions& cpo) {
  cpo = opt.checkpoint;
  if (st.resuming) {
    if (cpo.path.empty()) cpo.path = opt.resume;
    if (cpo.every_steps == 0 && !(cpo.every_seconds > 0)) {
      cpo.every_steps = st.header.every_steps;
      cpo.every_seconds = st.header.every_seconds;
    }
  }
  if (cpo.path.empty()) return true;
  const auto dir = std::filesystem::absolute(cpo.path).parent_path();
  if (std::filesystem::is_directory(dir) && ::access(dir.c_str(), W_OK) == 0) return true;
  std::cerr << "jamdem: error: --checkpoint " << cpo.path << ": the directory " << dir.string()
            << " does not exist or is not writable\n";
  return false;
}

// A plain run (protocol.kind = "run"): run.steps steps through the step loop, with
// samples, guards, checkpoints (the end of the run too, so that it can be continued with
// more steps), progress and stop requests.
void plain_run(Start& st, RunGuard& guard, Checkpointer& cp, const Observables& first, bool progress) {
  Scene& scene = st.scene;
  System& sys = st.sys;
  if (!st.resuming) {
    st.ts.add(sys.step, sys.time(), first);
    st.backend->rebuild(sys);  // the guards see the initial state with its list (same bits)
    if (auto f = guard.check(sys)) throw GuardStop(*f);
  }
  guard.keep(sys);
  StepHooks hooks;
  hooks.guard = &guard;
  hooks.checkpoints = &cp;
  hooks.save = [&](Archive& a) { io_run_state(a, sys, st.ts); };
  hooks.series = &st.ts;
  hooks.sample_every = scene.sample_interval();
  hooks.last_step = scene.steps;
  hooks.dt = scene.dt;
  hooks.progress = progress;
  StepLoop loop(*st.backend, std::move(hooks), st.resuming ? st.header.counter : sys.step);
  loop.set_reporter(run_progress(loop, sys.step, scene.steps));
  loop.run_until(sys, scene.steps);
  loop.checkpoint_now();
}

// A run that stopped before its end: the exception's words, the output the case calls for
// and the exit status.
int stopped_run(std::exception_ptr error, Start& st, const RunGuard& guard, const std::string& out,
                const CheckpointOptions& cpo, bool checkpoints) {
  const Scene& scene = st.scene;
  const System& sys = st.sys;
  try {
    std::rethrow_exception(error);
  } catch (const GuardStop& g) {
    return guard.abort(g.failure.kind, g.what(), sys.step, out, scene, st.ts);
  } catch (const Interrupted& e) {
    return report_interrupted(e, out, checkpoints ? cpo.path : std::string(), scene, sys, st.ts);
  } catch (const CheckpointError& e) {
    std::cerr << "jamdem: error: run stopped at step " << sys.step << ": " << e.what()
              << "; free space and continue with `jamdem run --resume " << cpo.path << "`\n";
    return 3;
  } catch (const std::exception& e) {
    if (scene.protocol.kind == Scene::Kind::Run) return guard.abort("exception", e.what(), sys.step, out, scene, st.ts);
    std::cerr << "jamdem: error: run aborted at step " << sys.step << ": " << e.what();
    if (!out.empty())
      std::cerr << "; no output file was written to " << out
                << (std::filesystem::exists(out) ? " (the file there is from an earlier run)" : "");
    std::cerr << "\n";
    return 3;
  }
}

}  // namespace

int run_command(const RunOptions& opt) { return run_scene(opt).status; }

RunOutcome run_scene(const RunOptions& opt) {
  RunOutcome outcome;
  Start st;
  try {
    prepare(opt, st);
  } catch (const CheckpointError& e) {
    return bad_input(e, outcome);
  } catch (const InputError& e) {
    return bad_input(e, outcome);
  } catch (const std::invalid_argument& e) {
    return bad_input(e, outcome);
  }
  Scene& scene = st.scene;
  System& sys = st.sys;
  TimeSeries& ts = st.ts;
  const std::unique_ptr<Backend>& backend = st.backend;
  auto finish = [&](int status) {
    outcome.status = status;
    return outcome;
  };
  const std::string out = !opt.out.empty() ? opt.out : scene.out_hdf5;
  const std::string png = !opt.png.empty() ? opt.png : scene.out_png;
  if (!png.empty() && out.empty()) {
    std::cerr
        << "jamdem: error: a PNG (--png or output.png) is drawn from the HDF5 file: give --out or output.hdf5 too\n";
    return finish(2);
  }
  const bool is_run = scene.protocol.kind == Scene::Kind::Run;
  // refuse a dt above the stability limit unless --force (driver/run/run_guard.hpp); a resumed
  // run was accepted when it started
  if (!st.resuming)
    if (const int rc = refuse_unstable_dt(scene, sys, opt.force)) return finish(rc);
  CheckpointOptions cpo;
  if (!checkpoint_options(opt, st, cpo)) return finish(2);
  Checkpointer cp(cpo, scene.resolved_toml(), backend->name());
  cp.set_outputs(out, png);
  if (cp.enabled()) std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit: an error, not a kill
  if (st.resuming) cp.resumed_at(st.header.counter);

  Observables obs = backend->observe(sys);
  const double ke0 = obs.kinetic_energy;
  const auto t0 = Clock::now();
  double wall_seconds = 0.0;
  ProtocolResult pres;
  RunGuard guard(opt.guards, scene.sample_interval(), scene.steps);
  try {
    if (is_run) {
      plain_run(st, guard, cp, obs, !opt.quiet);
      obs = backend->observe(sys);
    } else {
      pres = run_protocol(scene, sys, *backend, ts, scene.sample_interval(), !opt.quiet, &guard,
                          cp.enabled() ? &cp : nullptr, st.resuming ? &st.resumed : nullptr);
      if (auto f = check_guards(sys, opt.guards)) throw RunFailure(guard_message(*f));
      obs = backend->observe(sys);
      ts.add(sys.step, sys.time(), obs);
    }
    wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  } catch (...) {
    return finish(stopped_run(std::current_exception(), st, guard, out, cpo, cp.enabled()));
  }

  // Main-path steps (a protocol's state step count) and every step run (forks included).
  const std::uint64_t steps_run = is_run ? scene.steps : sys.step;
  const std::uint64_t steps_all = is_run ? scene.steps : pres.steps_total;
  const double psps =
      wall_seconds > 0 ? static_cast<double>(steps_all) * static_cast<double>(sys.p.n) / wall_seconds : 0.0;
  const std::string hash = hash_hex(state_hash(sys));
  const Measurement& fm = pres.final.m;
  std::ostringstream js;
  js << "{\"steps\":" << steps_run << ",\"n_particles\":" << sys.p.n << ",\"wall_seconds\":" << json_num(wall_seconds)
     << ",\"particle_steps_per_second\":" << json_num(psps) << ",\"kinetic_energy\":" << json_num(obs.kinetic_energy)
     << ",\"potential_energy\":" << json_num(obs.potential_energy) << ",\"n_contacts\":" << obs.n_contacts()
     << ",\"n_wall_contacts\":" << obs.n_wall_contacts << ",\"pressure_wall\":" << json_num(obs.pressure_wall)
     << ",\"time\":" << json_num(sys.time()) << ",\"list_builds\":" << sys.nl.builds << ",\"backend\":\""
     << backend->name() << "\",\"threads\":" << backend->threads() << ",\"kernel\":\"" << sys.variant.name() << "\"";
  if (!is_run) {
    js << ",\"protocol\":\"" << kind_name(scene.protocol.kind) << "\",\"steps_total\":" << steps_all;
    if (pres.has_final)
      js << ",\"phi\":" << json_num(fm.phi) << ",\"pressure\":" << json_num(pres.final.pressure)
         << ",\"pressure_wall_static\":" << json_num(fm.pressure_wall)
         << ",\"pressure_virial\":" << json_num(fm.pressure_virial) << ",\"z\":" << json_num(fm.z)
         << ",\"z_no_rattlers\":" << json_num(fm.z_no_rattlers)
         << ",\"rattler_fraction\":" << json_num(fm.rattler_fraction) << ",\"psi6\":" << json_num(fm.psi6)
         << ",\"static\":" << (pres.final.relax.reached ? "true" : "false")
         << ",\"relax_steps\":" << pres.final.relax.steps
         << ",\"pressure_drift\":" << json_num(pres.final.relax.pressure_drift)
         << ",\"static_literal\":" << (pres.final.relax.literal_static ? "true" : "false")
         << ",\"force_imbalance\":" << json_num(pres.final.relax.force_imbalance)
         << ",\"torque_imbalance\":" << json_num(pres.final.relax.torque_imbalance)
         << ",\"kinetic_energy_network\":" << json_num(pres.final.relax.ke_network)
         << ",\"kinetic_energy_rattlers\":" << json_num(pres.final.relax.ke_rattlers);
    if (scene.protocol.kind == Scene::Kind::Compact && scene.protocol.pressure_target > 0)
      js << ",\"pressure_target\":" << json_num(scene.protocol.pressure_target)
         << ",\"pressure_bracketed\":" << (pres.pressure_bracketed ? "true" : "false");
    if (!pres.biaxial.empty()) js << ",\"E\":" << json_num(pres.E) << ",\"nu\":" << json_num(pres.nu);
    if (!pres.curve.empty())
      js << ",\"samples\":" << pres.phi_c_samples.size() << ",\"phi_c\":" << json_num(pres.phi_c.fit)
         << ",\"phi_c_error\":" << json_num(pres.phi_c.fit_error)
         << ",\"phi_c_threshold\":" << json_num(pres.phi_c.threshold)
         << ",\"phi_c_threshold_error\":" << json_num(pres.phi_c.threshold_error);
    js << ",\"relaxations\":" << pres.relaxations << ",\"relax_guard_hits\":" << pres.relax_guard_hits
       << ",\"relax_steps_total\":" << pres.relax_steps_total;
    const StepStats st = step_stats(pres.relax_steps);
    js << ",\"relax_steps_min\":" << st.min << ",\"relax_steps_median\":" << st.median
       << ",\"relax_steps_max\":" << st.max << ",\"relax_static_literal\":" << pres.literal_static
       << ",\"relax_unjammed\":" << pres.unjammed << ",\"dt_over_limit\":" << json_num(pres.dt_over_limit);
  }
  js << ",\"state_hash\":\"" << hash << "\"}";

  if (!out.empty()) {
    try {
      write_run_h5(
          out, scene, sys, ts, js.str(), is_run ? ExtraGroups{} : [&](hid_t f) { write_protocol_h5(f, scene, pres); });
    } catch (const std::exception& e) {
      std::cerr << "jamdem: error: " << e.what() << "\n";
      return finish(3);
    }
  }
  std::string png_note;
  if (!png.empty()) png_note = draw_packing(out, png);

  if (!opt.quiet) {
    std::printf("jamdem run: %s\n", scene.origin.c_str());
    std::printf("  particles        %zu in a %.6g x %.6g box (initial phi %.4f)\n", sys.p.n, scene.width, scene.height,
                scene.phi);
    std::printf("  contact law      kn %g kt %g eta_n %g eta_t %g mu %g, slip %s%s\n", scene.law.kn, scene.law.kt,
                scene.law.eta_n, scene.law.eta_t, scene.law.mu,
                scene.law.slip == SlipRule::Literal ? "literal" : "truncate",
                scene.law.normal_clamp ? ", normal force clamped" : "");
    if (scene.integrator == IntegratorKind::Adams)
      std::printf("  integrator       Adams-Bashforth-Moulton, %d-step (order %d), dt %g\n", scene.adams_order,
                  scene.adams_order + 1, scene.dt);
    else
      std::printf("  integrator       velocity Verlet, dt %g\n", scene.dt);
    if (!is_run) print_protocol(scene, pres);
    std::printf("  steps            %llu (time %.6g), %llu neighbour-list builds",
                static_cast<unsigned long long>(steps_run), sys.time(), static_cast<unsigned long long>(sys.nl.builds));
    if (!is_run) std::printf("; %llu steps with the forks", static_cast<unsigned long long>(steps_all));
    std::printf("\n");
    std::printf("  kinetic energy   %.6e -> %.6e\n", ke0, obs.kinetic_energy);
    std::printf("  contacts         %zu (%zu with walls)\n", obs.n_contacts(), obs.n_wall_contacts);
    std::printf("  wall pressure    %.6e%s\n", obs.pressure_wall, is_run ? "" : " (final state)");
    std::printf("  wall time        %.3f s, %.3g particle-steps/s (backend %s, %d thread%s, kernel %s)\n", wall_seconds,
                psps, backend->name().c_str(), backend->threads(), backend->threads() == 1 ? "" : "s",
                sys.variant.name().c_str());
    std::printf("  state hash       %s\n", hash.c_str());
    if (!out.empty()) std::printf("  output           %s\n", out.c_str());
    if (!png.empty()) std::printf("  picture          %s\n", png_note.empty() ? png.c_str() : png_note.c_str());
  }
  if (opt.json) std::printf("%s\n", js.str().c_str());
  outcome.summary_json = js.str();
  outcome.state_hash = hash;
  return finish(0);
}

}  // namespace jamdem
