// jamdem: command line.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "backends/backend.hpp"
#include "driver/cli/cli_checks.hpp"
#include "driver/base/errors.hpp"
#include "driver/cli/cli_figures.hpp"
#include "driver/cli/cli_stability.hpp"
#include "driver/cli/run.hpp"
#include "driver/run/stop.hpp"
#include "driver/scene/scene.hpp"
#include "driver/sweep/sweep.hpp"

namespace {

// What escapes a subcommand, worded once with the exit status of its kind
// (driver/base/errors.hpp). Called inside a catch block.
int report_escaped() {
  try {
    throw;
  } catch (const jamdem::Error& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return jamdem::code(e.status());
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return jamdem::code(jamdem::Exit::Failed);
  }
}

}  // namespace

int main(int argc, char** argv) {
  using jamdem::code, jamdem::Exit;
  CLI::App app{"jamdem " JAMDEM_VERSION ": discrete-element engine for 2D frictional disk packings"};
  app.require_subcommand(1);

  jamdem::RunOptions ro;
  auto* run = app.add_subcommand(
      "run",
      "Run a scene (none given: the embedded default, the paper's protocol in miniature; see `jamdem default-scene`)");
  run->add_option("scene", ro.scene_path, "Scene file (TOML); see docs/scenes.md");
  run->add_option("--set", ro.overrides, "Override a scene key: --set section.key=value (repeatable)")
      ->type_name("KEY=VALUE");
  run->add_option("--backend", ro.backend, "Execution backend (see `jamdem backends`)")->capture_default_str();
  run->add_option("--threads", ro.threads, "Worker threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024) & jamdem::cli::kFinite);
  run->add_option("--kernel", ro.kernel,
                  "Kernel variant: auto (leave out what the scene cannot use: friction when mu = 0, "
                  "then spin integration when nothing spins and velocity terms when eta_n = 0; "
                  "per-disk diameters when all disks have one size; same bits) or general; "
                  "default: the scene's run.kernel (auto unless set)")
      ->check(CLI::IsMember({"auto", "general"}));
  run->add_option("--out", ro.out, "Write the run to this HDF5 file (docs/hdf5.md); default: output.hdf5 of the scene");
  run->add_option("--png", ro.png,
                  "Draw the final packing and its contact forces to this PNG (needs an HDF5 file; "
                  "/usr/bin/python3 with matplotlib and h5py); default: output.png of the scene");
  auto* cp_opt = run->add_option("--checkpoint", ro.checkpoint.path,
                                 "Checkpoint the complete state to this HDF5 file (atomic: FILE.tmp, then FILE; the "
                                 "one before is kept as FILE.prev; docs/checkpoint.md); default pace: every 300 s")
                     ->type_name("FILE");
  auto* every_steps = run->add_option("--every-steps", ro.checkpoint.every_steps,
                                      "Checkpoint every K steps (a protocol: every K steps run, forks included)")
                          ->type_name("K")
                          ->check(jamdem::cli::kPositive);
  auto* every_seconds = run->add_option("--every-seconds", ro.checkpoint.every_seconds,
                                        "Checkpoint when T seconds of wall time have passed since the last one")
                            ->type_name("T")
                            ->check(jamdem::cli::kPositive);
  every_steps->excludes(every_seconds);
  run->add_option("--resume", ro.resume,
                  "Continue the run of this checkpoint (FILE.prev if FILE is refused) with the same "
                  "bits as an uninterrupted run; a scene given too may differ only in run.steps; "
                  "checkpoints go on to FILE at the stored pace unless --checkpoint, --every-steps or "
                  "--every-seconds say otherwise")
      ->type_name("FILE");
  (void)cp_opt;
  run->add_flag("--json", ro.json, "Print a JSON summary as the last line of stdout");
  run->add_flag("--quiet", ro.quiet, "No summary and no progress (with --json: JSON only)");

  jamdem::add_stability_cli(app, *run, ro);  // issue 6: run --force and guards, check, accuracy
  jamdem::add_figures_cli(app);              // issue 5: figures

  // issue 5: jamdem sweep (docs/sweep.md)
  std::string sweep_path;
  jamdem::SweepOptions so;
  auto* sweep = app.add_subcommand(
      "sweep",
      "Run a base scene over a grid of scene keys x samples into one resumable HDF5 file (docs/sweep.md); "
      "under mpirun (MPI builds) tasks are spread over the ranks");
  sweep->add_option("sweep", sweep_path, "Sweep file (TOML): [sweep] scene and samples, [set], [grid]")->required();
  sweep->add_option(
      "--out", so.out,
      "Result file; an existing one of the same sweep is resumed (default: the sweep file's name with .h5)");
  sweep
      ->add_option("--workers", so.workers,
                   "Tasks run at once (default or 0: one per core below 50,000 particles, else 1); under mpirun: the "
                   "tasks rank 0 runs itself (default 1, 0: rank 0 only hands out tasks)")
      ->check(CLI::Range(0, 4096) & jamdem::cli::kFinite);
  sweep
      ->add_option("--threads", so.threads,
                   "Threads per task (default: cores / workers, at least 1; all cores when tasks have 50,000 "
                   "particles or more; under mpirun 1)")
      ->check(CLI::Range(1, 1024) & jamdem::cli::kFinite);
  sweep->add_option("--backend", so.backend, "Execution backend of each task (see `jamdem backends`)")
      ->capture_default_str();
  sweep->add_flag("--force", so.force, "Run even where a grid point's dt is above its stability limit");
  sweep->add_flag("--quiet", so.quiet, "No progress on stderr and no summary on stdout");
  sweep
      ->add_option("--checkpoint-every-seconds", so.checkpoint_every_seconds,
                   "Each running task checkpoints itself to FILE.h5.tasks/NNNNNN.h5 when T seconds of wall time have "
                   "passed since its last checkpoint; a resumed sweep continues such a task from it, with the same "
                   "bits; 0: none written (docs/sweep.md)")
      ->type_name("T")
      ->capture_default_str()
      ->check(jamdem::cli::kNonNegative);
  sweep
      ->add_option("--checkpoint-every-steps", so.checkpoint_every_steps,
                   "Each running task checkpoints itself every K steps (a protocol: steps run, forks included); "
                   "alone it replaces the pace in seconds")
      ->type_name("K")
      ->check(jamdem::cli::kPositive);
  sweep
      ->add_option(
          "--stop-after", so.stop_after,
          "Testing: stop after this many tasks are recorded, as an interruption would (tasks in flight are lost)")
      ->group("");
  sweep
      ->add_option("--halt-after-checkpoints", so.halt_after_checkpoints,
                   "Testing: a task stops after this many checkpoints, and the sweep with it, as a kill would")
      ->group("")
      ->check(jamdem::cli::kPositive);

  auto* backends = app.add_subcommand("backends", "List the backends and whether this build has them");
  bool show_scene = false;
  auto* scene = app.add_subcommand("default-scene", "Print the embedded default scene");
  (void)show_scene;

  // Command-line errors are bad input: exit 2 (README's exit-code table), not CLI11's own
  // codes (105-109); --help and --version still exit 0 with their text.
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
      known = known || sub->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::cerr << "jamdem: error: unknown subcommand '" << argv[1] << "'; one of: " << names << " (jamdem --help)\n";
      return code(Exit::BadInput);
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {  // a subcommand run from its callback finished with this status
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "jamdem: error: " << e.what() << " (jamdem " << (argc > 1 && argv[1][0] != '-' ? argv[1] : "")
              << (argc > 1 && argv[1][0] != '-' ? " " : "") << "--help)\n";
    return code(Exit::BadInput);
  } catch (...) {  // a subcommand run from its callback
    return report_escaped();
  }

  // What escapes a subcommand is worded once here, with the status of its kind
  // (driver/base/errors.hpp); the subcommands catch what they can say better themselves.
  const auto dispatch = [&]() -> int {
    if (*run) {
      const bool pace = ro.checkpoint.every_steps > 0 || ro.checkpoint.every_seconds > 0;
      if (pace && ro.checkpoint.path.empty() && ro.resume.empty()) {
        std::cerr << "jamdem: error: --every-steps and --every-seconds need --checkpoint FILE (or --resume FILE)\n";
        return code(Exit::BadInput);
      }
      if (!ro.checkpoint.path.empty() && !pace && ro.resume.empty()) ro.checkpoint.every_seconds = 300;
      jamdem::install_stop_handlers();  // SIGINT, SIGTERM: stop at the next step, write what there is
      return jamdem::run_command(ro);
    }
    if (*sweep) {
      so.mpi_local_workers = so.workers;
      if (sweep->count("--workers") == 0) so.mpi_local_workers = 1;
      if (sweep->count("--checkpoint-every-steps") > 0 && sweep->count("--checkpoint-every-seconds") == 0)
        so.checkpoint_every_seconds = 0;
      return jamdem::sweep_command(sweep_path, so);
    }
    if (*backends) {
      for (const auto& b : jamdem::list_backends())
        std::printf("%-10s %-13s %s\n", b.name.c_str(),
                    !b.compiled ? "not compiled"
                    : b.runs    ? "available"
                                : "cpu lacks it",
                    b.note.c_str());
      return 0;
    }
    if (*scene) {
      std::fputs(jamdem::kDefaultScene, stdout);
      return 0;
    }
    return 0;
  };
  try {
    return dispatch();
  } catch (...) {
    return report_escaped();
  }
}
