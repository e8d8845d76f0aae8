#include "driver/cli/run.hpp"

#include <chrono>
#include <csignal>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/run/guard_words.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/base/spawn.hpp"
#include "driver/cli/run_report.hpp"
#include "driver/output/quantities.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/protocol/protocol_h5.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace {

using Clock = std::chrono::steady_clock;

std::string json_num(double x) { return json_number(x); }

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

int run_command(const RunOptions& opt) { return run_scene(opt).status; }

RunOutcome run_scene(const RunOptions& opt) {
  RunOutcome outcome;
  Scene scene;
  System sys;
  TimeSeries ts;
  Bag resumed;
  CheckpointHeader header;
  const bool resuming = !opt.resume.empty();
  std::unique_ptr<Backend> backend;
  try {
    std::vector<std::string> overrides = opt.overrides;
    if (!opt.kernel.empty()) overrides.push_back("run.kernel=\"" + opt.kernel + "\"");
    if (resuming) {
      // The scene, the state and the time series come from the checkpoint (its .prev when
      // it is refused); a scene given beside --resume may differ only in the safe keys.
      std::string used;
      resumed = read_checkpoint(opt.resume, &used);
      header = checkpoint_header(resumed);
      const CheckpointHeader& h = header;
      scene = parse_scene(h.scene_toml, "the scene of checkpoint " + used, {});
      if (const std::string o = origin_of(h.scene_toml); !o.empty()) scene.origin = o;
      scene.out_hdf5 = h.out;  // [output] is not part of the resolved scene
      scene.out_png = h.png;
      Archive a(resumed, true);
      io_run_state(a, sys, ts);
      if (!opt.scene_path.empty() || !overrides.empty()) {
        // --set without a scene applies to the checkpoint's scene
        const Scene given = opt.scene_path.empty()
                                ? parse_scene(h.scene_toml, "the scene of checkpoint " + used, overrides)
                                : load_scene_file(opt.scene_path, overrides);
        check_resume_scene(scene, given, sys.step);
        scene.steps = given.steps;
      }
      if (h.engine != "jamdem " JAMDEM_VERSION)
        std::fprintf(stderr,
                     "jamdem: warning: %s was written by %s, this is jamdem " JAMDEM_VERSION
                     "; the continuation has the uninterrupted run's bits only if the kernels are the same\n",
                     used.c_str(), h.engine.c_str());
      if (!opt.quiet)
        std::fprintf(stderr, "jamdem: resuming %s at step %llu (%s, written by %s with backend %s)\n", used.c_str(),
                     static_cast<unsigned long long>(sys.step), h.kind.c_str(), h.engine.c_str(), h.backend.c_str());
    } else {
      scene = load_scene_or_default(opt.scene_path, overrides);
    }
    backend = make_backend(opt.backend, opt.threads);
    if (!resuming) build_system(scene, sys);
  } catch (const CheckpointError& e) {
    return bad_input(e, outcome);
  } catch (const InputError& e) {
    return bad_input(e, outcome);
  } catch (const std::invalid_argument& e) {
    return bad_input(e, outcome);
  }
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
  if (!resuming)
    if (const int rc = refuse_unstable_dt(scene, sys, opt.force)) return finish(rc);
  // Resumed: checkpoints go on to the same file at the same pace unless told otherwise.
  CheckpointOptions cpo = opt.checkpoint;
  if (resuming) {
    if (cpo.path.empty()) cpo.path = opt.resume;
    if (cpo.every_steps == 0 && !(cpo.every_seconds > 0)) {
      cpo.every_steps = header.every_steps;
      cpo.every_seconds = header.every_seconds;
    }
  }
  if (!cpo.path.empty()) {  // refuse before the run what would fail at its first checkpoint
    const auto dir = std::filesystem::absolute(cpo.path).parent_path();
    if (!std::filesystem::is_directory(dir) || ::access(dir.c_str(), W_OK) != 0) {
      std::cerr << "jamdem: error: --checkpoint " << cpo.path << ": the directory " << dir.string()
                << " does not exist or is not writable\n";
      return finish(2);
    }
  }
  Checkpointer cp(cpo, scene.resolved_toml(), backend->name());
  cp.set_outputs(out, png);
  if (cp.enabled()) std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit: an error, not a kill
  if (resuming) cp.resumed_at(header.counter);

  const std::uint64_t every = scene.sample_interval();
  Observables obs = backend->observe(sys);
  const double ke0 = obs.kinetic_energy;
  const bool show_progress = !opt.quiet;
  const auto t0 = Clock::now();
  auto last_report = t0;
  double wall_seconds = 0.0;
  ProtocolResult pres;
  // runtime guards on the initial state (list built: same bits) and every --guard-every
  // steps; the last good sample is kept for the aborted output (run_guard.hpp). A protocol
  // run checks them with the same guard in its own step loop (driver/protocol/protocol.cpp).
  RunGuard guard(opt.guards, every, scene.steps);
  try {
    if (is_run) {
      if (!resuming) {
        ts.add(sys.step, sys.time(), obs);
        backend->rebuild(sys);
        if (auto f = guard.check(sys)) return finish(guard.abort(f->kind, guard_message(*f), sys.step, out, scene, ts));
      }
      guard.keep(sys);
      const std::uint64_t first = sys.step;
      auto save = [&] { cp.save(sys.step, [&](Archive& a) { io_run_state(a, sys, ts); }); };
      while (sys.step < scene.steps) {
        if (stop_requested()) {  // SIGINT, SIGTERM: stop before the next step
          if (cp.enabled()) save();
          throw Interrupted(stop_signal());
        }
        backend->step(sys);
        if (auto f = guard.check(sys)) return finish(guard.abort(f->kind, guard_message(*f), sys.step, out, scene, ts));
        if (sys.step % every == 0 || sys.step == scene.steps) {
          obs = backend->observe(sys);
          if (!std::isfinite(obs.kinetic_energy) || !std::isfinite(obs.pressure_wall))
            throw RunFailure("the state became non-finite (NaN or Inf) by step " + std::to_string(sys.step) +
                             "; dt = " + json_num(scene.dt) + " may be too large for this scene");
          ts.add(sys.step, sys.time(), obs);
          guard.keep(sys);
          const auto now = Clock::now();
          if (show_progress && now - last_report > std::chrono::seconds(5)) {
            const double el = std::chrono::duration<double>(now - t0).count();
            const double done = static_cast<double>(sys.step - first);
            const double rate = done / el;
            std::fprintf(stderr, "jamdem: step %llu/%llu (%.0f%%), %.2f M particle-steps/s, ETA %s\n",
                         static_cast<unsigned long long>(sys.step), static_cast<unsigned long long>(scene.steps),
                         100.0 * static_cast<double>(sys.step) / static_cast<double>(scene.steps),
                         rate * static_cast<double>(sys.p.n) / 1e6,
                         fmt_seconds(static_cast<double>(scene.steps - sys.step) / rate).c_str());
            last_report = now;
          }
        }
        if (cp.due(sys.step)) save();
      }
      // The end of a run is checkpointed too, so it can be continued with more steps.
      if (cp.enabled() && !cp.saved_at(sys.step)) save();
    } else {
      try {
        pres = run_protocol(scene, sys, *backend, ts, every, show_progress, &guard, cp.enabled() ? &cp : nullptr,
                            resuming ? &resumed : nullptr);
      } catch (const GuardStop& g) {
        return finish(guard.abort(g.failure.kind, g.what(), sys.step, out, scene, ts));
      }
      if (auto f = check_guards(sys, opt.guards)) throw RunFailure(guard_message(*f));
      obs = backend->observe(sys);
      ts.add(sys.step, sys.time(), obs);
    }
    wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  } catch (const CheckpointHalt&) {
    return finish(4);
  } catch (const Interrupted& e) {
    return finish(report_interrupted(e, out, cp.enabled() ? cpo.path : std::string(), scene, sys, ts));
  } catch (const CheckpointError& e) {
    std::cerr << "jamdem: error: run stopped at step " << sys.step << ": " << e.what()
              << "; free space and continue with `jamdem run --resume " << cpo.path << "`\n";
    return finish(3);
  } catch (const std::exception& e) {
    if (is_run) return finish(guard.abort("exception", e.what(), sys.step, out, scene, ts));
    std::cerr << "jamdem: error: run aborted at step " << sys.step << ": " << e.what();
    if (!out.empty())
      std::cerr << "; no output file was written to " << out
                << (std::filesystem::exists(out) ? " (the file there is from an earlier run)" : "");
    std::cerr << "\n";
    return finish(3);
  }

  // Main-path steps (a protocol's state step count) and every step run (forks included).
  const std::uint64_t steps_run = is_run ? scene.steps : sys.step;
  const std::uint64_t steps_all = is_run ? scene.steps : pres.steps_total;
  const double psps =
      wall_seconds > 0 ? static_cast<double>(steps_all) * static_cast<double>(sys.p.n) / wall_seconds : 0.0;
  const std::string hash = hash_hex(state_hash(sys));
  const RunReport report{scene, sys, *backend, obs, pres, is_run, steps_run, steps_all, ke0, wall_seconds, psps, hash};
  const std::string json = run_summary_json(report);

  if (!out.empty()) {
    try {
      write_run_h5(
          out, scene, sys, ts, json, is_run ? ExtraGroups{} : [&](hid_t f) { write_protocol_h5(f, scene, pres); });
    } catch (const std::exception& e) {
      std::cerr << "jamdem: error: " << e.what() << "\n";
      return finish(3);
    }
  }
  std::string png_note;
  if (!png.empty()) png_note = draw_packing(out, png);

  if (!opt.quiet) print_run_summary(report, out, png, png_note);
  if (opt.json) std::printf("%s\n", json.c_str());
  outcome.summary_json = json;
  outcome.state_hash = hash;
  return finish(0);
}

}  // namespace jamdem
