#pragma once
// Measurements of a (relaxed) packing, from the state alone. Single-threaded, every sum in
// a fixed order (kernels/reduction.hpp) over storage or list order, so two states with the
// same bits give the same numbers whatever backend produced them.
//
// Definitions (docs/scenes.md, [measure]):
// - Contact: a disk-disk pair of the neighbour list with overlap (|r_ij| < d_i/2 + d_j/2),
//   a disk-wall contact with overlap; forces are those implied by the stored u^t (dt = 0).
// - Interior window: the box shrunk by `window` * d_max on every side (paper: 2 d); along
//   a periodic axis the whole box (no margin, no edge): in a box periodic in both axes
//   the window is the box, phi the total disk area / box area and the virial stress sums
//   every contact, with minimum-image branch vectors l.
// - phi: sum of the exact areas of the disks clipped to the window / window area (with
//   one periodic axis, a disk's images along it are clipped too).
// - Virial stress of the window: sigma_ab = (1/A) [ sum_i m_i v_ia v_ib (centre in the
//   window) + sum over disk-disk contacts whose contact point lies in the window of
//   l_a f_b ], l = r_i - r_j, f = force on i. Compression is positive: a repulsive contact
//   gives l.f > 0. pressure_virial = (sigma_xx + sigma_yy) / 2.
// - Wall pressure: sum of -F^n on the wall / wall length (as Observables::wall_pressure);
//   0 for the walls of a periodic axis (there are none), and pressure_wall is the mean
//   over the walls that exist (0 in a box periodic in both axes).
// - Z = 2 C / N with C the disk-disk contacts. Rattlers: a disk with fewer than
//   `rattler_min_contacts` contacts (disk-disk with non-rattlers, plus walls) is a rattler;
//   removal is repeated until no disk changes. Z_no_rattlers = 2 C' / N', C' the contacts
//   between non-rattlers, N' the non-rattlers (0 when N' = 0).
// - psi_6 (the paper's interbond definition): for every disk with at least two disk-disk
//   contacts, its bonds in angular order and theta_jk the angle between consecutive bonds
//   (they sum to 2 pi); psi_6 = | sum_i sum_<jk> exp(6 i theta_jk) | / N_bond, N_bond the
//   number of angles summed. Wall contacts are not bonds.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/system.hpp"

namespace jamdem {

struct MeasureOptions {
  double window = 2.0;           // window margin in units of the largest diameter
  int rattler_min_contacts = 3;  // fewer contacts than this: rattler
};

// Along a periodic axis of the box the window spans the whole box length, and measure()
// counts every point as inside along that axis (centres may be up to skin/2 outside between
// list builds) and disks with their periodic images (interior_phi).
struct Window {
  double xlo, xhi, ylo, yhi;
  double area() const { return (xhi - xlo) * (yhi - ylo); }
  bool contains(double x, double y) const { return x >= xlo && x <= xhi && y >= ylo && y <= yhi; }
  // contains() with a periodic axis of b taken as all inside
  bool contains(const Box& b, double x, double y) const {
    return (b.periodic_x || (x >= xlo && x <= xhi)) && (b.periodic_y || (y >= ylo && y <= yhi));
  }
};

struct Measurement {
  double phi = 0;  // interior packing fraction
  Window window{};
  std::array<double, kNumWalls> wall_pressure{};
  double pressure_wall = 0;                                       // mean of the walls that exist
  double sigma_xx = 0, sigma_xy = 0, sigma_yx = 0, sigma_yy = 0;  // virial stress of the window
  double pressure_virial = 0;                                     // (sigma_xx + sigma_yy) / 2
  double z = 0;                                                   // 2 C / N
  double z_no_rattlers = 0;                                       // 2 C' / N'
  double rattler_fraction = 0;                                    // rattlers / N
  std::size_t n_contacts = 0;                                     // disk-disk
  std::size_t n_wall_contacts = 0;
  double psi6 = 0;
  std::size_t n_bond_angles = 0;
  double kinetic_energy = 0;  // translational + rotational
  double time = 0;
  std::uint64_t step = 0;
};

// Area of the disk of radius r centred at (cx, cy) inside the rectangle w (exact).
double clipped_disk_area(double cx, double cy, double r, const Window& w);
// The interior window of the box for a margin of `margin` (absolute length).
Window interior_window(const Box& b, double margin);
double interior_phi(const System& s, const Window& w);
// Total kinetic energy (translational + rotational), fixed-order sums as in Observables.
double kinetic_energy(const System& s);
// The same without the rotational energy of disks that touch nothing (flags of the last
// force evaluation): a free disk keeps its spin exactly, so that energy can never decay.
double kinetic_energy_without_free_spin(const System& s);
// psi_6 from an explicit contact list of slots (pairs a[k]-b[k]) and centres.
double psi6_from_bonds(const System& s, const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b,
                       std::size_t* n_angles = nullptr);

struct NetworkBalance;
// with_psi6 = false leaves psi_6 at 0 (it sorts every disk's bonds); with balance, the
// network balance below is filled from the same pass over the contacts.
Measurement measure(const System& s, const MeasureOptions& opt = {}, bool with_psi6 = true,
                    NetworkBalance* balance = nullptr);

// Rattlers by iterative removal (see above): contacts[i] counts disk i's contacts (walls
// included), ca/cb the disk-disk contacts. 1 for a rattler.
std::vector<std::uint8_t> find_rattlers(std::size_t n, const std::vector<std::uint32_t>& ca,
                                        const std::vector<std::uint32_t>& cb, std::vector<int> contacts,
                                        int min_contacts);

// The rattlers of the state's contacts (as in measure()), 1 per rattler, by slot.
std::vector<std::uint8_t> rattler_flags(const System& s, const MeasureOptions& opt = {});

// Force and torque balance of the load-bearing network (the disks left after rattler
// removal), from the forces of the contacts as in measure(): for each non-rattler its net
// force |sum F| and net torque |sum T| / (d_i / 2) over its contacts (disk-disk and wall),
// both relative to the mean contact force |F| over the contacts between non-rattlers (and
// their wall contacts). Their largest values are force_imbalance and torque_imbalance.
// Kinetic energy (translational + rotational) of the network and of the rattlers apart.
// Storage-order loops, sums in list order: the same bits on every backend.
struct NetworkBalance {
  double force_imbalance = 0;   // max over the network of |F_net| / mean contact force
  double torque_imbalance = 0;  // max over the network of |T_net| / (d_i/2) / mean contact force
  double mean_contact_force = 0;
  double ke_network = 0, ke_rattlers = 0;
  std::size_t rattlers = 0, network_contacts = 0;
  std::int64_t worst_force_id = -1;  // the disk with the largest net force
};
NetworkBalance network_balance(const System& s, const MeasureOptions& opt = {});

// What the network balance and measure() find without evaluating a contact force, with
// the same bits: the rattlers (contacts found by their geometry alone), the kinetic energy
// of the network and of the rattlers, the mean wall pressure (pressure_wall of measure();
// the law runs for the wall contacts only). A relaxation is judged static only when the
// network's kinetic energy is below its threshold, so while it is not the pair forces need
// not be evaluated (driver/protocol/relax.cpp).
struct NetworkKinetics {
  std::size_t rattlers = 0;
  double ke_network = 0, ke_rattlers = 0;
  double pressure_wall = 0;
};
NetworkKinetics network_kinetics(const System& s, const MeasureOptions& opt = {});

}  // namespace jamdem
