#pragma once
// A backend is an execution strategy: how the loops over the kernels run (one thread,
// SIMD lanes, OpenMP threads). The physics and the order of every floating-point
// operation are fixed by kernels/; a backend may only change how work is scheduled.
// The sequence of one step is fixed here, in Backend::step, for all backends.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kernels/system.hpp"

namespace jamdem {

struct Observables {
  double kinetic_energy = 0;  // translational + rotational
  double ke_translational = 0;
  double ke_rotational = 0;
  double potential_energy = 0;  // sum 0.5 k_n delta^2 + 0.5 k_t (u^t)^2, pairs and walls
  std::size_t n_pair_contacts = 0;
  std::size_t n_wall_contacts = 0;
  std::array<double, kNumWalls> wall_pressure{};  // sum of -F^n on the wall / its length
  double pressure_wall = 0;                       // mean of the four
  std::size_t n_contacts() const { return n_pair_contacts + n_wall_contacts; }
};

// The phases of Backend::step, in the order a step runs them: Start only when the
// integrator needs a start (first step, after a restart); then Predict, List, Forces,
// Correct (Adams) or KickDrift, List, Forces, Kick (Verlet). List is ensure_list: the
// neighbour list is rebuilt there only when a disk has moved more than skin/2.
enum class StepPhase : std::uint8_t { Start, Predict, KickDrift, List, Forces, Correct, Kick };
const char* phase_name(StepPhase p);  // "start", "predict", "kick-drift", "list", ...

// Sees the System after each phase of Backend::step (driver/studies/divergence.hpp compares two
// copies phase by phase with it). During every phase of a step s.step still counts the
// steps before it; after Correct the Adams ring (head, count) already holds f_p. The
// observer may change the state (a test plants a difference); runs never pass one.
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void after(StepPhase phase, System& s) = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual int threads() const = 0;

  // One time step of the integrator chosen in s.integ.
  void step(System& s);
  // The same step, with observer->after() called after each phase (observer may be null).
  void step(System& s, StepObserver* observer);
  // Rebuilds the neighbour list now (storage may be reordered; history is kept).
  void rebuild(System& s);
  // Observables of the current state, from fixed-order reductions.
  virtual Observables observe(const System& s) = 0;

 protected:
  // Phases of a step. forces(): all contact forces at the current state; with advance,
  // u^t and contact flags are updated (once per step), without it nothing is stored.
  virtual double max_displacement2(const System& s) = 0;
  virtual void build_list(System& s) = 0;
  virtual void forces(System& s, bool advance) = 0;
  virtual void verlet_first(System& s) = 0;
  virtual void verlet_second(System& s) = 0;
  virtual void adams_store(System& s, int slot) = 0;
  virtual void adams_predict(System& s, int m) = 0;
  virtual void adams_correct(System& s, int m, int new_slot) = 0;
  // adams_correct, and the next step's prediction into s.integ.pred.
  virtual void adams_correct_predict(System& s, int m, int new_slot) = 0;

 private:
  void ensure_list(System& s);
  // Adams: the predictor phase, from the prediction the last step made when it holds.
  void predict(System& s, int m);
};

// Whether a step that begins from the prediction the last step made ahead first compares it
// bit for bit with the predictor pass (IntegratorState::pred); throws std::logic_error on a
// difference, which means the state was written between steps without drop_prediction().
// On when JAMDEM_VERIFY_PREDICTION is set in the environment (the test suite runs the
// protocols so).
void set_prediction_check(bool on);

struct BackendInfo {
  std::string name;
  bool compiled;  // in this build
  bool runs;      // compiled and this CPU has what it needs
  std::string note;
};

// How a backend schedules its work; never what it computes (every option gives the same
// bits).
struct BackendOptions {
  // Threaded backends run ranges shorter than this many elements on the calling thread: an
  // OpenMP region costs a few microseconds, more than a small range's work (at N = 1000 two
  // threads were slower than one). 0 splits every range, so that the threaded code paths
  // run on systems of a few disks (the tests).
  std::size_t parallel_min = 8192;
};

// Registry: every backend this build knows, compiled in or not.
std::vector<BackendInfo> list_backends();
// Names: scalar, omp, simd, omp-simd; simd and omp-simd accept ":avx2" or ":avx512" to
// force the instruction set (default: the best this CPU runs). Throws
// std::invalid_argument with the list of backends on an unknown name, a CPU that lacks
// the instruction set, or an unsupported thread count.
std::unique_ptr<Backend> make_backend(const std::string& name, int threads, const BackendOptions& options = {});

}  // namespace jamdem
