// jamdem: command line.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "backends/backend.hpp"
#include "driver/cli_stability.hpp"
#include "driver/run.hpp"
#include "driver/scene.hpp"

int main(int argc, char** argv) {
  CLI::App app{"jamdem " JAMDEM_VERSION
               ": discrete-element engine for 2D frictional disk packings"};
  app.require_subcommand(1);

  jamdem::RunOptions ro;
  auto* run = app.add_subcommand(
      "run", "Run a scene (none given: the embedded default, the paper's protocol in miniature; see `jamdem default-scene`)");
  run->add_option("scene", ro.scene_path, "Scene file (TOML); see docs/scenes.md");
  run->add_option("--set", ro.overrides, "Override a scene key: --set section.key=value (repeatable)")
      ->type_name("KEY=VALUE");
  run->add_option("--backend", ro.backend, "Execution backend (see `jamdem backends`)")
      ->capture_default_str();
  run->add_option("--threads", ro.threads, "Worker threads")->capture_default_str()->check(CLI::Range(1, 1024));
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
  run->add_flag("--json", ro.json, "Print a JSON summary as the last line of stdout");
  run->add_flag("--quiet", ro.quiet, "No summary and no progress (with --json: JSON only)");

  jamdem::add_stability_cli(app, *run, ro);  // issue 6: run --force and guards, check, accuracy

  auto* backends = app.add_subcommand("backends", "List the backends and whether this build has them");
  bool show_scene = false;
  auto* scene = app.add_subcommand("default-scene", "Print the embedded default scene");
  (void)show_scene;

  CLI11_PARSE(app, argc, argv);

  if (*run) return jamdem::run_command(ro);
  if (*backends) {
    for (const auto& b : jamdem::list_backends())
      std::printf("%-10s %-13s %s\n", b.name.c_str(),
                  !b.compiled ? "not compiled" : b.runs ? "available" : "cpu lacks it", b.note.c_str());
    return 0;
  }
  if (*scene) {
    std::fputs(jamdem::kDefaultScene, stdout);
    return 0;
  }
  return 0;
}
