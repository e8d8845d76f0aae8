#pragma once
// The contact law of the paper, equations (1)-(2), written once over a value type T.
//
//   n = r_ij/|r_ij|, t = z x n = (-n_y, n_x), r_ij = r_i - r_j, v_ij = v_i - v_j
//   v^n = v_ij . n
//   v^t = v_ij . t - (d_i w_i + d_j w_j)/2
//   F^n = -k_n (d_i/2 + d_j/2 - |r_ij|) + eta_n v^n          (force on i: -F^n n)
//   h   = k_t u^t + eta_t v^t,  u^t = integral of v^t since the contact began
//   F^t = min(|h|, mu |F^n|) sign(h)                         (force on i: -F^t t)
//   torque on i and on j: +arm * F^t  (arm = d/2 as printed, or d/2 - delta/2)
//
// u^t is advanced once per force evaluation, u^t <- u^t + v^t dt, before h is formed
// (observers and the start-up evaluation of an integrator pass dt = 0: the force implied
// by the stored u^t).
// Options (docs/model.md, choices 1-2):
//   slip = literal : u^t is never reset (as printed);
//   slip = truncate: on slip, u^t is rescaled so that |k_t u^t + eta_t v^t| = mu |F^n|
//                    (Cundall-Strack; what LAMMPS does);
//   normal_clamp   : F^n = min(F^n, 0), i.e. the normal force is never attractive.
// A disk-wall contact is the same law with a flat partner of infinite mass: d_j = 0,
// v_j = 0, w_j = 0, n the wall's inward normal and delta = d_i/2 - distance.
#include <cstdint>

#include "kernels/features.hpp"
#include "kernels/value_ops.hpp"

namespace jamdem {

enum class SlipRule : std::uint8_t { Literal, Truncate };
enum class TorqueArm : std::uint8_t { HalfDiameter, ContactPoint };

struct ContactParams {
  double kn = 1.0;
  double kt = 0.1;
  double eta_n = 0.35;
  double eta_t = 0.35;
  double mu = 0.4;
  SlipRule slip = SlipRule::Literal;
  bool normal_clamp = false;
  TorqueArm torque_arm = TorqueArm::HalfDiameter;
};

// What one evaluation of the law reads about its contact: unit normal (nx, ny) from j to
// i, overlap delta > 0, relative velocity (dvx, dvy) = v_i - v_j, spin term
// spin = (d_i w_i + d_j w_j)/2, half-diameters hi, hj (the printed torque arms) and the
// stored u^t before this evaluation. A wall is a flat partner: hj = 0, its velocity and
// spin 0 in dvx, dvy, spin.
template <class T>
struct ContactInput {
  T nx, ny;
  T delta;
  T dvx, dvy;
  T spin;
  T hi, hj;
  T u_old;
};

template <class T>
struct LawResult {
  T fx, fy;  // force on i (the partner j receives the negative)
  T ti, tj;  // torque on i and on j
  T fn, ft;  // F^n and F^t as in equations (1)-(2)
  T u;       // u^t after this evaluation
  // Elastic energy of the contact as given, k_n delta^2/2 + k_t (u^t)^2/2 with the stored
  // u^t (the observers' potential energy); the tangential spring counts only with friction
  // (mu = 0 caps F^t at 0: that spring acts on nothing). Filled with LawOutput::WithEnergy,
  // else 0.
  T energy = T(0.0);
};

// What the law returns besides the forces: the step kernels ask for the forces only, the
// observers (kernels/observe.hpp) for the energy too, which is then computed from the same
// inputs; the forces come out with the same bits either way.
enum class LawOutput : std::uint8_t { Forces, WithEnergy };

// Core law for one contact (ContactInput above). F picks the kernel variant
// (kernels/features.hpp, kernels/variant.hpp). Without friction (mu = 0) F^t is +-0 in the
// general law, so it is left out, with u^t, the spin and the torques; the forces come out
// with the same bits (x - (+-0) = x; signed zeros vanish when added to the slot sums, which
// start at +0). Without damping as well (eta_n = 0) the velocity term is left out: dvx, dvy
// are then not read.
template <class T, class F = GeneralFeatures, LawOutput Out = LawOutput::Forces>
inline LawResult<T> contact_law(const ContactParams& p, double dt, const ContactInput<T>& in) {
  using ops::abs;
  using ops::select;
  LawResult<T> r;
  if constexpr (Out == LawOutput::WithEnergy) {
    const T normal = T(0.5 * p.kn) * (in.delta * in.delta);
    const bool tangential = F::friction && !(p.mu == 0.0);
    r.energy = normal + (tangential ? T(0.5 * p.kt) * (in.u_old * in.u_old) : T(0.0));
  }
  if constexpr (!F::friction) {
    T fn = -(T(p.kn) * in.delta);
    if constexpr (F::damping) fn = fn + T(p.eta_n) * (in.dvx * in.nx + in.dvy * in.ny);
    if (p.normal_clamp) fn = select(fn > T(0.0), T(0.0), fn);
    r.fx = -(fn * in.nx);
    r.fy = -(fn * in.ny);
    r.ti = T(0.0);
    r.tj = T(0.0);
    r.fn = fn;
    r.ft = T(0.0);
    r.u = T(0.0);
    (void)dt;
    return r;
  }
  const T vn = in.dvx * in.nx + in.dvy * in.ny;
  const T tx = -in.ny;
  const T ty = in.nx;
  const T vt = (in.dvx * tx + in.dvy * ty) - in.spin;
  T fn = -(T(p.kn) * in.delta) + T(p.eta_n) * vn;
  if (p.normal_clamp) fn = select(fn > T(0.0), T(0.0), fn);
  T u = in.u_old + vt * T(dt);
  const T h = T(p.kt) * u + T(p.eta_t) * vt;
  const T cap = T(p.mu) * abs(fn);
  const auto slipping = abs(h) > cap;
  const T ft = select(slipping, select(h < T(0.0), -cap, cap), h);
  if (p.slip == SlipRule::Truncate && p.kt > 0.0) {
    u = select(slipping, (ft - T(p.eta_t) * vt) / T(p.kt), u);
  }
  T arm_i = in.hi, arm_j = in.hj;
  if (p.torque_arm == TorqueArm::ContactPoint) {
    const T half_delta = T(0.5) * in.delta;
    arm_i = in.hi - half_delta;
    arm_j = in.hj - half_delta;
  }
  r.fx = -(fn * in.nx) - ft * tx;
  r.fy = -(fn * in.ny) - ft * ty;
  r.ti = arm_i * ft;
  r.tj = arm_j * ft;
  r.fn = fn;
  r.ft = ft;
  r.u = u;
  return r;
}

// Geometry of a disk-disk pair: touching iff |r_ij|^2 < (d_i/2 + d_j/2)^2.
// Coincident centres get n = (1, 0) so the law stays finite.
// It comes in two halves so that a kernel can test contact first and finish the geometry
// (sqrt, division) only for touching pairs; pair_geometry is the two in sequence, and the
// halves run the same operations, so either way gives the same bits.
template <class T>
struct PairReach {
  T r2, rsum;
  decltype(T() < T()) touching;
};

template <class T>
inline PairReach<T> pair_reach(T dx, T dy, T di, T dj) {
  PairReach<T> c;
  c.r2 = dx * dx + dy * dy;
  c.rsum = T(0.5) * di + T(0.5) * dj;
  c.touching = c.r2 < c.rsum * c.rsum;
  return c;
}

template <class T>
struct PairNormal {
  T nx, ny, delta;
};

template <class T>
inline PairNormal<T> pair_normal(T dx, T dy, T r2, T rsum) {
  using ops::select;
  using ops::sqrt;  // unqualified, so a SIMD value type finds its own by ADL
  const T r = sqrt(r2);
  const auto nonzero = r > T(0.0);
  const T inv_r = T(1.0) / select(nonzero, r, T(1.0));
  PairNormal<T> g;
  g.nx = select(nonzero, dx * inv_r, T(1.0));
  g.ny = select(nonzero, dy * inv_r, T(0.0));
  g.delta = rsum - r;
  return g;
}

template <class T>
struct PairGeometry {
  T nx, ny, delta;
  decltype(T() < T()) touching;
};

template <class T>
inline PairGeometry<T> pair_geometry(T dx, T dy, T di, T dj) {
  const PairReach<T> c = pair_reach(dx, dy, di, dj);
  const PairNormal<T> q = pair_normal(dx, dy, c.r2, c.rsum);
  return PairGeometry<T>{q.nx, q.ny, q.delta, c.touching};
}

// The four walls of the box, in the fixed order used everywhere (enumeration, history keys,
// reductions): 0 = left (x = xlo), 1 = right (x = xhi), 2 = bottom (y = ylo), 3 = top.
inline constexpr int kNumWalls = 4;
inline constexpr double kWallNormalX[kNumWalls] = {1.0, -1.0, 0.0, 0.0};
inline constexpr double kWallNormalY[kNumWalls] = {0.0, 0.0, 1.0, -1.0};

}  // namespace jamdem
