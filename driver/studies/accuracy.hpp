#pragma once
// `jamdem accuracy`: the work-precision study of docs/accuracy.md. Error against wall time
// for each integrator (velocity Verlet, Adams PEC m = 1..5) and time step, on three
// problems: (a) binary collisions against the closed forms, (b) a short-horizon trajectory
// of a dense 1000-disk packing against a fine-step reference, (c) the relaxed wall
// pressure of a dense packing at fixed box over an ensemble of seeds, with its
// statistical error. Writes CSV and markdown tables and, through /usr/bin/python3 and
// bench/plot_accuracy.py, one PNG per problem.
#include <string>
#include <vector>

#include "driver/output/output_policy.hpp"
#include "kernels/stability.hpp"
#include "kernels/system.hpp"

namespace jamdem {

struct AccuracyOptions {
  bool quick = false;
  std::string out = "accuracy";
  std::string backend = "scalar";
  std::string only;  // collisions | trajectory | pressure; empty: all three
  bool no_plot = false;
  bool overwrite = false;  // replace another program's file at an output name (docs/reliability.md)
};

// Every file a call with these options writes into opt.out, with its kind for the output
// policy (driver/output/output_policy.hpp): the tables of the problems it runs,
// accuracy.md and, unless --no-plot, the PNG of every table the plot script will find
// there (it draws each table in the folder, also those of an earlier call).
std::vector<OutputPath> accuracy_outputs(const AccuracyOptions& opt);

int accuracy_command(const AccuracyOptions& opt);

// A head-on binary collision at relative speed `speed` (di, dj diameters; dj = 0: a wall),
// the contact beginning at the fraction `phase` of a step. Measured from the run.
struct CollisionResult {
  double restitution = 0;   // -v_after / v_before along the line of centres
  double contact_time = 0;  // overlap zero crossings interpolated linearly
  double max_overlap = 0;
  bool ended = false;  // the contact ended within the run
};
CollisionResult head_on(const ContactParams& law, const Method& method, double dt, double di, double dj, double phase,
                        const std::string& backend = "scalar", double speed = 1.0);

}  // namespace jamdem
