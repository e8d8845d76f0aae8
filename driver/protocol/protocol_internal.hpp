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
  void step(System& s, bool main) { loop.step(s, main); }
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
void compact_to_phi(Context& ctx, System& s);
void compact_to_pressure(Context& ctx, System& s);  // pressure_search.cpp
void pressure_curve(Context& ctx, System& s);       // curve.cpp
void biaxial(Context& ctx, System& s);              // biaxial.cpp

}  // namespace jamdem
