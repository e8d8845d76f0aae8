#include "driver/scene/memory.hpp"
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
#include "driver/output/output_policy.hpp"
#include "driver/base/spawn.hpp"
#include "driver/cli/run_report.hpp"
#include "driver/output/quantities.hpp"
#include "driver/output/trajectory.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/protocol/protocol_h5.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/run/stop.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace {

using Clock = std::chrono::steady_clock;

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
  if (st.resumed.entries.count(std::string(kPythonStagesGroup) + "/stage"))
    throw CheckpointError(used +
                          ": written by the Python module (jamdem.Simulation.checkpoint): continue it with "
                          "jamdem.Simulation.resume (docs/python.md)");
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
    scene.trajectory = given.trajectory;  // trajectories start again at the resumed step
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
  BackendOptions bo;
  bo.parallel_min = opt.parallel_min;
  st.backend = make_backend(opt.backend, opt.threads, bo);
  // With checkpoints, the image of every state held is built in memory as well.
  check_memory(st.scene, !opt.checkpoint.path.empty() || st.resuming);
  if (!st.resuming) build_system(st.scene, st.sys);
}

// The checkpoints of the run: a resumed run goes on to the same file at the same pace
// unless told otherwise (whether the file may be written there is outputs_allowed's).
CheckpointOptions checkpoint_options(const RunOptions& opt, const Start& st) {
  CheckpointOptions cpo = opt.checkpoint;
  if (st.resuming) {
    if (cpo.path.empty()) cpo.path = opt.resume;
    if (cpo.every_steps == 0 && !(cpo.every_seconds > 0)) {
      cpo.every_steps = st.header.every_steps;
      cpo.every_seconds = st.header.every_seconds;
    }
  }
  return cpo;
}

// The output policy (driver/output/output_policy.hpp) for every file the run writes, before
// it starts: false, with the message, when one of them may not be written there.
bool outputs_allowed(const RunOptions& opt, const Start& st, const std::string& out, const std::string& png,
                     const CheckpointOptions& cpo) {
  namespace fs = std::filesystem;
  const std::vector<std::string> inputs{opt.scene_path, st.scene.file, opt.resume};
  // the checkpoint a run resumes from is the one it goes on writing
  const std::vector<std::string> scene_inputs{opt.scene_path, st.scene.file};
  const auto same = [](const std::string& a, const std::string& b) {
    return !a.empty() && !b.empty() && fs::absolute(a).lexically_normal() == fs::absolute(b).lexically_normal();
  };
  std::string why;
  std::vector<OutputPath> files{{out, "run", "--out"}, {png, "png", "--png"}, {cpo.path, "checkpoint", "--checkpoint"}};
  for (const OutputPath& t : Trajectory::outputs(st.scene.trajectory)) files.push_back(t);
  for (std::size_t a = 0; a < files.size() && why.empty(); ++a)
    for (std::size_t b = 0; b < a && why.empty(); ++b)
      if (same(files[a].path, files[b].path))
        why = "two outputs of the run are one file (" + files[b].what + " and " + files[a].what + " must differ)";
  for (const OutputPath& o : files)
    if (why.empty() && o.kind != "checkpoint") why = output_refusal(o, inputs, opt.overwrite);
  if (why.empty()) why = output_refusal({cpo.path, "checkpoint", "--checkpoint"}, scene_inputs, opt.overwrite);
  if (why.empty()) return true;
  std::cerr << "jamdem: error: " << why << "\n";
  return false;
}

// Locks the files the run writes (false, with the message, when another run holds one).
bool lock_outputs(const std::vector<std::string>& paths, std::vector<std::unique_ptr<FileLock>>& locks) {
  try {
    for (const std::string& p : paths)
      if (!p.empty()) locks.push_back(std::make_unique<FileLock>(p, "another jamdem run"));
    return true;
  } catch (const std::runtime_error& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return false;
  }
}

// A plain run (protocol.kind = "run"): run.steps steps through the step loop, with
// samples, guards, checkpoints (the end of the run too, so that it can be continued with
// more steps), trajectory frames, progress and stop requests.
void plain_run(Start& st, RunGuard& guard, Checkpointer& cp, const Observables& first, bool progress,
               Trajectory* trajectory) {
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
  hooks.trajectory = trajectory;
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

// What the steps leave: the final observables, the initial KE, the wall time, and a
// protocol's results.
struct Executed {
  Observables obs;
  double ke0 = 0, wall_seconds = 0;
  ProtocolResult pres;
};

// The run's steps, timed: a plain run, or the protocol with the guards checked once more
// on its last state; with a trajectory, its frames from the start (a fresh run) to the end.
// Throws what stops a run (stopped_run words it).
void execute(Start& st, const RunOptions& opt, RunGuard& guard, Checkpointer& cp, Trajectory* traj, Executed& ex) {
  System& sys = st.sys;
  Backend& backend = *st.backend;
  ex.obs = backend.observe(sys);
  ex.ke0 = ex.obs.kinetic_energy;
  const auto t0 = Clock::now();
  if (traj && !st.resuming) traj->start(sys, sys.step);
  if (st.scene.protocol.kind == Scene::Kind::Run) {
    plain_run(st, guard, cp, ex.obs, !opt.quiet, traj);
    ex.obs = backend.observe(sys);
    if (traj) traj->frame(sys, "end", sys.step);  // a plain run's step clock is its state's step
  } else {
    ex.pres = run_protocol(st.scene, sys, backend, st.ts, st.scene.sample_interval(), !opt.quiet, &guard,
                           cp.enabled() ? &cp : nullptr, st.resuming ? &st.resumed : nullptr, traj);
    if (auto f = check_guards(sys, opt.guards)) throw RunFailure(guard_message(*f));
    ex.obs = backend.observe(sys);
    if (st.ts.step.empty() || st.ts.step.back() != sys.step) st.ts.add(sys.step, sys.time(), ex.obs);
    if (traj) traj->frame(sys, "end", ex.pres.steps_total);
  }
  ex.wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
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
  const std::string out = opt.out ? *opt.out : scene.out_hdf5;
  const std::string png = opt.png ? *opt.png : scene.out_png;
  if (out.empty()) scene.packings = Scene::Packings::None;  // no file keeps them
  if (!png.empty() && out.empty()) {
    std::cerr
        << "jamdem: error: a PNG (--png or output.png) is drawn from the HDF5 file: give --out or output.hdf5 too\n";
    return finish(2);
  }
  // refuse a dt above the stability limit unless --force (driver/run/run_guard.hpp); a resumed
  // run was accepted when it started
  if (!st.resuming)
    if (const int rc = refuse_unstable_dt(scene, sys, opt.force)) return finish(rc);
  const CheckpointOptions cpo = checkpoint_options(opt, st);
  if (!outputs_allowed(opt, st, out, png, cpo)) return finish(2);
  std::vector<std::unique_ptr<FileLock>> locks;  // two runs never write one file at once
  std::vector<std::string> locked{out, cpo.path};
  for (const OutputPath& t : Trajectory::outputs(scene.trajectory))
    if (t.kind != "xdmf") locked.push_back(t.path);  // the trajectory's lock covers its sidecar
  if (!lock_outputs(locked, locks)) return finish(2);
  Checkpointer cp(cpo, scene.resolved_toml(), backend->name());
  cp.set_outputs(out, png);
  if (cp.enabled()) std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit: an error, not a kill
  if (st.resuming) cp.resumed_at(st.header.counter);

  std::unique_ptr<Trajectory> traj;  // docs/trajectories.md
  if (scene.trajectory.any()) {
    try {
      traj = std::make_unique<Trajectory>(scene);
    } catch (const std::exception& e) {
      std::cerr << "jamdem: error: " << e.what() << "\n";
      return finish(3);
    }
  }

  Executed ex;
  RunGuard guard(opt.guards, scene.sample_interval(), scene.steps);
  try {
    execute(st, opt, guard, cp, traj.get(), ex);
  } catch (...) {
    // the frames up to the stop are kept, the file marked stopped
    if (traj) try {
        traj->close("stopped");
      } catch (const std::exception& e) {
        std::cerr << "jamdem: warning: " << e.what() << "\n";
      }
    return finish(stopped_run(std::current_exception(), st, guard, out, cpo, cp.enabled()));
  }
  const Observables& obs = ex.obs;
  const ProtocolResult& pres = ex.pres;
  const bool is_run = scene.protocol.kind == Scene::Kind::Run;

  // Main-path steps (a protocol's state step count) and every step run (forks included).
  const std::uint64_t steps_run = is_run ? scene.steps : sys.step;
  const std::uint64_t steps_all = is_run ? scene.steps : pres.steps_total;
  const double psps =
      ex.wall_seconds > 0 ? static_cast<double>(steps_all) * static_cast<double>(sys.p.n) / ex.wall_seconds : 0.0;
  const std::string hash = hash_hex(state_hash(sys));
  const RunReport report{scene,     sys,    *backend,        obs,  pres, is_run, steps_run,
                         steps_all, ex.ke0, ex.wall_seconds, psps, hash};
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
  if (traj) {
    try {
      traj->close("complete");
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
