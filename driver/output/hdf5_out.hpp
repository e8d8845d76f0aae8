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
  std::size_t size() const { return step.size(); }
  // f(column of a, the same column of b) for each column, in a fixed order (a and b may be
  // const or not): what treats every column alike (a branch split off, one appended, a
  // checkpoint's copy) names none.
  template <class A, class B, class F>
  static void zip(A& a, B& b, F&& f) {
    f(a.step, b.step);
    f(a.time, b.time);
    f(a.kinetic_energy, b.kinetic_energy);
    f(a.potential_energy, b.potential_energy);
    f(a.pressure_wall, b.pressure_wall);
    f(a.n_contacts, b.n_contacts);
  }
  // The samples after `last` (step > last), removed from this series: the tail of a branch
  // that the run left.
  TimeSeries split_after(std::uint64_t last);
  void append(const TimeSeries& o);
};

// The series' datasets into the open group g, each with `unit` and `description`.
void write_timeseries(hid_t g, const TimeSeries& ts);

// Writes more groups into the open file before it is marked complete (a protocol's
// measurements: driver/protocol/protocol_h5.hpp); empty: none.
using ExtraGroups = std::function<void(hid_t file)>;

// last: called after everything else is written (the root's status may be replaced there).
void write_run_h5(const std::string& path, const Scene& scene, const System& s, const TimeSeries& ts,
                  const std::string& summary_json, const ExtraGroups& extra = {}, const ExtraGroups& last = {});

}  // namespace jamdem
