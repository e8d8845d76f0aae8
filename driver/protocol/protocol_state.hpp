#pragma once
// What a protocol run needs to go on from a checkpoint, one small struct per phase. The
// algorithms (protocol_internal.hpp) keep their loop counters and stored states here and
// nowhere else, and start a phase only when its struct says it has not begun; a run that
// resumes loads these structs and calls the same algorithms, which then continue where
// the checkpoint was taken. A checkpoint is only ever taken before a step, and every step
// of a protocol is in a compaction or a relaxation, so these are the only places a run can
// be resumed. Serialised under /protocol of the checkpoint (docs/checkpoint.md).
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "driver/protocol/protocol.hpp"

namespace jamdem {

class Archive;

inline constexpr std::uint64_t kNever = std::numeric_limits<std::uint64_t>::max();

// The relaxation that is running (on the main system or on a fork).
struct RelaxState {
  bool active = false;                    // begun and not finished
  std::uint64_t steps = 0;                // steps of it so far
  double ke_start = 0;                    // the relaxation's KE at its start (for the ETA)
  std::vector<double> p_hist;             // judged pressure at the last judgements (every 100 steps), oldest first
  std::uint64_t judged_at = kNever;       // relaxation step of the last judgement
  double measure_start = 0;               // the criterion's measure at the start (for the ETA)
  std::uint64_t unjammed_since = kNever;  // step since which no judgement found a network
  double fire_alpha = 0;                  // protocol.relaxation = "fire": the mixing, and the
  std::uint64_t fire_downhill = 0;        // steps since the power F.v was last <= 0
};

// The compaction that is running: jump k is next, or (in_after) done and being decided on.
struct CompactState {
  bool active = false, in_after = false;
  std::uint64_t start = 0, k = 0;       // the step it began at, the jump
  double phi0 = 0, phi = 0, p_dyn = 0;  // interior phi at the start and after jump k; wall p then
};

// A relaxed fork that may become the run's state: its measurement, the relaxed system, the
// step it branched off the compaction at and the samples of its relaxation (from there on).
struct RelaxedFork {
  Relaxed r;
  std::shared_ptr<System> system;
  std::uint64_t branch_step = 0;
  TimeSeries series;
};

// protocol.pressure_target: the stored jump states, the probes relaxed so far and the bracket.
struct PressureSearch {
  std::deque<std::pair<std::uint64_t, System>> kept;  // the last keep_states jump states
  std::map<std::uint64_t, RelaxedFork> probed;
  std::uint64_t next_probe = 0, below = 0, above = 0;
  double dyn_threshold = 0;  // the dynamic pressure at which the next probe is due
};

// pressure_curve: the sample being compacted and its next target.
struct CurveState {
  std::uint64_t sample = 0;
  std::size_t next = 0, first = 0;  // next target; the sample's first point in the result
  RelaxedFork last_fork;            // the last relaxed point (the run ends as it)
};

// The biaxial test: its reference height and the interior disks it fits the strain to.
struct BiaxialState {
  bool started = false;
  bool jumped = false;  // increment k's walls have moved; its relaxation runs
  double h0 = 0;
  int k = 1;  // the increment
  std::vector<std::uint32_t> ids;
  std::vector<double> x0, y0;
};

enum class Stage : int { Protocol = 0, Biaxial = 1, Done = 2 };

struct ProtocolState {
  Stage stage = Stage::Protocol;
  int phase = 0;          // compact to phi: 0 compaction, 1 final relaxation; to pressure: 0, 1 bisection
  bool main_path = true;  // compaction steps feed the time series and /compaction
  RelaxState relax;
  CompactState compact;
  std::shared_ptr<System> fork;   // the fork being relaxed (a probe or a p(phi) point)
  double fork_phi = 0;            // a probe's phi before its relaxation
  std::uint64_t fork_branch = 0;  // the step the fork was made at
  TimeSeries fork_series;         // its relaxation's samples so far
  PressureSearch search;
  CurveState curve;
  BiaxialState biaxial;
  ProtocolResult result;
};

// The state a protocol run starts with.
ProtocolState initial_state(const Scene& scene);

void io(Archive& a, ProtocolState& st);

}  // namespace jamdem
