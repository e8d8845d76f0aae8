#pragma once
// Per-range kernels of one time step. The scalar backend runs each over the full range;
// threaded backends split ranges (on kReduceChunk boundaries where a reduction follows).
// Force accumulation order (the determinism contract): every slot starts from zero, pair
// contributions are added in neighbour-list order (for pair k: +F to i, -F to j), then the
// four walls in wall order.
#include <algorithm>
#include <type_traits>

#include "kernels/contact_law.hpp"
#include "kernels/element_loops.hpp"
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
// F: the kernel variant's features (kernels/features.hpp). Without friction u^t is not kept
// and the law has no tangential part; without damping no velocity is read; without
// polydispersity every disk has the variant's diameter.
template <class F>
inline double diameter_of(const System& s, std::uint32_t i) {
  if constexpr (F::polydisperse) return s.p.diameter[i];
  return s.variant.diameter;
}

template <bool Advance, class F = GeneralFeatures, LawOutput Out = LawOutput::Forces>
inline bool eval_pair(SystemRef<Advance> s, std::size_t k, double dt, LawResult<double>& out) {
  const Particles& p = s.p;
  const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
  const double di = diameter_of<F>(s, i), dj = diameter_of<F>(s, j);
  double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
  if constexpr (F::periodic) {  // minimum image (kernels/neighbor_list.hpp)
    dx = dx + s.nl.sx[k] * s.box.width();
    dy = dy + s.nl.sy[k] * s.box.height();
  }
  const auto g = pair_geometry(dx, dy, di, dj);
  if (!g.touching) {
    if constexpr (Advance) {
      if constexpr (F::friction) s.nl.ut[k] = 0.0;  // the contact ended (or never began): its history is removed
      s.nl.active[k] = 0;
    }
    return false;
  }
  if constexpr (F::friction) {
    const double spin = (di * p.omega[i] + dj * p.omega[j]) * 0.5;
    out = contact_law<double, F, Out>(
        s.law, dt, {g.nx, g.ny, g.delta, p.vx[i] - p.vx[j], p.vy[i] - p.vy[j], spin, 0.5 * di, 0.5 * dj, s.nl.ut[k]});
  } else if constexpr (F::damping) {
    out = contact_law<double, F, Out>(s.law, 0.0,
                                      {g.nx, g.ny, g.delta, p.vx[i] - p.vx[j], p.vy[i] - p.vy[j], 0.0, 0.0, 0.0, 0.0});
  } else {
    out = contact_law<double, F, Out>(s.law, 0.0, {g.nx, g.ny, g.delta, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0});
  }
  if constexpr (Advance) {
    if constexpr (F::friction) s.nl.ut[k] = out.u;
    s.nl.active[k] = 1;
  }
  return true;
}

template <bool Advance, class F = GeneralFeatures>
inline void pair_forces_scatter(System& s, std::size_t k0, std::size_t k1) {
  Particles& p = s.p;
  LawResult<double> r;
  for (std::size_t k = k0; k < k1; ++k) {
    // Without Advance (the start-up evaluation) the force is that of the stored u^t.
    if (!eval_pair<Advance, F>(s, k, Advance ? s.integ.dt : 0.0, r)) continue;
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    p.fx[i] += r.fx;
    p.fy[i] += r.fy;
    if constexpr (F::friction) p.tq[i] += r.ti;
    p.fx[j] -= r.fx;
    p.fy[j] -= r.fy;
    if constexpr (F::friction) p.tq[j] += r.tj;
  }
}

// Disk-wall contact of slot i with wall w; walls is s.box.wall_box() (a wall of a periodic
// axis never touches).
template <bool Advance, class F = GeneralFeatures, LawOutput Out = LawOutput::Forces>
inline bool eval_wall_in(SystemRef<Advance> s, const Box& walls, std::size_t i, int w, double dt,
                         LawResult<double>& out) {
  const Particles& p = s.p;
  const double di = diameter_of<F>(s, static_cast<std::uint32_t>(i));
  const double delta = 0.5 * di - walls.plane_distance(w, p.x[i], p.y[i]);
  if (!(delta > 0.0)) {
    if constexpr (Advance) {
      if constexpr (F::friction) s.wall.ut[w][i] = 0.0;
      s.wall.active[w][i] = 0;
    }
    return false;
  }
  if constexpr (F::friction) {
    const double spin = (di * p.omega[i]) * 0.5;
    out = contact_law<double, F, Out>(
        s.law, dt, {kWallNormalX[w], kWallNormalY[w], delta, p.vx[i], p.vy[i], spin, 0.5 * di, 0.0, s.wall.ut[w][i]});
  } else {
    const double vx = F::damping ? p.vx[i] : 0.0, vy = F::damping ? p.vy[i] : 0.0;
    out =
        contact_law<double, F, Out>(s.law, 0.0, {kWallNormalX[w], kWallNormalY[w], delta, vx, vy, 0.0, 0.0, 0.0, 0.0});
  }
  if constexpr (Advance) {
    if constexpr (F::friction) s.wall.ut[w][i] = out.u;
    s.wall.active[w][i] = 1;
  }
  return true;
}

// The same for one contact, the wall box made at the call.
template <bool Advance, class F = GeneralFeatures, LawOutput Out = LawOutput::Forces>
inline bool eval_wall(SystemRef<Advance> s, std::size_t i, int w, double dt, LawResult<double>& out) {
  return eval_wall_in<Advance, F, Out>(s, s.box.wall_box(), i, w, dt, out);
}

template <bool Advance, class F = GeneralFeatures>
inline void wall_forces(System& s, std::size_t i0, std::size_t i1) {
  Particles& p = s.p;
  LawResult<double> r;
  const Box walls = s.box.wall_box();
  for (std::size_t i = i0; i < i1; ++i) {
    for (int w = 0; w < kNumWalls; ++w) {
      if (!eval_wall_in<Advance, F>(s, walls, i, w, Advance ? s.integ.dt : 0.0, r)) continue;
      p.fx[i] += r.fx;
      p.fy[i] += r.fy;
      if constexpr (F::friction) p.tq[i] += r.ti;
    }
  }
}

// Observer evaluations (dt = 0, nothing stored) in the system's kernel variant.
inline bool observe_pair(const System& s, std::size_t k, LawResult<double>& out) {
  return with_variant(s.variant, [&]<class F>() { return eval_pair<false, F>(s, k, 0.0, out); });
}
inline bool observe_wall(const System& s, std::size_t i, int w, LawResult<double>& out) {
  return with_variant(s.variant, [&]<class F>() { return eval_wall<false, F>(s, i, w, 0.0, out); });
}

// ---- integrator loops ----
// Written once over the value type in kernels/element_loops.hpp and shared with the lane
// kernels; here over the full range of doubles, on a view of the system at the call.
using ScalarLoops = ElementLoops<double>;

inline void verlet_kick_drift(System& s, std::size_t i0, std::size_t i1) {
  ScalarLoops::verlet_kick_drift(make_view(s), i0, i1);
}
inline void verlet_kick(System& s, std::size_t i0, std::size_t i1) { ScalarLoops::verlet_kick(make_view(s), i0, i1); }
// Stores the derivative at the current state into ring slot `slot`.
inline void adams_store(System& s, std::size_t i0, std::size_t i1, int slot) {
  ScalarLoops::adams_store(make_view(s), i0, i1, slot);
}
inline void adams_predict_range(System& s, std::size_t i0, std::size_t i1, int m) {
  ScalarLoops::adams_predict(make_view(s), i0, i1, m);
}
inline void adams_correct_range(System& s, std::size_t i0, std::size_t i1, int m, int new_slot) {
  ScalarLoops::adams_correct(make_view(s), i0, i1, m, new_slot);
}

}  // namespace jamdem::kernels
