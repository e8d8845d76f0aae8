#pragma once
// The protocol's phases, shared by the files of driver/protocol/ only. Each phase reads top
// to bottom as the algorithm it is; where it would have to know whether it runs for the
// first time or after a resume, it asks its own state (protocol_state.hpp) instead: a
// relaxation whose state is active goes on, a compaction whose state is active goes on at
// its jump, a fork that exists is the one being relaxed.
#include <cstdint>

#include "driver/protocol/protocol_state.hpp"
#include "driver/run/step_loop.hpp"

namespace jamdem {

// What every phase works with: the scene, the one step loop, the state and its results.
struct Context {
  const Scene& sc;
  const Scene::Protocol& pr;
  StepLoop& loop;
  ProtocolState& st;
  bool progress;
  ProtocolResult& res() { return st.result; }
  // The pressure the protocol judges by (protocol.pressure: wall mean or virial).
  double judged(const Measurement& m) const { return pr.pressure_virial ? m.pressure_virial : m.pressure_wall; }
  double measure_phi(const System& s) const;
  // A step; the fork being relaxed has its samples kept (st.fork_series).
  void step(System& s, bool main) {
    loop.step(s, main, !main && st.fork && &s == st.fork.get() ? &st.fork_series : nullptr);
  }
  // Starts the fork of s that is relaxed next.
  void begin_fork(const System& s) {
    st.fork = std::make_shared<System>(s);
    st.fork_branch = s.step;
    st.fork_series = TimeSeries{};
  }
  // The fork just relaxed and measured as r, taken out of the state.
  RelaxedFork end_fork(const Relaxed& r) {
    RelaxedFork f{r, std::move(st.fork), st.fork_branch, std::move(st.fork_series)};
    st.fork.reset();
    st.fork_series = TimeSeries{};
    return f;
  }
  // The run's path now leads to the relaxed fork f: the main-path samples after its branch
  // step move to the discarded branch, and its relaxation's samples follow the compaction's.
  void take_path_of(const RelaxedFork& f);
  // The run's path begins again at s (a p(phi) sample that replaces the earlier ones).
  void restart_path(System& s);
};

// Relaxation to a static state by the scene's criterion (relax.cpp): ctx.st.relax holds its
// progress; a fresh one begins when that is not active.
RelaxResult relax(Context& ctx, System& s, const char* what, bool main);
// relax, then the measurement, the state hash and the packing's own stability limit.
Relaxed relax_measure(Context& ctx, System& s, const char* what, bool main);

// Compaction by jumps (compact.cpp): after each jump, after(s, k, phi, p_dyn) decides whether
// to go on (it may relax forks, whose steps the checkpoint takes inside it).
using AfterJump = std::function<bool(System&, std::uint64_t, double, double)>;
void compact(Context& ctx, System& s, double phi_goal, const AfterJump& after);
// A compaction begins at s (its first jump k = 1, phi now), unless one is active.
void begin_compaction(Context& ctx, const System& s);
// Jump ctx.st.compact.k of an active compaction: steps until the step count since its start
// reaches round(k delta_tau / dt), shrinks both sides by (W - delta_w) / W, and records phi
// and the dynamic wall pressure (ctx.st.compact, /compaction on the main path). phi_goal
// only words the progress report.
void compaction_jump(Context& ctx, System& s, double phi_goal);
void compact_to_phi(Context& ctx, System& s);
void compact_to_pressure(Context& ctx, System& s);  // pressure_search.cpp
void pressure_curve(Context& ctx, System& s);       // curve.cpp
void biaxial(Context& ctx, System& s);              // biaxial.cpp
// The next increment of the biaxial test (the first call begins the test from the relaxed
// packing in the results), with E and nu fitted over the rows so far; returns its row.
const BiaxialPoint& biaxial_increment(Context& ctx, System& s);

}  // namespace jamdem
