#pragma once
// Helpers shared by the tests: build a System from an explicit list of disks, run it.
#include <cmath>
#include <numbers>
#include <ostream>
#include <vector>

#include "backends/backend.hpp"
#include "kernels/system.hpp"

namespace jamdem {

// How GoogleTest prints an integrator parameter (in failure messages and in the
// "# GetParam() = ..." that gtest_discover_tests appends to the ctest names of suites with
// named parameters): without it, a scoped enum prints as "1-byte object <00>". ADL finds
// PrintTo only in the enum's own namespace, hence jamdem, not jamdem::test.
inline void PrintTo(IntegratorKind k, std::ostream* os) {
  *os << (k == IntegratorKind::Adams ? "Adams" : "Verlet");
}

}  // namespace jamdem

namespace jamdem::test {

struct Disk {
  std::uint32_t id;
  double x, y, vx, vy, omega, d;
};

struct Setup {
  double width = 20.0;
  ContactParams law{};
  IntegratorKind integrator = IntegratorKind::Adams;
  double dt = 0.022;
  int order = 3;
  double skin = 0.3;
  int reorder_every = 1;
  double density = 1.0;
};

inline void make_system(System& s, const std::vector<Disk>& disks, const Setup& st) {
  s.p.resize(disks.size());
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const Disk& d = disks[i];
    s.p.id[i] = d.id;
    s.p.x[i] = d.x;
    s.p.y[i] = d.y;
    s.p.vx[i] = d.vx;
    s.p.vy[i] = d.vy;
    s.p.omega[i] = d.omega;
    s.p.set_disk(i, d.d, st.density);
  }
  s.box = Box{0.0, st.width, 0.0, st.width};
  s.law = st.law;
  s.integ.kind = st.integrator;
  s.integ.order = st.order;
  s.integ.dt = st.dt;
  s.nl.skin = st.skin;
  s.reorder_every = st.reorder_every;
  s.step = 0;
  s.prepare();
}

inline double disk_mass(double d, double rho = 1.0) { return std::numbers::pi * d * d / 4.0 * rho; }

// Closed-form linear spring-dashpot collision (paper.md): restitution and contact time.
struct Closed {
  double e, t_contact;
};
inline Closed closed_form(double kn, double eta_n, double meff) {
  const double g = eta_n / (2.0 * meff);
  const double w = std::sqrt(kn / meff - g * g);
  return {std::exp(-std::numbers::pi * g / w), std::numbers::pi / w};
}

// Index of the slot holding particle `id` (storage is reordered by cell).
inline std::size_t slot_of(const System& s, std::uint32_t id) {
  for (std::size_t i = 0; i < s.p.n; ++i)
    if (s.p.id[i] == id) return i;
  return s.p.n;
}

}  // namespace jamdem::test
