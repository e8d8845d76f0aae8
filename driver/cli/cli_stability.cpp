#include "driver/cli/cli_checks.hpp"
#include "driver/cli/cli_stability.hpp"

#include <memory>

#include "driver/studies/accuracy.hpp"
#include "driver/scene/check.hpp"

namespace jamdem {

namespace {

[[noreturn]] void finish(int rc) {
  if (rc == 0) throw CLI::Success();
  throw CLI::RuntimeError(rc);
}

struct GuardCli {
  double max_history_mib = 0;
  bool no_guards = false;
};

}  // namespace

void add_stability_cli(CLI::App& app, CLI::App& run, RunOptions& ro) {
  auto gc = std::make_shared<GuardCli>();
  run.add_flag("--force", ro.force, "Run even when run.dt is above the stability limit (see `jamdem check`)");
  run.add_option("--max-overlap", ro.guards.max_overlap_fraction,
                 "Guard: stop when an overlap exceeds this fraction of the smaller radius")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 3.0) & jamdem::cli::kFinite);
  run.add_option("--max-step", ro.guards.max_step_fraction,
                 "Guard: stop when a disk moves more than this fraction of the skin in one step")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 100.0) & jamdem::cli::kFinite);
  run.add_option("--max-history-mib", gc->max_history_mib,
                 "Guard: stop when the contact-history hash exceeds this many MiB (0: half the memory)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9) & jamdem::cli::kFinite);
  run.add_option("--guard-every", ro.guards.every, "Check the guards every N steps (and at every sample)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000) & jamdem::cli::kFinite);
  run.add_flag("--no-guards", gc->no_guards, "Disable the runtime guards (non-finite, overlap, box, step, history)");
  run.parse_complete_callback([gc, &ro] {
    ro.guards.enabled = !gc->no_guards;
    ro.guards.max_history_bytes = static_cast<std::size_t>(gc->max_history_mib * 1024.0 * 1024.0);
  });

  auto co = std::make_shared<CheckOptions>();
  auto* check =
      app.add_subcommand("check",
                         "Print a scene's derived physics (restitution, contact time, steps per contact, "
                         "critical time step per integrator, projected cost); exit 2 if run.dt is above the limit");
  check->add_option("scene", co->scene_path, "Scene file (TOML); the embedded default scene when none is given");
  check->add_option("--set", co->overrides, "Override a scene key: --set section.key=value (repeatable)")
      ->type_name("KEY=VALUE");
  check->add_option("--backend", co->backend, "Backend for the throughput measurement")->capture_default_str();
  check->add_option("--threads", co->threads, "Threads for the throughput measurement")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024) & jamdem::cli::kFinite);
  check
      ->add_option("--throughput", co->throughput,
                   "Particle-steps per second for the projection (default: measured on a short run)")
      ->check(jamdem::cli::kPositive);
  check->add_flag("--force", co->force, "Report an unstable dt as a warning and exit 0");
  check->final_callback([co] { finish(check_command(*co)); });

  auto ao = std::make_shared<AccuracyOptions>();
  auto* acc = app.add_subcommand("accuracy",
                                 "Work-precision study: error against run time per integrator and time step "
                                 "(binary collisions, dense-packing trajectory, relaxed pressure); docs/accuracy.md");
  acc->add_flag("--quick", ao->quick, "Fewer time steps, seeds and shorter runs (a few minutes)");
  acc->add_option("--out", ao->out, "Directory for the tables (CSV, markdown) and plots (PNG)")->capture_default_str();
  acc->add_option("--backend", ao->backend, "Backend (all give the same bits)")->capture_default_str();
  acc->add_option("--only", ao->only, "Run one problem only: collisions, trajectory or pressure")
      ->check(CLI::IsMember({"collisions", "trajectory", "pressure"}));
  acc->add_flag("--no-plot", ao->no_plot, "Write the tables only (no call to /usr/bin/python3)");
  acc->add_flag("--overwrite", ao->overwrite,
                "Replace whatever is at the names accuracy writes in --out: without it jamdem replaces only its own "
                "tables and plots there, never another program's file or a non-regular file (docs/reliability.md)");
  acc->final_callback([ao] { finish(accuracy_command(*ao)); });
}

}  // namespace jamdem
