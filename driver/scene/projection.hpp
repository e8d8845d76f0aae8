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

}  // namespace jamdem
