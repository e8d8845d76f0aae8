#pragma once
// Raw pointers into a System for one step phase. Translation units compiled for a specific
// instruction set (AVX2, AVX-512) see only this plain struct, never std:: containers, so no
// inline library code is compiled there with instructions the CPU might lack.
#include <cstddef>
#include <cstdint>

#include "kernels/box.hpp"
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
  const double *sx, *sy;  // image shifts of the pairs (periodic box; null otherwise)
  double* wall_ut[kNumWalls];
  std::uint8_t* wall_active[kNumWalls];
  Box box;
  ContactParams law;
  // KernelVariant (kernels/variant.hpp): without friction the u^t pointers are null;
  // without rotation omega and theta are not integrated; without damping the contact kernels
  // read no velocity; without polydispersity every disk has the diameter d0.
  bool friction = true, rotation = true, damping = true, polydisperse = true;
  bool periodic = false;  // the pair kernels add the image shifts
  double d0 = 0.0;
  double dt;
  int order, head;
  double* y0[6];
  double* pred[6];  // the next step's prediction (adams_correct_predict)
  double* hist[6][kMaxAdamsOrder];
};

// The arrays each integrated quantity (kernels/integrators.hpp) uses: its own (value) and
// those of its derivative, y' = rate for a position (its velocity) and y' = rate * inv for
// a velocity (force times inverse mass, torque times inverse inertia). Rotational
// quantities are left as they are when the kernel variant leaves rotation out.
struct QuantityArrays {
  double* StepView::*value;
  double* StepView::*rate;
  const double* StepView::*inv;  // null for a position: y' = rate
  bool rotational;
};
inline constexpr QuantityArrays kQuantityArrays[kNumQuantities] = {
    {&StepView::x, &StepView::vx, nullptr, false},                     // kX
    {&StepView::y, &StepView::vy, nullptr, false},                     // kY
    {&StepView::theta, &StepView::omega, nullptr, true},               // kTheta
    {&StepView::vx, &StepView::fx, &StepView::inv_mass, false},        // kVx
    {&StepView::vy, &StepView::fy, &StepView::inv_mass, false},        // kVy
    {&StepView::omega, &StepView::tq, &StepView::inv_inertia, true}};  // kOmega

// Force contributions held back for the boundary slots of one thread's share of the pair
// list (slots that also receive contributions from another share). They are recorded in
// list order, as (slot, fx, fy, tq) to be added, and replayed share by share after all
// shares are done, so each slot still adds its terms in list order.
struct SideBuffer {
  std::uint32_t* slot;
  double *fx, *fy, *tq;
  std::size_t n;  // entries recorded (capacity is known from the list: never exceeded)
};

StepView make_view(System& s);

}  // namespace jamdem
