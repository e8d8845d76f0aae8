#pragma once
// HDF5 output of a run (layout in docs/hdf5.md). The file is written under a temporary
// name and renamed when complete, so an aborted run never leaves a file that looks whole.
#include <hdf5.h>

#include <functional>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/scene/scene.hpp"

namespace jamdem {

struct TimeSeries {
  std::vector<std::uint64_t> step;
  std::vector<double> time, kinetic_energy, potential_energy, pressure_wall;
  std::vector<std::uint64_t> n_contacts;
  void add(std::uint64_t st, double t, const Observables& o) {
    step.push_back(st);
    time.push_back(t);
    kinetic_energy.push_back(o.kinetic_energy);
    potential_energy.push_back(o.potential_energy);
    pressure_wall.push_back(o.pressure_wall);
    n_contacts.push_back(o.n_contacts());
  }
};

// Writes more groups into the open file before it is marked complete (a protocol's
// measurements: driver/protocol/protocol_h5.hpp); empty: none.
using ExtraGroups = std::function<void(hid_t file)>;

// last: called after everything else is written (the root's status may be replaced there).
void write_run_h5(const std::string& path, const Scene& scene, const System& s, const TimeSeries& ts,
                  const std::string& summary_json, const ExtraGroups& extra = {}, const ExtraGroups& last = {});

}  // namespace jamdem
