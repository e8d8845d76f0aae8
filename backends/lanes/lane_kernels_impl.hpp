#pragma once
// Implementation of LaneKernels over a value type T: double or xsimd::batch<double, A>.
// Include only inside an anonymous namespace of an ISA translation unit.
#include <algorithm>
#include <cstdint>

#include "backends/lanes/lane_kernels.hpp"
#include "kernels/contact_law.hpp"
#include "kernels/element_loops.hpp"
#include "kernels/integrators.hpp"

namespace jamdem::lanes {

// Lane traits: W lanes; load/store of W consecutive values; gather by 32-bit index;
// masks to bools.
template <class T>
struct Traits;

// Plain doubles: W, Mask, load, store and bits as in the kernels (kernels/value_ops.hpp).
template <>
struct Traits<double> : Lanes<double> {
  using Index = std::uint32_t;
  static Index index(const std::uint32_t* idx) { return idx[0]; }
  static double gather(const double* base, Index i) { return base[i]; }
  static Mask first_lanes(std::size_t cnt) { return cnt > 0; }  // lanes [0, cnt) valid
  static Mask both(Mask a, Mask b) { return a && b; }
  // Compaction: the lanes set in `bits`, in lane order, to dst[0..popcount) (dst has W
  // entries of room; the other entries written are garbage).
  static void compress(double v, unsigned, double* dst) { *dst = v; }
  static void compress_index(Index i, unsigned, std::int64_t* dst) { *dst = i; }
  // The inverse of compress: src[0..popcount) to the lanes set in `bits`, in lane order;
  // 0 in the other lanes. Stored to the first cnt lanes of dst.
  static void expand_store(const double* src, unsigned bits, std::size_t, double* dst) {
    *dst = (bits & 1u) ? *src : 0.0;
  }
  static Index iota_index(std::size_t k) { return static_cast<Index>(k); }  // k, k+1, ...
  static Index load_index64(const std::int64_t* p) { return static_cast<Index>(*p); }
  static constexpr std::int64_t kWindow = 0;  // no window loads (see xsimd_traits.hpp)
  static bool in_window(Index, std::int64_t) { return false; }
  static double load_window(const double* base, Index i, std::int64_t) { return base[i]; }
  struct Window2 {
    bool ok;
  };
  static Window2 window2(Index, std::size_t) { return Window2{false}; }
  static double load_window2(const double* base, const Window2&, Index i) { return base[i]; }
};

// Bit l of b as byte l (0 or 1), for b < 256.
struct ByteLanes {
  std::uint64_t e[256];
  constexpr ByteLanes() : e{} {
    for (unsigned b = 0; b < 256; ++b)
      for (unsigned l = 0; l < 8; ++l) e[b] |= static_cast<std::uint64_t>((b >> l) & 1u) << (8 * l);
  }
};
inline constexpr ByteLanes kByteLanes{};
// Lane flags (one byte per lane) of the first cnt <= W lanes. A full vector is one load or
// store of W bytes; a copy of a variable length would be a byte loop.
template <int W>
inline void store_bits(std::uint8_t* dst, unsigned bits, std::size_t cnt) {
  const std::uint64_t e = kByteLanes.e[bits & 0xFFu];
  if (cnt == static_cast<std::size_t>(W))
    __builtin_memcpy(dst, &e, W);  // little endian: byte l is lane l
  else
    __builtin_memcpy(dst, &e, cnt);
}
template <int W>
inline std::uint64_t load_flags(const std::uint8_t* src, std::size_t cnt) {
  std::uint64_t f = 0;
  if (cnt == static_cast<std::size_t>(W))
    __builtin_memcpy(&f, src, W);
  else
    __builtin_memcpy(&f, src, cnt);
  return f;
}

template <class T>
struct Impl {
  using L = Traits<T>;
  static constexpr int W = L::W;
  using Mask = typename L::Mask;

  // The pair kernel works on chunks of the list in two passes. Pass 1 gathers positions
  // and diameters of every pair, tests contact, records the flags (touch, active; u^t = 0 for
  // pairs not touching) and compacts the touching ones into a stage, in list order. Pass 2
  // finishes geometry and law on full vectors of touching pairs only. A pair's result is
  // made by the same operations as in the reference kernel, so compaction changes no bit.
  static constexpr std::size_t kChunk = 256;

  // Per-slot arrays are padded to a multiple of 8 (kernels/aligned_vector.hpp).
  static std::size_t slots_padded(const StepView& v) { return (v.n + 7) / 8 * 8; }

  // Loads base[i] for the lanes' indices: a window load when they all lie in
  // [first, first + kWindow) and that window is inside [0, bound), else a gather.
  struct Fetch {
    bool window;
    std::int64_t first;
    static Fetch make(const typename L::Index& i, std::int64_t first, std::size_t bound) {
      if constexpr (L::kWindow > 0)
        return Fetch{first + L::kWindow <= static_cast<std::int64_t>(bound) && L::in_window(i, first), first};
      else
        return Fetch{false, first};
    }
    T operator()(const double* base, const typename L::Index& i) const {
      if constexpr (L::kWindow > 0)
        if (window) return L::load_window(base, i, first);
      return L::gather(base, i);
    }
  };
  // The same for indices in two clusters (second members): two windows or a gather.
  struct Fetch2 {
    typename L::Window2 w;
    static Fetch2 make(const typename L::Index& i, std::size_t bound) {
      if constexpr (L::kWindow > 0)
        return Fetch2{L::window2(i, bound)};
      else
        return Fetch2{typename L::Window2{}};  // ok = false
    }
    T operator()(const double* base, const typename L::Index& i) const {
      if constexpr (L::kWindow > 0)
        if (w.ok) return L::load_window2(base, w, i);
      return L::gather(base, i);
    }
  };
  struct Stage {
    alignas(64) std::int64_t k[kChunk + 8], i[kChunk + 8], j[kChunk + 8];
    alignas(64) double dx[kChunk + 8], dy[kChunk + 8], di[kChunk + 8], dj[kChunk + 8], r2[kChunk + 8];
    alignas(64) double fx[kChunk + 8], fy[kChunk + 8], ti[kChunk + 8], tj[kChunk + 8], u[kChunk + 8];
    // Per vector of pass 1 (W list pairs from list position k0 + b W): its touch bits and
    // where its touching pairs begin in the stage; u^t goes back to the list through these.
    unsigned touch[kChunk];
    std::uint32_t first[kChunk];
  };

  // Diameters of the lanes' slots: loaded, or the variant's one diameter.
  template <class F, class Fe, class I>
  static T diameters(const StepView& v, const Fe& fetch, const I& idx) {
    if constexpr (F::polydisperse) return fetch(v.diameter, idx);
    (void)fetch, (void)idx;
    return T(v.d0);
  }

  // Pass 1 over [k0, k1) (at most kChunk pairs); returns the number staged.
  // F: the kernel variant's features (kernels/features.hpp).
  template <class F>
  static std::size_t stage_touching(const StepView& v, bool advance, std::size_t k0, std::size_t k1, Stage& st) {
    std::size_t ns = 0;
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
      const Fetch fi = Fetch::make(ii, pi[0], slots_padded(v));
      const Fetch2 fj = Fetch2::make(jj, slots_padded(v));
      const T di = diameters<F>(v, fi, ii), dj = diameters<F>(v, fj, jj);
      T dx = fi(v.x, ii) - fj(v.x, jj);
      T dy = fi(v.y, ii) - fj(v.y, jj);
      if constexpr (F::periodic) {  // minimum image (kernels/neighbor_list.hpp), as the reference
        dx = dx + L::load(v.sx + k) * T(v.box.width());
        dy = dy + L::load(v.sy + k) * T(v.box.height());
      }
      const auto c = pair_reach(dx, dy, di, dj);
      const Mask touch = tail ? L::both(c.touching, L::first_lanes(cnt)) : c.touching;
      const unsigned tb = L::bits(touch);
      if (advance) store_bits<W>(v.active + k, tb, cnt);
      // u^t of these W pairs is written back after pass 2 (store_ut)
      st.touch[(k - k0) / W] = tb;
      st.first[(k - k0) / W] = static_cast<std::uint32_t>(ns);
      if (tb == 0) continue;
      L::compress_index(L::iota_index(k), tb, st.k + ns);
      L::compress_index(ii, tb, st.i + ns);
      L::compress_index(jj, tb, st.j + ns);
      L::compress(dx, tb, st.dx + ns);
      L::compress(dy, tb, st.dy + ns);
      if constexpr (F::polydisperse) {
        L::compress(di, tb, st.di + ns);
        L::compress(dj, tb, st.dj + ns);
      }
      L::compress(c.r2, tb, st.r2 + ns);
      ns += static_cast<std::size_t>(__builtin_popcount(tb));
    }
    return ns;
  }

  // Pass 2: the law for the ns staged pairs; results (force on i, torques, new u^t) into
  // the stage.
  template <class F>
  static void law_staged(const StepView& v, bool advance, std::size_t ns, Stage& st) {
    for (std::size_t q = ns; q % W != 0; ++q) {  // pad the last vector with a harmless pair
      st.k[q] = st.i[q] = st.j[q] = 0;
      st.dx[q] = st.di[q] = st.dj[q] = st.r2[q] = 1.0;
      st.dy[q] = 0.0;
    }
    for (std::size_t q = 0; q < ns; q += W) {
      const auto ii = L::load_index64(st.i + q);
      const auto jj = L::load_index64(st.j + q);
      const T dx = L::load(st.dx + q), dy = L::load(st.dy + q);
      const T di = F::polydisperse ? L::load(st.di + q) : T(v.d0);
      const T dj = F::polydisperse ? L::load(st.dj + q) : T(v.d0);
      const T rsum = T(0.5) * di + T(0.5) * dj;
      const auto g = pair_normal(dx, dy, L::load(st.r2 + q), rsum);
      const Fetch fi = Fetch::make(ii, st.i[q], slots_padded(v));
      const Fetch2 fj = Fetch2::make(jj, slots_padded(v));
      if constexpr (F::friction) {
        const auto kk = L::load_index64(st.k + q);
        const Fetch fk = Fetch::make(kk, st.k[q], v.npairs);
        const T spin = (di * fi(v.omega, ii) + dj * fj(v.omega, jj)) * T(0.5);
        const auto r = contact_law<T, F>(v.law, advance ? v.dt : 0.0,
                                         {g.nx, g.ny, g.delta, fi(v.vx, ii) - fj(v.vx, jj), fi(v.vy, ii) - fj(v.vy, jj),
                                          spin, T(0.5) * di, T(0.5) * dj, fk(v.ut, kk)});
        L::store(st.fx + q, r.fx);
        L::store(st.fy + q, r.fy);
        L::store(st.ti + q, r.ti);
        L::store(st.tj + q, r.tj);
        L::store(st.u + q, r.u);
      } else {
        const T zero(0.0);
        T dvx = zero, dvy = zero;  // without damping no velocity is fetched
        if constexpr (F::damping) {
          dvx = fi(v.vx, ii) - fj(v.vx, jj);
          dvy = fi(v.vy, ii) - fj(v.vy, jj);
        }
        const auto r = contact_law<T, F>(v.law, 0.0, {g.nx, g.ny, g.delta, dvx, dvy, zero, zero, zero, zero});
        L::store(st.fx + q, r.fx);
        L::store(st.fy + q, r.fy);
      }
    }
  }

  // u^t of the pairs [k0, k1) back into the list, W pairs at a time: the new u^t of the
  // touching ones (pass 2, in stage order), 0 for the others (the contact ended or never
  // began: its history is removed).
  static void store_ut(const StepView& v, std::size_t k0, std::size_t k1, const Stage& st) {
    for (std::size_t k = k0; k < k1; k += W) {
      const std::size_t b = (k - k0) / W;
      L::expand_store(st.u + st.first[b], st.touch[b], std::min<std::size_t>(W, k1 - k), v.ut + k);
    }
  }

  // Adds (fx, fy, tq) to slot i, or records it in side when i is a boundary slot. Without
  // Tq (no friction: torques are +-0) tq is not touched.
  template <bool Tq = true>
  static void add_to(const StepView& v, const std::uint8_t* boundary, SideBuffer* side, std::size_t i, double fx,
                     double fy, double tq) {
    if (boundary && boundary[i]) {
      const std::size_t e = side->n++;
      side->slot[e] = static_cast<std::uint32_t>(i);
      side->fx[e] = fx;
      side->fy[e] = fy;
      side->tq[e] = Tq ? tq : 0.0;
      return;
    }
    v.fx[i] += fx;
    v.fy[i] += fy;
    if constexpr (Tq) v.tq[i] += tq;
  }

  // Pairs [k0, k1): the touching pairs added to fx, fy, tq in list order (the reference
  // order); no per-pair buffers are written or read back. -F is added as the negated value:
  // a - b and a + (-b) are the same IEEE operation.
  static void pair_forces(const StepView& v, bool advance, std::size_t k0, std::size_t k1, const std::uint8_t* boundary,
                          SideBuffer* side) {
    with_features(v.friction, v.damping, v.polydisperse, v.periodic,
                  [&]<class F>() { pair_forces_t<F>(v, advance, k0, k1, boundary, side); });
  }

  template <class F>
  static void pair_forces_t(const StepView& v, bool advance, std::size_t k0, std::size_t k1,
                            const std::uint8_t* boundary, SideBuffer* side) {
    Stage st;
    for (std::size_t c = k0; c < k1; c += kChunk) {
      const std::size_t end = std::min(c + kChunk, k1);
      const std::size_t ns = stage_touching<F>(v, advance, c, end, st);
      if (ns > 0) law_staged<F>(v, advance, ns, st);
      if constexpr (F::friction)
        if (advance) store_ut(v, c, end, st);
      if (ns == 0) continue;         // nothing staged: the stage holds no pair of this chunk
      if constexpr (!F::friction) {  // no torques (they are +-0), no u^t
        for (std::size_t q = 0; q < ns; ++q) {
          add_to<false>(v, boundary, side, static_cast<std::size_t>(st.i[q]), st.fx[q], st.fy[q], 0.0);
          add_to<false>(v, boundary, side, static_cast<std::size_t>(st.j[q]), -st.fx[q], -st.fy[q], 0.0);
        }
      } else if (!boundary) {
        // Consecutive pairs with the same first member (the list is built per first member)
        // sum into registers: the same additions in the same order as into memory, without a
        // store and reload per pair. The second member is never the first (i != j).
        std::size_t ci = static_cast<std::size_t>(st.i[0]);
        double ax = v.fx[ci], ay = v.fy[ci], at = v.tq[ci];
        for (std::size_t q = 0; q < ns; ++q) {
          const std::size_t i = static_cast<std::size_t>(st.i[q]);
          const std::size_t j = static_cast<std::size_t>(st.j[q]);
          if (i != ci) {
            v.fx[ci] = ax;
            v.fy[ci] = ay;
            v.tq[ci] = at;
            ci = i;
            ax = v.fx[i];
            ay = v.fy[i];
            at = v.tq[i];
          }
          ax += st.fx[q];
          ay += st.fy[q];
          at += st.ti[q];
          v.fx[j] -= st.fx[q];
          v.fy[j] -= st.fy[q];
          v.tq[j] += st.tj[q];
        }
        v.fx[ci] = ax;
        v.fy[ci] = ay;
        v.tq[ci] = at;
      } else {
        for (std::size_t q = 0; q < ns; ++q) {
          add_to(v, boundary, side, static_cast<std::size_t>(st.i[q]), st.fx[q], st.fy[q], st.ti[q]);
          add_to(v, boundary, side, static_cast<std::size_t>(st.j[q]), -st.fx[q], -st.fy[q], st.tj[q]);
        }
      }
    }
  }

  static void walls(const StepView& v, bool advance, std::size_t i0, std::size_t i1) {
    with_features(v.friction, v.damping, v.polydisperse, [&]<class F>() { walls_t<F>(v, advance, i0, i1); });
  }

  // The wall kernel works like the pair kernel: pass 1 tests every slot of a chunk against
  // the four walls, keeps the flags and history of the walls not touched, and compacts the
  // touching (slot, wall) entries into a stage, by block and wall in that order (so a slot's
  // walls keep their order); pass 2 runs the law on full vectors of staged entries; pass 3
  // adds the results to fx, fy, tq in stage order. Most slots touch no wall and those that do
  // are spread over many blocks (slots are cell-sorted), so the law runs on about one vector
  // per chunk instead of once per touched block and wall; each entry's result is made by the
  // same operations as in the reference kernel, so no bit changes.
  static constexpr std::size_t kWallChunk = 128;
  struct WallStage {
    static constexpr std::size_t kCap = kNumWalls * kWallChunk + 8;
    alignas(64) std::int64_t slot[kCap];
    alignas(64) int wall[kCap];
    alignas(64) double nx[kCap], ny[kCap], delta[kCap], half_d[kCap], vx[kCap], vy[kCap], spin[kCap], u[kCap];
    alignas(64) double fx[kCap], fy[kCap], tq[kCap], u_new[kCap];
  };

  template <class F>
  static std::size_t stage_walls(const StepView& v, bool advance, std::size_t i0, std::size_t i1, WallStage& st) {
    using ops::select;
    std::size_t ns = 0;
    const Box wb = v.box.wall_box();  // a wall of a periodic axis at -inf / +inf: never touches
    for (std::size_t i = i0; i < i1; i += W) {
      const std::size_t cnt = std::min<std::size_t>(W, i1 - i);
      const Mask ok = L::first_lanes(cnt);
      const T x = L::load(v.x + i), y = L::load(v.y + i);
      const T d = F::polydisperse ? L::load(v.diameter + i) : T(v.d0);
      const T half_d = T(0.5) * d;
      const T dist[kNumWalls] = {wb.plane_distance(0, x, y), wb.plane_distance(1, x, y), wb.plane_distance(2, x, y),
                                 wb.plane_distance(3, x, y)};
      Mask touch[kNumWalls];
      unsigned tbs[kNumWalls], any = 0;
      for (int wall = 0; wall < kNumWalls; ++wall) {
        touch[wall] = L::both(half_d - dist[wall] > T(0.0), ok);
        tbs[wall] = L::bits(touch[wall]);
        any |= tbs[wall];
      }
      // History still flagged for a wall no lane touches is cleared (inactive entries hold
      // u^t = 0 already); most blocks touch no wall and have no flag set.
      const auto clear_untouched = [&]() {
        std::uint64_t flags[kNumWalls], all = 0;
        for (int wall = 0; wall < kNumWalls; ++wall) {
          flags[wall] = tbs[wall] == 0 ? load_flags<W>(v.wall_active[wall] + i, cnt) : 0;
          all |= flags[wall];
        }
        if (all == 0) return;
        for (int wall = 0; wall < kNumWalls; ++wall) {
          if (flags[wall] == 0) continue;
          if constexpr (F::friction)
            for (std::size_t l = 0; l < cnt; ++l) v.wall_ut[wall][i + l] = 0.0;
          store_bits<W>(v.wall_active[wall] + i, 0u, cnt);
        }
      };
      if (advance) clear_untouched();
      if (any == 0) continue;
      T vx(0.0), vy(0.0), spin(0.0);  // without damping no velocity is fetched
      if constexpr (F::damping) {
        vx = L::load(v.vx + i);
        vy = L::load(v.vy + i);
      }
      if constexpr (F::friction) spin = (d * L::load(v.omega + i)) * T(0.5);
      for (int wall = 0; wall < kNumWalls; ++wall) {
        const unsigned tb = tbs[wall];
        if (tb == 0) continue;
        L::compress_index(L::iota_index(i), tb, st.slot + ns);
        L::compress(half_d - dist[wall], tb, st.delta + ns);
        L::compress(half_d, tb, st.half_d + ns);
        L::compress(vx, tb, st.vx + ns);
        L::compress(vy, tb, st.vy + ns);
        if constexpr (F::friction) {
          const T u_old = L::load(v.wall_ut[wall] + i);
          L::compress(u_old, tb, st.u + ns);
          L::compress(spin, tb, st.spin + ns);
          if (advance) L::store(v.wall_ut[wall] + i, select(touch[wall], u_old, T(0.0)));  // rest in pass 3
        }
        if (advance) store_bits<W>(v.wall_active[wall] + i, tb, cnt);
        const std::size_t e = ns + static_cast<std::size_t>(__builtin_popcount(tb));
        for (std::size_t q = ns; q < e; ++q) {
          st.wall[q] = wall;
          st.nx[q] = kWallNormalX[wall];
          st.ny[q] = kWallNormalY[wall];
        }
        ns = e;
      }
    }
    return ns;
  }

  template <class F>
  static void walls_t(const StepView& v, bool advance, std::size_t i0, std::size_t i1) {
    WallStage st;
    for (std::size_t c = i0; c < i1; c += kWallChunk) {
      const std::size_t ns = stage_walls<F>(v, advance, c, std::min(c + kWallChunk, i1), st);
      if (ns == 0) continue;
      for (std::size_t q = ns; q % W != 0; ++q) {  // pad the last vector with a harmless entry
        st.nx[q] = 1.0;
        st.ny[q] = st.delta[q] = st.vx[q] = st.vy[q] = st.spin[q] = st.u[q] = 0.0;
        st.half_d[q] = 0.5;
      }
      for (std::size_t q = 0; q < ns; q += W) {
        const T u_old = F::friction ? L::load(st.u + q) : T(0.0);
        const T spin = F::friction ? L::load(st.spin + q) : T(0.0);
        const auto r =
            contact_law<T, F>(v.law, advance ? v.dt : 0.0,
                              {L::load(st.nx + q), L::load(st.ny + q), L::load(st.delta + q), L::load(st.vx + q),
                               L::load(st.vy + q), spin, L::load(st.half_d + q), T(0.0), u_old});
        L::store(st.fx + q, r.fx);
        L::store(st.fy + q, r.fy);
        if constexpr (F::friction) {
          L::store(st.tq + q, r.ti);
          L::store(st.u_new + q, r.u);
        }
      }
      for (std::size_t q = 0; q < ns; ++q) {
        const std::size_t i = static_cast<std::size_t>(st.slot[q]);
        v.fx[i] += st.fx[q];
        v.fy[i] += st.fy[q];
        if constexpr (F::friction) {
          v.tq[i] += st.tq[q];
          if (advance) v.wall_ut[st.wall[q]][i] = st.u_new[q];
        }
      }
    }
  }

  // The integrator's element loops and the displacement since the list build are written
  // once over the value type (kernels/element_loops.hpp) and shared with the reference.
  using Loops = kernels::ElementLoops<T, L>;
  static double max_disp2(const StepView& v, const double* xr, const double* yr, std::size_t i0, std::size_t i1) {
    return Loops::max_disp2(v.x, v.y, xr, yr, i0, i1);
  }

  static LaneKernels table(const char* isa) {
    return LaneKernels{isa,
                       W,
                       &pair_forces,
                       &walls,
                       &max_disp2,
                       &Loops::verlet_kick_drift,
                       &Loops::verlet_kick,
                       &Loops::adams_store,
                       &Loops::adams_predict,
                       &Loops::adams_correct,
                       &Loops::adams_correct_predict};
  }
};

}  // namespace jamdem::lanes
