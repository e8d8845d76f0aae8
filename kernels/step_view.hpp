#pragma once
// Raw pointers into a System for one step phase. Translation units compiled for a specific
// instruction set (AVX2, AVX-512) see only this plain struct, never std:: containers, so no
// inline library code is compiled there with instructions the CPU might lack.
#include <cstddef>
#include <cstdint>

#include "kernels/contact_law.hpp"
#include "kernels/integrators.hpp"

namespace jamdem {

struct System;

struct StepView {
  std::size_t n = 0;
  double *x, *y, *vx, *vy, *theta, *omega, *fx, *fy, *tq;
  const double *diameter, *inv_mass, *inv_inertia;
  std::size_t npairs = 0;
  const std::uint32_t *pi, *pj;
  double* ut;
  std::uint8_t* active;
  double* wall_ut[kNumWalls];
  std::uint8_t* wall_active[kNumWalls];
  double xlo, xhi, ylo, yhi;
  ContactParams law;
  double dt;
  int order, head;
  double* y0[6];
  double* hist[6][kMaxAdamsOrder];
};

// Per-pair results of the force kernel, padded to a multiple of 8 entries.
struct PairOut {
  double *fx, *fy, *ti, *tj;
  std::uint8_t* touch;
};

StepView make_view(System& s);

}  // namespace jamdem
