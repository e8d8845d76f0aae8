#pragma once
// How many particle-steps a scene's run takes, before it runs: a plain run its run.steps; a
// protocol (which ignores run.steps) its compaction to its last goal plus its relaxations,
// each at the length measured for the network criterion. Used by `jamdem check` and by the
// projection of `jamdem figures`.
#include "driver/scene/scene.hpp"

namespace jamdem {

struct ProjectedSteps {
  double compaction = 0, relaxation = 0;  // particle-steps (a plain run: all in compaction)
  double total() const { return compaction + relaxation; }
};
ProjectedSteps projected_particle_steps(const Scene& sc);

// Particle-steps per second of one task's backend on a dense packing of its disks, where
// relaxations step, and on its start, where a compaction begins.
struct Throughputs {
  double dense = 0, sparse = 0;
  // A compaction's steps are spread evenly over the box width, from the start to the dense
  // packing: its time per step is taken as the mean of the two ends' (the trapezoid rule).
  double compaction() const { return 2.0 / (1.0 / dense + 1.0 / sparse); }
};
// Seconds on one core: the compaction at compaction(), the relaxations at the dense rate.
inline double projected_seconds(const ProjectedSteps& ps, const Throughputs& t) {
  return ps.compaction / t.compaction() + ps.relaxation / t.dense;
}

}  // namespace jamdem
