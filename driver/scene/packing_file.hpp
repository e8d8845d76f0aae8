#pragma once
// A stored packing of a run's HDF5 file as the particles of a new run (particles.file =
// "RUN.h5", particles.packing = "/biaxial/packings/3"; docs/hdf5.md, "Restarting from a
// stored packing"): the disks (position, velocity, rotation, diameter), the box, and the
// tangential history u^t of its contacts, so that a frictional packing keeps the springs
// that hold it. Velocities and spins are those stored; the integrator's history restarts.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace jamdem {

struct StoredPacking {
  std::array<double, 4> box{};  // xlo, xhi, ylo, yhi
  std::vector<std::uint32_t> id;
  std::vector<double> x, y, vx, vy, theta, omega, diameter;
  // contacts with their stored u^t: ids (a wall partner -1 left, -2 right, -3 bottom, -4 top)
  std::vector<std::int64_t> ci, cj;
  std::vector<double> ut;
};

// Whether a particles.file names an HDF5 file (its name ends in .h5 or .hdf5).
bool is_packing_file(const std::string& path);

// The packing under `group` ("" or "/": the file's final /state and /contacts) of the run
// file at path. Throws InputError naming the file, the group and what is missing or wrong.
StoredPacking read_stored_packing(const std::string& path, const std::string& group);

}  // namespace jamdem
