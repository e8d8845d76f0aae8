#include "driver/cli/cli_checks.hpp"
#include "driver/cli/cli_figures.hpp"

#include <memory>

#include "driver/studies/figures.hpp"

namespace jamdem {

void add_figures_cli(CLI::App& app) {
  auto fo = std::make_shared<FiguresOptions>();
  auto* fig =
      app.add_subcommand("figures",
                         "Run (or resume, or reuse) the sweeps behind the paper's Figs. 2-5 and draw them with error "
                         "bars, fitted laws, a CSV and a markdown table of every number (docs/results.md)");
  fig->add_option(
         "--profile", fo->profile,
         "quick: 4 samples, 6 strain rates 1e-2 .. 1.1e-5, about 20 minutes on two cores (relaxations to "
         "static); paper: the paper's "
         "20 and 40 samples and rates down to 1e-6 (about 7.5 h projected on two cores here; the projection is "
         "printed first); "
         "smoke: 150 disks, seconds (for tests)")
      ->capture_default_str()
      ->check(CLI::IsMember({"quick", "paper", "smoke"}));
  fig->add_option("--out", fo->out, "Folder for the scenes, sweeps, result files (HDF5), figures and tables")
      ->capture_default_str();
  fig->add_option("--workers", fo->workers, "Tasks at once (default: one per core)")
      ->check(CLI::Range(1, 4096) & jamdem::cli::kFinite);
  fig->add_option("--backend", fo->backend, "Backend of each task (see `jamdem backends`)")->capture_default_str();
  fig->add_flag("--quiet", fo->quiet, "No sweep progress on stderr");
  fig->add_flag("--dry-run", fo->dry_run, "Write the scenes and sweeps, print the projected run time, run nothing");
  fig->add_flag("--plot-only", fo->plot_only, "Only draw and tabulate the result files already in --out");
  fig->add_flag("--overwrite", fo->overwrite,
                "Replace whatever is at the names figures writes in --out: without it jamdem replaces only its own "
                "files there (sealed result files, its pictures and tables, the scenes it wrote), never another "
                "program's file or a non-regular file; its own result files are resumed either way "
                "(docs/reliability.md)");
  fig->final_callback([fo] {
    const int rc = figures_command(*fo);
    if (rc == 0) throw CLI::Success();
    throw CLI::RuntimeError(rc);
  });
}

}  // namespace jamdem
