#pragma once
// `jamdem figures` (docs/results.md): the sweeps behind the paper's Figs. 2-5, run (or
// resumed, or reused) with driver/sweep/sweep.hpp, then drawn and tabulated by the script
// bin/jamdem_figures.py (driver/studies/figures.py) under /usr/bin/python3.
#include <string>
#include <vector>

#include "driver/output/output_policy.hpp"

namespace jamdem {

// A profile: what the sweeps run. quick: minutes on two cores, each figure's trend;
// paper: the paper's sample counts and rates down to 1e-6; smoke: a few seconds (tests).
struct FiguresProfile {
  std::string name;
  int count = 1000;           // disks
  std::vector<double> rates;  // protocol.strain_rate, fastest first
  int samples_curves = 1;     // per point of the p(phi) sweeps (Figs. 2, 3)
  int samples_moduli = 1;     // per point of the moduli sweep (Figs. 4, 5)
  int max_relax_steps = 20000;
  int biaxial_increments = 5;
  std::vector<double> phi_targets;  // where p(phi) forks are relaxed
};
FiguresProfile figures_profile(const std::string& name);  // throws std::invalid_argument

struct FiguresOptions {
  std::string profile = "quick";
  std::string out = "figures";  // folder: scenes, sweeps, result files, figures, tables
  int workers = 0;              // 0: the sweep's rule (one task per core at N = 1000)
  std::string backend = "auto";
  bool quiet = false;
  bool dry_run = false;    // write the sweeps and print the projection only
  bool plot_only = false;  // draw from the result files already there
  bool overwrite = false;  // replace another program's file at an output name (docs/reliability.md)
};

// Every file a call with these options writes into opt.out, with its kind for the output
// policy (driver/output/output_policy.hpp): the scenes and sweep files (not with
// --plot-only), the sweeps' result files (when they run), the figures and tables of
// figures.py (not with --dry-run). Throws std::invalid_argument for an unknown profile.
std::vector<OutputPath> figures_outputs(const FiguresOptions& opt);

// Exit status: 0 done, 2 bad input, a refused resume or an output that may not be written
// (every one checked before anything runs), 3 a task failed (figures drawn from the rest),
// 5 the plot script failed.
int figures_command(const FiguresOptions& opt);

}  // namespace jamdem
