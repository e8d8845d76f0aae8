#pragma once
// Per-range kernels of one time step. The scalar backend runs each over the full range;
// threaded backends split ranges (on kReduceChunk boundaries where a reduction follows).
// Force accumulation order (the determinism contract): every slot starts from zero, pair
// contributions are added in neighbour-list order (for pair k: +F to i, -F to j), then the
// four walls in wall order.
#include <algorithm>
#include <type_traits>

#include "kernels/contact_law.hpp"
#include "kernels/integrators.hpp"
#include "kernels/system.hpp"

namespace jamdem::kernels {

inline void zero_forces(System& s, std::size_t i0, std::size_t i1) {
  std::fill(s.p.fx.begin() + i0, s.p.fx.begin() + i1, 0.0);
  std::fill(s.p.fy.begin() + i0, s.p.fy.begin() + i1, 0.0);
  std::fill(s.p.tq.begin() + i0, s.p.tq.begin() + i1, 0.0);
}

template <bool Advance>
using SystemRef = std::conditional_t<Advance, System&, const System&>;

// Evaluates pair k of the list with time step dt (observers pass 0: the force implied by
// the stored u^t). With Advance, stores u^t and the contact flag.
template <bool Advance>
inline bool eval_pair(SystemRef<Advance> s, std::size_t k, double dt, LawResult<double>& out) {
  const Particles& p = s.p;
  const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
  const double di = p.diameter[i], dj = p.diameter[j];
  const auto g = pair_geometry(p.x[i] - p.x[j], p.y[i] - p.y[j], di, dj);
  if (!g.touching) {
    if constexpr (Advance) {
      s.nl.ut[k] = 0.0;  // the contact ended (or never began): its history is removed
      s.nl.active[k] = 0;
    }
    return false;
  }
  const double spin = (di * p.omega[i] + dj * p.omega[j]) * 0.5;
  out = contact_law(s.law, dt, g.nx, g.ny, g.delta, p.vx[i] - p.vx[j],
                    p.vy[i] - p.vy[j], spin, 0.5 * di, 0.5 * dj, s.nl.ut[k]);
  if constexpr (Advance) {
    s.nl.ut[k] = out.u;
    s.nl.active[k] = 1;
  }
  return true;
}

template <bool Advance>
inline void pair_forces_scatter(System& s, std::size_t k0, std::size_t k1) {
  Particles& p = s.p;
  LawResult<double> r;
  for (std::size_t k = k0; k < k1; ++k) {
    if (!eval_pair<Advance>(s, k, s.integ.dt, r)) continue;
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    p.fx[i] += r.fx;
    p.fy[i] += r.fy;
    p.tq[i] += r.ti;
    p.fx[j] -= r.fx;
    p.fy[j] -= r.fy;
    p.tq[j] += r.tj;
  }
}

// Disk-wall contact of slot i with wall w.
template <bool Advance>
inline bool eval_wall(SystemRef<Advance> s, std::size_t i, int w, double dt, LawResult<double>& out) {
  const Particles& p = s.p;
  const double di = p.diameter[i];
  const double delta = 0.5 * di - s.box.wall_distance(w, p.x[i], p.y[i]);
  if (!(delta > 0.0)) {
    if constexpr (Advance) {
      s.wall.ut[w][i] = 0.0;
      s.wall.active[w][i] = 0;
    }
    return false;
  }
  const double spin = (di * p.omega[i]) * 0.5;
  out = contact_law(s.law, dt, kWallNormalX[w], kWallNormalY[w], delta, p.vx[i], p.vy[i],
                    spin, 0.5 * di, 0.0, s.wall.ut[w][i]);
  if constexpr (Advance) {
    s.wall.ut[w][i] = out.u;
    s.wall.active[w][i] = 1;
  }
  return true;
}

template <bool Advance>
inline void wall_forces(System& s, std::size_t i0, std::size_t i1) {
  Particles& p = s.p;
  LawResult<double> r;
  for (std::size_t i = i0; i < i1; ++i) {
    for (int w = 0; w < kNumWalls; ++w) {
      if (!eval_wall<Advance>(s, i, w, s.integ.dt, r)) continue;
      p.fx[i] += r.fx;
      p.fy[i] += r.fy;
      p.tq[i] += r.ti;
    }
  }
}

// ---- velocity Verlet ----
inline void verlet_kick_drift(System& s, std::size_t i0, std::size_t i1) {
  Particles& p = s.p;
  const double dt = s.integ.dt, h = 0.5 * s.integ.dt;
  for (std::size_t i = i0; i < i1; ++i) {
    p.vx[i] = p.vx[i] + h * (p.fx[i] * p.inv_mass[i]);
    p.vy[i] = p.vy[i] + h * (p.fy[i] * p.inv_mass[i]);
    p.omega[i] = p.omega[i] + h * (p.tq[i] * p.inv_inertia[i]);
    p.x[i] = p.x[i] + dt * p.vx[i];
    p.y[i] = p.y[i] + dt * p.vy[i];
    p.theta[i] = p.theta[i] + dt * p.omega[i];
  }
}

inline void verlet_kick(System& s, std::size_t i0, std::size_t i1) {
  Particles& p = s.p;
  const double h = 0.5 * s.integ.dt;
  for (std::size_t i = i0; i < i1; ++i) {
    p.vx[i] = p.vx[i] + h * (p.fx[i] * p.inv_mass[i]);
    p.vy[i] = p.vy[i] + h * (p.fy[i] * p.inv_mass[i]);
    p.omega[i] = p.omega[i] + h * (p.tq[i] * p.inv_inertia[i]);
  }
}

// ---- Adams-Bashforth-Moulton ----
// The derivative f = (vx, vy, omega, ax, ay, alpha) of slot i at the current state.
inline void derivative(const Particles& p, std::size_t i, double f[kNumQuantities]) {
  f[kX] = p.vx[i];
  f[kY] = p.vy[i];
  f[kTheta] = p.omega[i];
  f[kVx] = p.fx[i] * p.inv_mass[i];
  f[kVy] = p.fy[i] * p.inv_mass[i];
  f[kOmega] = p.tq[i] * p.inv_inertia[i];
}

inline double* state_array(Particles& p, int q) {
  switch (q) {
    case kX: return p.x.data();
    case kY: return p.y.data();
    case kTheta: return p.theta.data();
    case kVx: return p.vx.data();
    case kVy: return p.vy.data();
    default: return p.omega.data();
  }
}

// Stores the derivative at the current state into ring slot `slot`.
inline void adams_store(System& s, std::size_t i0, std::size_t i1, int slot) {
  for (std::size_t i = i0; i < i1; ++i) {
    double f[kNumQuantities];
    derivative(s.p, i, f);
    for (int q = 0; q < kNumQuantities; ++q) s.integ.hist[q][slot][i] = f[q];
  }
}

// y0 <- y_n; y <- AB_m prediction.
inline void adams_predict_range(System& s, std::size_t i0, std::size_t i1, int m) {
  IntegratorState& in = s.integ;
  int slot[kMaxAdamsOrder];
  for (int j = 0; j < m; ++j) slot[j] = in.ring_slot(j);
  for (int q = 0; q < kNumQuantities; ++q) {
    double* y = state_array(s.p, q);
    double* y0 = in.y0[q].data();
    for (std::size_t i = i0; i < i1; ++i) {
      double f[kMaxAdamsOrder] = {};
      for (int j = 0; j < m; ++j) f[j] = in.hist[q][slot[j]][i];
      y0[i] = y[i];
      y[i] = adams_predict(m, in.dt, y[i], f);
    }
  }
}

// y <- AM_{m+1} correction from y0, f_p (forces just evaluated at the predicted state) and
// the m stored derivatives; then f_p is written into ring slot `new_slot`.
inline void adams_correct_range(System& s, std::size_t i0, std::size_t i1, int m, int new_slot) {
  IntegratorState& in = s.integ;
  int slot[kMaxAdamsOrder];
  for (int j = 0; j < m; ++j) slot[j] = in.ring_slot(j);
  for (std::size_t i = i0; i < i1; ++i) {
    double fp[kNumQuantities];
    derivative(s.p, i, fp);
    for (int q = 0; q < kNumQuantities; ++q) {
      double f[kMaxAdamsOrder] = {};
      for (int j = 0; j < m; ++j) f[j] = in.hist[q][slot[j]][i];
      state_array(s.p, q)[i] = adams_correct(m, in.dt, in.y0[q][i], fp[q], f);
      in.hist[q][new_slot][i] = fp[q];
    }
  }
}

}  // namespace jamdem::kernels
