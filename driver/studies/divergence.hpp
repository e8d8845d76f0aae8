#pragma once
// The first divergence between two backends (or thread counts) on one state: two copies of
// a System are stepped side by side, each by its own backend, and compared bit for bit after
// every phase of every step (Backend::step with a StepObserver, backends/backend.hpp).
// Where state_hash says only that two runs ended apart, this names the step, the phase,
// the particle (by id, never by slot) and the field where the bits first differ
// (docs/ARCHITECTURE.md, "Finding the first divergence"; bench tool jamdem_divergence).
//
// Compared at each phase, in this order (the first difference in it is "the first"):
//   box        the four wall positions
//   x, y, theta, vx, vy, omega, fx, fy, tq    per particle, in id order
//   contact    a pair or wall contact active in one copy only (values 1 / 0)
//   ut         u^t of a contact active in both (0 for both when mu = 0, as state_hash does)
//   y0.Q, f[n-J].Q   Adams: start-of-step state and the J-th newest stored derivative of
//              quantity Q (x, y, theta, vx, vy, omega), for the integrated quantities
//   builds     number of neighbour-list builds
//   list       the list entry K: the ordered id pair (id_i << 32 | id_j), which fixes the
//              order forces are summed in
//   slot       the particle id stored in slot K (storage order)
// Values compare by their bits: -0 and +0 differ, a NaN equals only the same NaN.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"
#include "kernels/system.hpp"

namespace jamdem {

// One side of the comparison: a backend name as make_backend takes it and a thread count.
struct BackendSpec {
  std::string name = "scalar";
  int threads = 1;
  std::size_t parallel_min = BackendOptions{}.parallel_min;  // the schedule of threaded backends
  std::string label() const;                                 // "omp-simd:avx512 x3"
};

// "NAME" or "NAME:THREADS" (threads: a positive integer after the last colon), e.g. "scalar",
// "omp:2", "simd:avx2", "omp-simd:avx512:3". Throws InputError on an empty name or a bad
// thread count; the name itself is checked by make_backend.
BackendSpec parse_backend_spec(const std::string& text);

struct DivergenceOptions {
  // Compare after every phase of a step; false: only after the last phase of each step
  // (faster, names the step but not the phase inside it).
  bool every_phase = true;
  // How many differences of the divergent phase to list beside the first (all are counted).
  std::size_t max_listed = 8;
  // Test hook, empty in real use: called on copy b only, after each phase of each step and
  // before the comparison there, with the step number (1 = the first step taken here). A
  // test plants a difference with it (std::nextafter on one field of one particle) and
  // checks that find_divergence names that step, phase, particle and field. Since the
  // comparison follows at once, a change planted after phase P of step k is reported at
  // (k, P) when every_phase is set, else at the end of step k if it survives till then.
  std::function<void(System& b, std::uint64_t step, StepPhase phase)> perturb_b;
};

struct Difference {
  std::string field;      // "x", ..., "tq", "contact", "ut", "y0.vx", "f[n-1].x", "builds", "list", "slot", "box.xlo"
  std::string where;      // "particle 17", "pair 3-17", "wall 5/left", "list entry 42", "slot 9", "box"
  std::uint32_t id = 0;   // particle id (pair: the smaller id; 0 for box, builds, list, slot)
  std::uint64_t key = 0;  // contact: pair_key / wall_key; list, slot: the index K
  bool real = true;       // a and b are doubles (else integers held exactly in them)
  double a = 0, b = 0;    // the value in copy a and in copy b
  std::uint64_t a_bits = 0, b_bits = 0;  // real: the raw bits; else the integers
};

struct Divergence {
  BackendSpec a, b;
  std::size_t particles = 0;
  std::string integrator;  // "adams" or "verlet"
  std::string kernel;      // KernelVariant::name()
  bool every_phase = true;
  std::uint64_t steps_requested = 0;
  std::uint64_t steps_done = 0;  // steps taken by both copies (the divergent one included)
  bool found = false;
  std::uint64_t step = 0;                // 1-based step of the divergence (1: the first step taken here)
  std::string phase;                     // phase_name() of the phase after which it was seen
  std::uint64_t system_step = 0;         // System::step before the divergent step
  std::size_t count = 0;                 // differing values at that phase
  std::vector<Difference> listed;        // the first max_listed in the order above; listed[0] is the first
  std::uint64_t hash_a = 0, hash_b = 0;  // state_hash of both copies where the comparison stopped

  const Difference& first() const { return listed.front(); }  // when found
};

// Steps copies of s with backends a and b for `steps` steps (or up to the first divergence:
// the divergent step is finished by both, then the comparison stops). Copy a is stepped
// first and its state kept after each compared phase (about the size of the state, once per
// phase: --end-of-step keeps one), copy b is compared with those as it takes the same step.
// Throws std::invalid_argument from make_backend on a backend that does not run here.
Divergence find_divergence(const System& s, const BackendSpec& a, const BackendSpec& b, std::uint64_t steps,
                           const DivergenceOptions& opt = {});
// The same from a scene (driver/scene/setup.hpp build_system: generated particles, kernel variant).
Divergence find_divergence(const Scene& scene, const BackendSpec& a, const BackendSpec& b, std::uint64_t steps,
                           const DivergenceOptions& opt = {});

// The differences between two states as they stand (same scan order; at most max_listed
// kept, all counted). Empty when every compared bit agrees.
std::vector<Difference> compare_states(const System& a, const System& b, std::size_t max_listed,
                                       std::size_t* count = nullptr);

// The report jamdem_divergence prints: "no divergence in N steps ..." or the first
// divergence with both values as %.17g and as hex bits, then the other listed ones.
std::string format_divergence(const Divergence& d);

// Fields a test or the command line may plant into: x, y, theta, vx, vy, omega, fx, fy, tq.
// Returns the array of particle field `name` in p, or nullptr for an unknown name.
AlignedVector<double>* particle_field(Particles& p, const std::string& name);
// Phase by name (phase_name's spelling), nullopt when unknown.
std::optional<StepPhase> parse_phase(const std::string& name);

}  // namespace jamdem
