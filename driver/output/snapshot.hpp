#pragma once
// One state of a System as the output files hold it: the disks in id order (position,
// velocity, rotation, diameter, rattler flag), the box, and the contact network (each
// disk-disk contact in neighbour-list order, then each wall contact by disk and wall, with
// F^n, F^t, u^t and whether it slides). The run's HDF5 file writes its final state and
// every measured packing with write_snapshot_h5; the trajectory writers (LAMMPS dump,
// H5MD) take the same record, so every format shows the same numbers.
#include <hdf5.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/system.hpp"

namespace jamdem {

struct ContactNetwork {
  std::vector<std::int64_t> i, j;  // ids; a wall partner j is -1 left, -2 right, -3 bottom, -4 top
  std::vector<double> fn, ft, ut;  // F^n, F^t of equations (1)-(2) at the state (dt = 0), the stored u^t
  // 1: the contact slides, |F^t| at the Coulomb cap mu |F^n| (to 1e-9 relative: a truncated
  // u^t puts |F^t| at the cap up to rounding); 0 without friction.
  std::vector<std::uint8_t> sliding;
  std::size_t size() const { return i.size(); }
};

struct Snapshot {
  std::uint64_t step = 0;
  double time = 0;
  std::string hash;               // state_hash, 16 hex digits
  std::array<double, 4> box{};    // xlo, xhi, ylo, yhi
  std::vector<std::uint32_t> id;  // ascending; every array below in this order
  std::vector<double> x, y, vx, vy, theta, omega, diameter;
  std::vector<double> fx, fy, torque;  // the forces of the last evaluation, as stored
  std::vector<std::uint8_t> rattler;   // 1: a rattler by the measurement's rule (kernels/measure.hpp)
  ContactNetwork contacts;
  std::size_t n() const { return id.size(); }
};

// The unit system, as every output file's root states it (docs/model.md).
inline constexpr const char* kUnitSystem =
    "dimensionless: length d (the large diameter) = 1, normal stiffness k_n = 1, density rho = 1; time "
    "sqrt(rho d^2 / k_n), force k_n d, pressure and moduli k_n, torque and energy k_n d^2 (docs/model.md)";

class Archive;  // driver/output/checkpoint.hpp
// A checkpoint's copy of a snapshot (every field).
void io(Archive& a, Snapshot& snap);

// The contact network of s at its state (the forces implied by the stored u^t, not advanced).
ContactNetwork contact_network(const System& s);

// The whole record of s (rattler_min_contacts: the measurement's rule, 3 by default).
Snapshot take_snapshot(const System& s, int rattler_min_contacts = 3);

// Writes the snapshot into the open group g as two groups, `state` and `contacts`
// (docs/hdf5.md), every dataset with `unit` and `description` attributes.
void write_snapshot_h5(hid_t g, const Snapshot& snap);

}  // namespace jamdem
