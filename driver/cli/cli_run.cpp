#include "driver/cli/cli_run.hpp"

#include <iostream>
#include <memory>

#include "driver/cli/cli_checks.hpp"
#include "driver/run/stop.hpp"
#include "driver/sweep/sweep.hpp"

namespace jamdem {

namespace {

// Ends the parse with the subcommand's exit status (0: CLI::Success).
[[noreturn]] void finish(int rc) {
  if (rc == 0) throw CLI::Success();
  throw CLI::RuntimeError(rc);
}

// The checkpoint pace of `run`: --every-steps and --every-seconds need a file; a file
// alone is checkpointed every 300 s.
int checkpoint_pace(RunOptions& ro) {
  const bool pace = ro.checkpoint.every_steps > 0 || ro.checkpoint.every_seconds > 0;
  if (pace && ro.checkpoint.path.empty() && ro.resume.empty()) {
    std::cerr << "jamdem: error: --every-steps and --every-seconds need --checkpoint FILE (or --resume FILE)\n";
    return code(Exit::BadInput);
  }
  if (!ro.checkpoint.path.empty() && !pace && ro.resume.empty()) ro.checkpoint.every_seconds = 300;
  return 0;
}

}  // namespace

CLI::App* add_run_cli(CLI::App& app, RunOptions& ro) {
  auto* run = app.add_subcommand(
      "run",
      "Run a scene (none given: the embedded default, the paper's protocol in miniature; see `jamdem default-scene`)");
  run->add_option("scene", ro.scene_path, "Scene file (TOML); see docs/scenes.md");
  run->add_option("--set", ro.overrides, "Override a scene key: --set section.key=value (repeatable)")
      ->type_name("KEY=VALUE");
  run->add_option("--backend", ro.backend, "Execution backend (see `jamdem backends`)")->capture_default_str();
  run->add_option("--threads", ro.threads, "Worker threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024) & cli::kFinite);
  run->add_option("--kernel", ro.kernel,
                  "Kernel variant: auto (leave out what the scene cannot use: friction when mu = 0, "
                  "then spin integration when nothing spins and velocity terms when eta_n = 0; "
                  "per-disk diameters when all disks have one size; same bits) or general; "
                  "default: the scene's run.kernel (auto unless set)")
      ->check(CLI::IsMember({"auto", "general"}));
  run->add_option("--out", ro.out,
                  "Write the run to this HDF5 file (docs/hdf5.md); default: output.hdf5 of the scene; '' for none");
  run->add_option("--png", ro.png,
                  "Draw the final packing and its contact forces to this PNG (needs an HDF5 file; "
                  "/usr/bin/python3 with matplotlib and h5py); default: output.png of the scene; '' for none");
  run->add_option("--checkpoint", ro.checkpoint.path,
                  "Checkpoint the complete state to this HDF5 file (atomic: FILE.tmp, then FILE; the "
                  "one before is kept as FILE.prev; docs/checkpoint.md); default pace: every 300 s")
      ->type_name("FILE");
  auto* every_steps = run->add_option("--every-steps", ro.checkpoint.every_steps,
                                      "Checkpoint every K steps (a protocol: every K steps run, forks included)")
                          ->type_name("K")
                          ->check(cli::kPositive);
  auto* every_seconds = run->add_option("--every-seconds", ro.checkpoint.every_seconds,
                                        "Checkpoint when T seconds of wall time have passed since the last one")
                            ->type_name("T")
                            ->check(cli::kPositive);
  every_steps->excludes(every_seconds);
  run->add_option("--resume", ro.resume,
                  "Continue the run of this checkpoint (FILE.prev if FILE is refused) with the same "
                  "bits as an uninterrupted run; a scene given too may differ only in run.steps; "
                  "checkpoints go on to FILE at the stored pace unless --checkpoint, --every-steps or "
                  "--every-seconds say otherwise")
      ->type_name("FILE");
  run->add_option("--parallel-min", ro.parallel_min,
                  "Threaded backends run ranges shorter than N elements on one thread (an OpenMP region costs more "
                  "than a short range's work); 0 splits every range. Only the schedule changes, never the bits")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{0}, std::size_t{1} << 40));
  run->add_flag("--overwrite", ro.overwrite,
                "Replace whatever is at an output path (--out, --png, --checkpoint): without it jamdem replaces only "
                "its own file of the same kind, never an input of the run, a non-regular file or another program's "
                "file (docs/reliability.md)");
  run->add_flag("--json", ro.json, "Print a JSON summary as the last line of stdout");
  run->add_flag("--quiet", ro.quiet, "No summary and no progress (with --json: JSON only)");

  run->final_callback([&ro] {
    if (const int rc = checkpoint_pace(ro)) finish(rc);
    install_stop_handlers();  // SIGINT, SIGTERM: stop at the next step, write what there is
    finish(run_command(ro));
  });
  return run;
}

void add_sweep_cli(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto so = std::make_shared<SweepOptions>();
  auto* sweep = app.add_subcommand(
      "sweep",
      "Run a base scene over a grid of scene keys x samples into one resumable HDF5 file (docs/sweep.md); "
      "under mpirun (MPI builds) tasks are spread over the ranks");
  sweep->add_option("sweep", *path, "Sweep file (TOML): [sweep] scene and samples, [set], [grid]")->required();
  sweep->add_option(
      "--out", so->out,
      "Result file; an existing one of the same sweep is resumed (default: the sweep file's name with .h5)");
  sweep
      ->add_option("--workers", so->workers,
                   "Tasks run at once (default or 0: one per core below 50,000 particles, else 1); under mpirun: the "
                   "tasks rank 0 runs itself (default 1, 0: rank 0 only hands out tasks)")
      ->check(CLI::Range(0, 4096) & cli::kFinite);
  sweep
      ->add_option("--threads", so->threads,
                   "Threads per task (default: cores / workers, at least 1; all cores when tasks have 50,000 "
                   "particles or more; under mpirun 1)")
      ->check(CLI::Range(1, 1024) & cli::kFinite);
  sweep->add_option("--backend", so->backend, "Execution backend of each task (see `jamdem backends`)")
      ->capture_default_str();
  sweep->add_flag("--force", so->force, "Run even where a grid point's dt is above its stability limit");
  sweep->add_flag("--quiet", so->quiet, "No progress on stderr and no summary on stdout");
  sweep
      ->add_option("--checkpoint-every-seconds", so->checkpoint_every_seconds,
                   "Each running task checkpoints itself to FILE.h5.tasks/NNNNNN.h5 when T seconds of wall time have "
                   "passed since its last checkpoint; a resumed sweep continues such a task from it, with the same "
                   "bits; 0: none written (docs/sweep.md)")
      ->type_name("T")
      ->capture_default_str()
      ->check(cli::kNonNegative);
  sweep
      ->add_option("--checkpoint-every-steps", so->checkpoint_every_steps,
                   "Each running task checkpoints itself every K steps (a protocol: steps run, forks included); "
                   "alone it replaces the pace in seconds")
      ->type_name("K")
      ->check(cli::kPositive);
  sweep
      ->add_option("--stop-after", so->stop_after,
                   "Stop after this many tasks are recorded (a batch of a longer sweep: tasks in flight are dropped "
                   "and their checkpoints kept; the same command goes on, exit status 4 until the sweep is complete)")
      ->type_name("K")
      ->check(cli::kPositive);

  sweep->final_callback([sweep, path, so] {
    so->mpi_local_workers = sweep->count("--workers") == 0 ? 1 : so->workers;
    if (sweep->count("--checkpoint-every-steps") > 0 && sweep->count("--checkpoint-every-seconds") == 0)
      so->checkpoint_every_seconds = 0;
    finish(sweep_command(*path, *so));
  });
}

}  // namespace jamdem
