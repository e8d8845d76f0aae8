#pragma once
// The protocol's phases one call at a time, for scripts (the Python module, docs/python.md):
// a compaction jump, a relaxation with its measurement, a biaxial increment, plain steps.
// Each call runs the code run_protocol runs for that phase, through one step loop with the
// scene's criteria, so a script that makes the calls a protocol makes gets its bits: the
// compaction of `compact` is jump() until phi reaches protocol.phi_target, then relax().
#include <cstdint>
#include <memory>

#include "backends/backend.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"

namespace jamdem {

class Stages {
 public:
  // The phases of `scene` acting on systems stepped by `backend` (both must outlive this);
  // samples of the stepped system go into series every scene.sample_interval() steps (none:
  // not sampled). steps_run: the step count of earlier work (a resumed or copied state).
  Stages(const Scene& scene, Backend& backend, TimeSeries* series, std::uint64_t steps_run = 0);
  ~Stages();
  Stages(const Stages&) = delete;
  Stages& operator=(const Stages&) = delete;

  // n steps of s.
  void steps(System& s, std::uint64_t n);
  // The next jump of a compaction by the scene's delta_w every delta_tau: steps until
  // round(k delta_tau / dt) steps have passed since the compaction began (the first call
  // begins it at s's step), then shrinks both sides by (W - delta_w) / W with the affine
  // remap. Returns the jump's record (interior phi, dynamic wall pressure).
  CompactionSample jump(System& s);
  // Relaxes s to a static state by the scene's criterion and measures it; it becomes the
  // packing a biaxial test starts from.
  Relaxed relax(System& s);
  // The next increment of the scene's biaxial test (the first begins it from the last
  // relax()), relaxed and measured; E and nu are fitted over the rows so far.
  BiaxialPoint biaxial_increment(System& s);
  // What the calls found so far: the jumps, the relaxed packing, the biaxial rows, E and nu,
  // the counts of relaxations and steps.
  const ProtocolResult& results() const;
  std::uint64_t steps_run() const;
  // The state of the phases (which jump, which increment) and the results, for a checkpoint
  // or for a copy of the simulation; series is not part of it.
  void io(Archive& a);
  void copy_from(const Stages& other);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace jamdem
