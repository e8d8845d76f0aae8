#pragma once
// What `jamdem run` reports when it finishes: the summary lines on stdout and the --json
// line (also the root attribute `summary` of its HDF5 file). The measured quantities of the
// packing come from their declarations (driver/protocol/relaxed_quantities.hpp).
#include <cstdint>
#include <string>

#include "backends/backend.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"

namespace jamdem {

// A finished run, as run_scene holds it.
struct RunReport {
  const Scene& scene;
  const System& sys;
  const Backend& backend;
  const Observables& obs;      // of the final state
  const ProtocolResult& pres;  // empty for protocol.kind = "run"
  bool is_run;
  std::uint64_t steps_run, steps_all;  // main-path steps; every step run, forks included
  double ke0, wall_seconds, particle_steps_per_second;
  const std::string& hash;
};

// The protocol's lines of the summary (its kind, the packing, p(phi), biaxial, relaxations).
void print_protocol(const Scene& sc, const ProtocolResult& r);

// The --json summary line.
std::string run_summary_json(const RunReport& r);

// The summary on stdout; png_note: "" or why the picture was not drawn.
void print_run_summary(const RunReport& r, const std::string& out, const std::string& png, const std::string& png_note);

}  // namespace jamdem
