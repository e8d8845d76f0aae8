#pragma once
// Runtime guards (docs/stability.md): checks of a state that stop a run with a clear
// message instead of letting it go on wrong. They only read the System, so a guarded run
// has the same bits as an unguarded one.
//
//   non-finite  a NaN or Inf in x, y, theta, vx, vy, omega, fx, fy or torque
//               (reported: the particle id, the quantity, its value)
//   overlap     a disk-disk overlap beyond max_overlap_fraction of the smaller radius, or
//               a disk-wall overlap beyond that fraction of the disk's radius. The
//               default 1.9 stops a pair of equal disks just before their centres meet
//               (overlap 2 r: the contact normal is lost and the disks would pass through
//               each other); the soft gas of the default scene reaches 1.6-1.8 by the law
//               as printed. For packings, where overlaps are small, a tighter limit
//               (--max-overlap 0.2) catches trouble much earlier.
//   box         the box narrower or lower than the largest diameter (walls compressed
//               below a diameter: no disk fits)
//   step        a displacement per step |v| dt larger than max_step_fraction * skin: the
//               neighbour list would be rebuilt every step and a contact can begin and
//               end between two force evaluations
//   history     the contact-history hash larger than max_history_bytes (its next doubling
//               would be refused)
//   oscillation (OscillationWatch, stateful) a period-2 oscillation: a velocity component
//               or spin that flips its sign at every step for kOscillationSteps steps in a
//               row without decaying by more than 1% per step. A stable integrator damps
//               every mode near the Nyquist frequency; one past its limit on the stiffest
//               mode of the contact network grows or keeps it there (docs/stability.md).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kernels/system.hpp"

namespace jamdem {

struct GuardLimits {
  bool enabled = true;
  std::uint64_t every = 10;  // the run loop checks every `every` steps (and at each sample)
  double max_overlap_fraction = 1.9;
  double max_step_fraction = 0.5;
  std::size_t max_history_bytes = 0;  // 0: half the physical memory
};

struct GuardFailure {
  std::string kind;  // non-finite | overlap | box | step | history
  std::uint64_t step = 0;
  std::int64_t id = -1;  // particle id (-1: none)
  std::string quantity;  // for non-finite: x, y, theta, vx, vy, omega, fx, fy, torque
  std::string message;   // one line, names the step, particle and limit; what to do about it
                         // is the driver's to say (driver/run/guard_words.hpp), in its terms
};

// Bytes of the contact-history hash (keys and values) at its current capacity.
std::size_t history_bytes(const ContactHistory& h);
// max_history_bytes with 0 resolved to half the physical memory.
std::size_t history_limit(const GuardLimits& lim);

// The first failed guard in the order of the list above; within one guard the particle
// with the smallest id (so the report does not depend on storage order).
std::optional<GuardFailure> check_guards(const System& s, const GuardLimits& lim);

// The oscillation guard. It watches windows of kOscillationWindow consecutive steps that
// begin at multiples of kOscillationEvery (a few percent of the steps, so its cost stays
// small) and must see every step of a window: observe() after each step. A change of the
// system watched (a fork) or a gap in the steps starts the count afresh.
constexpr std::uint64_t kOscillationEvery = 1000, kOscillationWindow = 80, kOscillationSteps = 50;
class OscillationWatch {
 public:
  std::optional<GuardFailure> observe(const System& s);

 private:
  // The storage was permuted since the last step (a list build reorders by cell): the
  // counts move with the particles; false when the particles are not the same ones.
  bool follow_permutation(const Particles& p);

  const System* sys_ = nullptr;
  std::uint64_t last_step_ = 0;
  std::vector<std::uint32_t> ids_;                 // the particle id of each slot at the last step
  std::array<std::vector<double>, 3> prev_;        // by slot: vx, vy, omega at the last step
  std::array<std::vector<std::uint64_t>, 3> run_;  // consecutive undamped sign flips, by slot
  std::vector<std::uint32_t> slot_of_;             // scratch of follow_permutation
  std::vector<std::uint64_t> moved_u_;
  std::vector<double> moved_d_;
};

}  // namespace jamdem
