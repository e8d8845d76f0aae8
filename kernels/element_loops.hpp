#pragma once
// The integrator's element loops (velocity-Verlet kicks and drifts, the Adams store,
// predictor and corrector, the displacement since the last list build), written once over
// a value type T and its lane traits L: T = double with Lanes<double> (kernels/value_ops.hpp)
// for the scalar reference (kernels/step_kernels.hpp) and the one-lane "omp" kernels, T an
// xsimd batch with the traits of backends/lanes/xsimd_traits.hpp for the SIMD lanes. Both
// thus run the same IEEE operations in the same order per element, by construction.
// L provides W (lanes per value), load and store of W consecutive doubles, and bits (a
// mask as one bit per lane). A loop over [i0, i1) steps by W: the lane kernels run to the
// padded size (padding slots have zero inverse mass), the reference to n.
// Every member depends on T and L, so an instruction-set translation unit instantiates its
// own copies and no inline code compiled with its flags can be picked for another
// (backends/lanes/lane_kernels.hpp).
#include <cstddef>

#include "kernels/integrators.hpp"
#include "kernels/step_view.hpp"
#include "kernels/value_ops.hpp"

namespace jamdem::kernels {

// Runs f.template operator()<M>() for the run-time order m (1..kMaxAdamsOrder), so the
// loops over the history are unrolled (a run-time m made them 20x slower).
template <class Fn>
inline void with_order(int m, Fn&& f) {
  switch (m) {
    case 1:
      f.template operator()<1>();
      break;
    case 2:
      f.template operator()<2>();
      break;
    case 3:
      f.template operator()<3>();
      break;
    case 4:
      f.template operator()<4>();
      break;
    default:
      f.template operator()<5>();
      break;
  }
}

template <class T, class L = Lanes<T>>
struct ElementLoops {
  static constexpr int W = L::W;

  // max over [i0, i1) of |r - r_ref|^2, NaN if any is NaN (a maximum has no order, so any
  // grouping gives the same value). Whole vectors first, the rest one by one.
  static double max_disp2(const double* x, const double* y, const double* xr, const double* yr, std::size_t i0,
                          std::size_t i1) {
    using ops::select;
    T m(0.0);
    unsigned nan = 0;
    std::size_t i = i0;
    for (; i + W <= i1; i += W) {
      const T dx = L::load(x + i) - L::load(xr + i), dy = L::load(y + i) - L::load(yr + i);
      const T d2 = dx * dx + dy * dy;
      nan |= L::bits(d2 != d2);
      m = select(d2 > m, d2, m);
    }
    alignas(64) double lanes[W];
    L::store(lanes, m);
    double r = 0.0;
    for (int l = 0; l < W; ++l) r = lanes[l] > r ? lanes[l] : r;
    for (; i < i1; ++i) {
      const double dx = x[i] - xr[i], dy = y[i] - yr[i];
      const double d2 = dx * dx + dy * dy;
      nan |= d2 != d2;
      r = d2 > r ? d2 : r;
    }
    return nan ? __builtin_nan("") : r;
  }

  // ---- velocity Verlet ----
  // v += dt/2 F/m, x += dt v (and w, theta without the variant's rotation left out).
  static void verlet_kick_drift(const StepView& v, std::size_t i0, std::size_t i1) {
    const T dt(v.dt), h(0.5 * v.dt);
    for (std::size_t i = i0; i < i1; i += W) {
      const T vx = L::load(v.vx + i) + h * (L::load(v.fx + i) * L::load(v.inv_mass + i));
      const T vy = L::load(v.vy + i) + h * (L::load(v.fy + i) * L::load(v.inv_mass + i));
      L::store(v.vx + i, vx);
      L::store(v.vy + i, vy);
      L::store(v.x + i, L::load(v.x + i) + dt * vx);
      L::store(v.y + i, L::load(v.y + i) + dt * vy);
      if (v.rotation) {
        const T w = L::load(v.omega + i) + h * (L::load(v.tq + i) * L::load(v.inv_inertia + i));
        L::store(v.omega + i, w);
        L::store(v.theta + i, L::load(v.theta + i) + dt * w);
      }
    }
  }

  // v += dt/2 F/m (and w).
  static void verlet_kick(const StepView& v, std::size_t i0, std::size_t i1) {
    const T h(0.5 * v.dt);
    for (std::size_t i = i0; i < i1; i += W) {
      L::store(v.vx + i, L::load(v.vx + i) + h * (L::load(v.fx + i) * L::load(v.inv_mass + i)));
      L::store(v.vy + i, L::load(v.vy + i) + h * (L::load(v.fy + i) * L::load(v.inv_mass + i)));
      if (v.rotation)
        L::store(v.omega + i, L::load(v.omega + i) + h * (L::load(v.tq + i) * L::load(v.inv_inertia + i)));
    }
  }

  // ---- Adams-Bashforth-Moulton ----
  // Without rotation (kernels/variant.hpp) theta and omega are left as they are.
  static bool integrated(const StepView& v, int q) { return v.rotation || !kQuantityArrays[q].rotational; }

  // The arrays of quantity q in v: the quantity, and rate and inv of its derivative.
  struct Arrays {
    double* value;
    const double* rate;
    const double* inv;  // null: the derivative is rate itself
  };
  static Arrays arrays(const StepView& v, int q) {
    const QuantityArrays& a = kQuantityArrays[q];
    return Arrays{v.*a.value, v.*a.rate, a.inv ? v.*a.inv : nullptr};
  }
  // The derivative of quantity q at slot i: vx, vy, omega, fx/m, fy/m or tq/I.
  static T derivative(const Arrays& a, std::size_t i) {
    return a.inv ? L::load(a.rate + i) * L::load(a.inv + i) : L::load(a.rate + i);
  }

  static int ring_slot(const StepView& v, int j) { return ((v.head - j) % v.order + v.order) % v.order; }  // f_{n-j}

  // Stores the derivative at the current state into ring slot `slot`.
  static void adams_store(const StepView& v, std::size_t i0, std::size_t i1, int slot) {
    Arrays a[kNumQuantities];
    for (int q = 0; q < kNumQuantities; ++q) a[q] = arrays(v, q);
    for (std::size_t i = i0; i < i1; i += W)
      for (int q = 0; q < kNumQuantities; ++q)
        if (integrated(v, q)) L::store(v.hist[q][slot] + i, derivative(a[q], i));
  }

  // y0 <- y_n; y <- AB_m prediction.
  static void adams_predict(const StepView& v, std::size_t i0, std::size_t i1, int m) {
    with_order(m, [&]<int M>() {
      for (int q = 0; q < kNumQuantities; ++q) {
        if (!integrated(v, q)) continue;
        double* y = arrays(v, q).value;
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
    });
  }

  // y <- AM_{m+1} correction from y0, f_p (forces just evaluated at the predicted state) and
  // the m stored derivatives; then f_p is written into ring slot `new_slot`. Quantities run
  // in the order x, y, theta, vx, vy, omega, so the velocities that are the derivatives of
  // the positions are read before they are corrected.
  static void adams_correct(const StepView& v, std::size_t i0, std::size_t i1, int m, int new_slot) {
    correct_pass<false>(v, i0, i1, m, new_slot);
  }

  // adams_correct at the full order m (the ring already holds m derivatives), then the next
  // step's AB_m prediction from the corrected y and the ring as it now stands (f_p, then the
  // m - 1 newest of the old ring), into v.pred: the same operations on the same values as
  // adams_predict in the next step, without reading y and the ring again.
  static void adams_correct_predict(const StepView& v, std::size_t i0, std::size_t i1, int m, int new_slot) {
    correct_pass<true>(v, i0, i1, m, new_slot);
  }

  template <bool Ahead>
  static void correct_pass(const StepView& v, std::size_t i0, std::size_t i1, int m, int new_slot) {
    with_order(m, [&]<int M>() {
      for (int q = 0; q < kNumQuantities; ++q) {
        if (!integrated(v, q)) continue;
        const Arrays a = arrays(v, q);
        double* y = a.value;
        double* yp = v.pred[q];
        const double* y0 = v.y0[q];
        const double* h[M];
        for (int j = 0; j < M; ++j) h[j] = v.hist[q][ring_slot(v, j)];
        double* hn = v.hist[q][new_slot];
        for (std::size_t i = i0; i < i1; i += W) {
          const T fp = derivative(a, i);
          T f[M + 1];  // f[1..M]: the ring before this step; f[0..M-1]: the ring after it
          for (int j = 0; j < M; ++j) f[j + 1] = L::load(h[j] + i);
          const T yc = jamdem::adams_correct(M, v.dt, L::load(y0 + i), fp, f + 1);
          L::store(y + i, yc);
          L::store(hn + i, fp);
          if constexpr (Ahead) {
            f[0] = fp;
            L::store(yp + i, jamdem::adams_predict(M, v.dt, yc, f));
          }
        }
      }
    });
  }
};

}  // namespace jamdem::kernels
