#pragma once
// Implementation of LaneKernels over a value type T: double or xsimd::batch<double, A>.
// Include only inside an anonymous namespace of an ISA translation unit.
#include <algorithm>
#include <cstdint>

#include "backends/lanes/lane_kernels.hpp"
#include "kernels/contact_law.hpp"
#include "kernels/integrators.hpp"

namespace jamdem::lanes {

// Lane traits: W lanes; load/store of W consecutive values; gather by 32-bit index;
// masks to bools.
template <class T>
struct Traits;

template <>
struct Traits<double> {
  static constexpr int W = 1;
  using Mask = bool;
  using Index = std::uint32_t;
  static double load(const double* p) { return *p; }
  static void store(double* p, double v) { *p = v; }
  static Index index(const std::uint32_t* idx) { return idx[0]; }
  static double gather(const double* base, Index i) { return base[i]; }
  static Mask first_lanes(std::size_t cnt) { return cnt > 0; }  // lanes [0, cnt) valid
  static Mask both(Mask a, Mask b) { return a && b; }
  static unsigned bits(Mask m) { return m ? 1u : 0u; }
};

template <class T>
struct Impl {
  using L = Traits<T>;
  static constexpr int W = L::W;
  using Mask = typename L::Mask;

  static void pair_compute(const StepView& v, bool advance, std::size_t k0, std::size_t k1,
                           const PairOut& o) {
    using ops::select;
    for (std::size_t k = k0; k < k1; k += W) {
      const std::size_t cnt = std::min<std::size_t>(W, k1 - k);
      alignas(64) std::uint32_t ti[W], tj[W];
      const std::uint32_t* pi = v.pi + k;
      const std::uint32_t* pj = v.pj + k;
      const bool tail = cnt < static_cast<std::size_t>(W);
      if (tail) {  // unused lanes read slot 0 and are masked off
        for (std::size_t l = 0; l < static_cast<std::size_t>(W); ++l) {
          ti[l] = l < cnt ? pi[l] : 0u;
          tj[l] = l < cnt ? pj[l] : 0u;
        }
        pi = ti;
        pj = tj;
      }
      const auto ii = L::index(pi);
      const auto jj = L::index(pj);
      const T di = L::gather(v.diameter, ii), dj = L::gather(v.diameter, jj);
      const auto g = pair_geometry(L::gather(v.x, ii) - L::gather(v.x, jj),
                                   L::gather(v.y, ii) - L::gather(v.y, jj), di, dj);
      const Mask touch = tail ? L::both(g.touching, L::first_lanes(cnt)) : g.touching;
      const T spin = (di * L::gather(v.omega, ii) + dj * L::gather(v.omega, jj)) * T(0.5);
      alignas(64) double uold[W];
      const double* up = v.ut + k;
      if (tail) {
        for (std::size_t l = 0; l < static_cast<std::size_t>(W); ++l) uold[l] = l < cnt ? up[l] : 0.0;
        up = uold;
      }
      const auto r = contact_law(v.law, advance ? v.dt : 0.0, g.nx, g.ny, g.delta,
                                 L::gather(v.vx, ii) - L::gather(v.vx, jj),
                                 L::gather(v.vy, ii) - L::gather(v.vy, jj), spin, T(0.5) * di,
                                 T(0.5) * dj, L::load(up));
      L::store(o.fx + k, r.fx);
      L::store(o.fy + k, r.fy);
      L::store(o.ti + k, r.ti);
      L::store(o.tj + k, r.tj);
      const unsigned tb = L::bits(touch);
      for (std::size_t l = 0; l < cnt; ++l) o.touch[k + l] = (tb >> l) & 1u;
      if (advance) {
        const T un = select(touch, r.u, T(0.0));
        if (!tail) {
          L::store(v.ut + k, un);
        } else {
          alignas(64) double tmp[W];
          L::store(tmp, un);
          for (std::size_t l = 0; l < cnt; ++l) v.ut[k + l] = tmp[l];
        }
        for (std::size_t l = 0; l < cnt; ++l) v.active[k + l] = (tb >> l) & 1u;
      }
    }
  }

  // pair_compute, then the touching lanes of each block added to fx, fy, tq in list order
  // (the reference order), for one thread: no per-pair buffers are read back.
  static void pair_scatter(const StepView& v, bool advance, std::size_t k0, std::size_t k1,
                           const PairOut& o) {
    constexpr std::size_t kChunk = 64;  // a few blocks per call, so their latencies overlap
    for (std::size_t k = k0; k < k1; k += kChunk) {
      const std::size_t e = std::min<std::size_t>(k + kChunk, k1);
      pair_compute(v, advance, k, e, o);
      for (std::size_t q = k; q < e; ++q) {
        if (!o.touch[q]) continue;
        const std::uint32_t i = v.pi[q], j = v.pj[q];
        v.fx[i] += o.fx[q];
        v.fy[i] += o.fy[q];
        v.tq[i] += o.ti[q];
        v.fx[j] -= o.fx[q];
        v.fy[j] -= o.fy[q];
        v.tq[j] += o.tj[q];
      }
    }
  }

  static void walls(const StepView& v, bool advance, std::size_t i0, std::size_t i1) {
    using ops::select;
    for (std::size_t i = i0; i < i1; i += W) {
      const std::size_t cnt = std::min<std::size_t>(W, i1 - i);
      const Mask ok = L::first_lanes(cnt);
      const T x = L::load(v.x + i), y = L::load(v.y + i), d = L::load(v.diameter + i);
      const T vx = L::load(v.vx + i), vy = L::load(v.vy + i), w = L::load(v.omega + i);
      T fx = L::load(v.fx + i), fy = L::load(v.fy + i), tq = L::load(v.tq + i);
      const T half_d = T(0.5) * d;
      const T spin = (d * w) * T(0.5);
      // Most slots touch no wall: then the law is skipped (the lanes would be masked off
      // anyway, so the bits are the same) and only the history is cleared.
      const unsigned any = L::bits(L::both(half_d - (x - T(v.xlo)) > T(0.0), ok)) |
                           L::bits(L::both(half_d - (T(v.xhi) - x) > T(0.0), ok)) |
                           L::bits(L::both(half_d - (y - T(v.ylo)) > T(0.0), ok)) |
                           L::bits(L::both(half_d - (T(v.yhi) - y) > T(0.0), ok));
      if (any == 0) {
        if (advance)
          for (int wall = 0; wall < kNumWalls; ++wall) {
            L::store(v.wall_ut[wall] + i, T(0.0));
            for (std::size_t l = 0; l < cnt; ++l) v.wall_active[wall][i + l] = 0;
          }
        continue;
      }
      for (int wall = 0; wall < kNumWalls; ++wall) {
        T dist;
        switch (wall) {
          case 0: dist = x - T(v.xlo); break;
          case 1: dist = T(v.xhi) - x; break;
          case 2: dist = y - T(v.ylo); break;
          default: dist = T(v.yhi) - y; break;
        }
        const T delta = half_d - dist;
        const Mask touch = L::both(delta > T(0.0), ok);
        const auto r = contact_law(v.law, advance ? v.dt : 0.0, T(kWallNormalX[wall]), T(kWallNormalY[wall]), delta,
                                   vx, vy, spin, half_d, T(0.0), L::load(v.wall_ut[wall] + i));
        fx = select(touch, fx + r.fx, fx);
        fy = select(touch, fy + r.fy, fy);
        tq = select(touch, tq + r.ti, tq);
        if (advance) {
          L::store(v.wall_ut[wall] + i, select(touch, r.u, T(0.0)));
          const unsigned tb = L::bits(touch);
          for (std::size_t l = 0; l < cnt; ++l) v.wall_active[wall][i + l] = (tb >> l) & 1u;
        }
      }
      L::store(v.fx + i, fx);
      L::store(v.fy + i, fy);
      L::store(v.tq + i, tq);
    }
  }

  static void verlet_first(const StepView& v, std::size_t i0, std::size_t i1) {
    const T dt(v.dt), h(0.5 * v.dt);
    for (std::size_t i = i0; i < i1; i += W) {
      const T vx = L::load(v.vx + i) + h * (L::load(v.fx + i) * L::load(v.inv_mass + i));
      const T vy = L::load(v.vy + i) + h * (L::load(v.fy + i) * L::load(v.inv_mass + i));
      const T w = L::load(v.omega + i) + h * (L::load(v.tq + i) * L::load(v.inv_inertia + i));
      L::store(v.vx + i, vx);
      L::store(v.vy + i, vy);
      L::store(v.omega + i, w);
      L::store(v.x + i, L::load(v.x + i) + dt * vx);
      L::store(v.y + i, L::load(v.y + i) + dt * vy);
      L::store(v.theta + i, L::load(v.theta + i) + dt * w);
    }
  }

  static void verlet_second(const StepView& v, std::size_t i0, std::size_t i1) {
    const T h(0.5 * v.dt);
    for (std::size_t i = i0; i < i1; i += W) {
      L::store(v.vx + i, L::load(v.vx + i) + h * (L::load(v.fx + i) * L::load(v.inv_mass + i)));
      L::store(v.vy + i, L::load(v.vy + i) + h * (L::load(v.fy + i) * L::load(v.inv_mass + i)));
      L::store(v.omega + i, L::load(v.omega + i) + h * (L::load(v.tq + i) * L::load(v.inv_inertia + i)));
    }
  }

  // f = (vx, vy, omega, fx/m, fy/m, tq/I) at slot i, as in kernels::derivative.
  static void derivative(const StepView& v, std::size_t i, T f[6]) {
    f[0] = L::load(v.vx + i);
    f[1] = L::load(v.vy + i);
    f[2] = L::load(v.omega + i);
    f[3] = L::load(v.fx + i) * L::load(v.inv_mass + i);
    f[4] = L::load(v.fy + i) * L::load(v.inv_mass + i);
    f[5] = L::load(v.tq + i) * L::load(v.inv_inertia + i);
  }

  static double* state(const StepView& v, int q) {
    double* const a[6] = {v.x, v.y, v.theta, v.vx, v.vy, v.omega};
    return a[q];
  }

  static int ring_slot(const StepView& v, int j) { return ((v.head - j) % v.order + v.order) % v.order; }

  static void adams_store(const StepView& v, std::size_t i0, std::size_t i1, int slot) {
    for (std::size_t i = i0; i < i1; i += W) {
      T f[6];
      derivative(v, i, f);
      for (int q = 0; q < 6; ++q) L::store(v.hist[q][slot] + i, f[q]);
    }
  }

  template <int M>
  static void adams_predict_m(const StepView& v, std::size_t i0, std::size_t i1) {
    for (int q = 0; q < 6; ++q) {
      double* y = state(v, q);
      double* y0 = v.y0[q];
      const double* h[M];
      for (int j = 0; j < M; ++j) h[j] = v.hist[q][ring_slot(v, j)];
      for (std::size_t i = i0; i < i1; i += W) {
        T f[M];
        for (int j = 0; j < M; ++j) f[j] = L::load(h[j] + i);
        const T yn = L::load(y + i);
        L::store(y0 + i, yn);
        L::store(y + i, jamdem::adams_predict(M, v.dt, yn, f));
      }
    }
  }

  // Quantities in the order x, y, theta, vx, vy, omega: position derivatives (velocities)
  // are read before the velocities are corrected.
  template <int M>
  static void adams_correct_m(const StepView& v, std::size_t i0, std::size_t i1, int new_slot) {
    for (int q = 0; q < 6; ++q) {
      double* y = state(v, q);
      const double* y0 = v.y0[q];
      const double* h[M];
      for (int j = 0; j < M; ++j) h[j] = v.hist[q][ring_slot(v, j)];
      double* hn = v.hist[q][new_slot];
      const double* vel = q == 0 ? v.vx : q == 1 ? v.vy : v.omega;
      const double* force = q == 3 ? v.fx : q == 4 ? v.fy : v.tq;
      const double* inv = q == 5 ? v.inv_inertia : v.inv_mass;
      const bool is_position = q < 3;
      for (std::size_t i = i0; i < i1; i += W) {
        const T fp = is_position ? L::load(vel + i) : L::load(force + i) * L::load(inv + i);
        T f[M];
        for (int j = 0; j < M; ++j) f[j] = L::load(h[j] + i);
        L::store(y + i, jamdem::adams_correct(M, v.dt, L::load(y0 + i), fp, f));
        L::store(hn + i, fp);
      }
    }
  }

  static void adams_predict(const StepView& v, std::size_t i0, std::size_t i1, int m) {
    switch (m) {
      case 1: adams_predict_m<1>(v, i0, i1); break;
      case 2: adams_predict_m<2>(v, i0, i1); break;
      case 3: adams_predict_m<3>(v, i0, i1); break;
      case 4: adams_predict_m<4>(v, i0, i1); break;
      default: adams_predict_m<5>(v, i0, i1); break;
    }
  }

  static void adams_correct(const StepView& v, std::size_t i0, std::size_t i1, int m, int new_slot) {
    switch (m) {
      case 1: adams_correct_m<1>(v, i0, i1, new_slot); break;
      case 2: adams_correct_m<2>(v, i0, i1, new_slot); break;
      case 3: adams_correct_m<3>(v, i0, i1, new_slot); break;
      case 4: adams_correct_m<4>(v, i0, i1, new_slot); break;
      default: adams_correct_m<5>(v, i0, i1, new_slot); break;
    }
  }

  static LaneKernels table(const char* isa) {
    return LaneKernels{isa, W, &pair_compute, &pair_scatter, &walls, &verlet_first, &verlet_second,
                       &adams_store, &adams_predict, &adams_correct};
  }
};

}  // namespace jamdem::lanes
