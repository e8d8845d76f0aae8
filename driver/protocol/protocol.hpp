#pragma once
// The paper's protocol (docs/scenes.md, [protocol] and [biaxial]): compaction by jumps with
// an affine remap, relaxation to rest, the static-pressure stop by bracketing and bisection
// on stored states, p(phi) curves from forked copies, and the quasi-static biaxial test.
// Everything here acts on a System through the Backend interface (step, observe) and the
// deterministic measurements of kernels/measure.hpp, so every backend gives the same bits.
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/output/snapshot.hpp"
#include "driver/protocol/fits.hpp"
#include "driver/run/step_loop.hpp"
#include "driver/scene/scene.hpp"
#include "kernels/measure.hpp"

namespace jamdem {

// Moves the walls about the box centre by the factors (sx, sy) and gives every disk centre
// the same affine map; velocities, spins and u^t are left as they are (docs/model.md,
// choice 4). The Adams history is restarted (IntegratorState::restart): the next step begins with
// an evaluation at the new positions. The neighbour list needs no forced rebuild: the
// remap moves centres, ensure_list measures that displacement against the positions of
// the last build like any other, and rebuilds (with a cell grid sized for the new box)
// once a disk has moved skin/2; every pair that can touch is still in the list.
void affine_jump(System& s, double sx, double sy);

struct RelaxResult {
  std::uint64_t steps = 0;  // steps spent relaxing
  // Static by the scene's criterion (protocol.static_criterion; false: the
  // max_relax_steps guard was hit first).
  bool reached = false;
  double kinetic_energy = 0;  // total (translational + rotational), at the end
  // The relative change of the judged pressure over the last 1000 steps, |p - p_1000| / p
  // (NaN with fewer than 1000 steps).
  double pressure_drift = std::numeric_limits<double>::quiet_NaN();
  // The paper's literal criterion at the end, always reported: total KE < ke_threshold.
  bool literal_static = false;
  // The load-bearing network at the end (kernels/measure.hpp, NetworkBalance).
  double force_imbalance = 0, torque_imbalance = 0, ke_network = 0, ke_rattlers = 0;
  // No load-bearing network at every judgement over 10,000 steps: the relaxation ended
  // there, not static (disks may move) but without static stress (Relaxed::pressure = 0).
  bool unjammed = false;
};

// A measured, relaxed state.
struct Relaxed {
  Measurement m;
  RelaxResult relax;
  double pressure = 0;     // the pressure the protocol judges by (wall mean or virial); 0 when unjammed
  std::uint64_t hash = 0;  // state_hash of the relaxed state
  // The stability limit of the scene's integrator on this packing's own contact network
  // (and its isolated contact types), docs/stability.md; dt_over_limit = run.dt / dt_crit.
  double dt_crit = std::numeric_limits<double>::infinity();
  double dt_over_limit = 0;
  // The relaxed state and its contact network (output.packings; null when not kept). Copies
  // of the record share it: the final packing and biaxial row 0 are one state.
  std::shared_ptr<const Snapshot> packing;
};

struct CompactionSample {
  std::uint64_t jump, step;
  double time, width, height, phi, pressure_wall;  // dynamic wall pressure after the jump
};

struct Probe {  // a relaxed fork of the compaction path (pressure_target)
  std::uint64_t jump;
  double phi_before_relax;
  Relaxed r;
};

struct CurvePoint {  // pressure_curve
  double phi_target;
  std::uint64_t jump;
  std::uint64_t sample;  // 0 .. protocol.samples - 1 (particles.seed + sample)
  Relaxed r;
};

struct BiaxialPoint {
  double eps_yy;                            // imposed: 1 - H / H0 (compression positive)
  double sigma_xx, sigma_yy;                // stress of the chosen kind, compression positive
  double eps_xx_interior, eps_yy_interior;  // fitted to the disks of the interior window
  Relaxed r;
};

// min, median (the lower middle one), max of the steps of the relaxations; zeros when none.
struct StepStats {
  std::uint64_t min = 0, median = 0, max = 0;
};

// What a protocol run found: its packings and paths, and the run's own results (the
// moduli, the counts of its relaxations), whose writers are made from their declarations
// (driver/protocol/path_quantities.hpp, run_quantities()).
struct ProtocolResult {
  bool has_final = false;  // final holds the measurement of the relaxed packing
  Relaxed final;
  std::vector<CompactionSample> compaction;
  std::vector<Probe> probes;
  bool pressure_bracketed = false;  // pressure_target: a probe below the target was found
  std::vector<CurvePoint> curve;
  std::vector<PhiC> phi_c_samples;  // per sample, each with its own fit and interval errors
  PhiC phi_c;                       // one sample: its estimate; several: mean and sample SD
  std::vector<BiaxialPoint> biaxial;
  double E = std::numeric_limits<double>::quiet_NaN();
  double nu = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t relax_guard_hits = 0;  // relaxations that stopped at max_relax_steps
  std::uint64_t relaxations = 0;
  std::uint64_t relax_steps_total = 0;     // on the main path and in forks
  std::uint64_t steps_total = 0;           // every step run, main path and forks
  std::vector<std::uint64_t> relax_steps;  // steps of each relaxation, in the order run
  StepStats relax_stats;                   // of relax_steps, updated with it
  std::uint64_t literal_static = 0;        // relaxations that also met total KE < ke_threshold
  std::uint64_t unjammed = 0;              // relaxations that ended unjammed (not guard hits)
  double dt_over_limit = 0;                // the largest over every measured packing
  // The time series' path: the step at which it leaves the compaction for the relaxed fork
  // that became the run's state (none: kNoBranch), the jump of that fork (pressure_target),
  // and the main-path samples of the compaction after that step, which the run left.
  static constexpr std::uint64_t kNoBranch = std::numeric_limits<std::uint64_t>::max();
  std::uint64_t branch_step = kNoBranch;
  std::uint64_t chosen_jump = 0;
  TimeSeries discarded;
};

StepStats step_stats(std::vector<std::uint64_t> steps);

class RunGuard;      // driver/run/run_guard.hpp
class Checkpointer;  // driver/output/checkpoint.hpp
class Trajectory;    // driver/output/trajectory.hpp
class Archive;
struct Bag;

// Checkpoint contents (driver/output/checkpoint.hpp): the results of a protocol so far.
void io(Archive& a, Relaxed& r);
void io(Archive& a, PhiC& c);
void io(Archive& a, ProtocolResult& r);

// Runs the protocol of the scene on sys (which ends as the last state of the run: the
// relaxed packing, or the last biaxial increment). Every step, on the main path and in
// forks, goes through the one step loop (driver/run/step_loop.hpp) with these hooks:
// main-path samples into ts every `every` steps; the guard (a failure throws GuardStop; each
// main-path sample that passed is kept as the last good state); checkpoints of the whole
// state (main system, forks, stored states, the phases' state of protocol_state.hpp,
// results so far) when due; stop requests (Interrupted). Throws RunFailure (non-finite
// state, phi_max passed). With resume (a checkpoint read into a bag, whose system and time
// series are already in sys and ts), the protocol continues where that checkpoint was taken.
// With a trajectory: frames every output.snapshot_every main-path steps, after each jump of
// the main path and at each measured packing (docs/trajectories.md).
ProtocolResult run_protocol(const Scene& scene, System& sys, Backend& backend, TimeSeries& ts, std::uint64_t every,
                            bool progress, RunGuard* guard = nullptr, Checkpointer* checkpoints = nullptr,
                            Bag* resume = nullptr, Trajectory* trajectory = nullptr,
                            std::atomic<std::uint64_t>* particle_steps = nullptr);

}  // namespace jamdem
