#include "kernels/guards.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

namespace jamdem {

namespace {

std::string g(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

constexpr std::uint32_t kNoId = std::numeric_limits<std::uint32_t>::max();

bool any_failure(const System& s, const GuardLimits& lim);

}  // namespace

std::size_t history_bytes(const ContactHistory& h) { return h.capacity() * 2 * sizeof(std::uint64_t); }

std::size_t history_limit(const GuardLimits& lim) {
  if (lim.max_history_bytes > 0) return lim.max_history_bytes;
  static const std::size_t half_memory = [] {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    if (pages <= 0 || page <= 0) return std::size_t{1} << 34;
    return static_cast<std::size_t>(pages) * static_cast<std::size_t>(page) / 2;
  }();
  return half_memory;
}

std::optional<GuardFailure> check_guards(const System& s, const GuardLimits& lim) {
  if (!lim.enabled) return std::nullopt;
  // Fast path: one pass per guard without building anything; the detailed (id-ordered)
  // report only when something failed.
  if (!any_failure(s, lim)) return std::nullopt;
  const Particles& p = s.p;
  const std::string at = "step " + std::to_string(s.step) + " (time " + g(s.time()) + ")";
  GuardFailure f;
  f.step = s.step;

  // non-finite
  {
    const AlignedVector<double>* arrays[] = {&p.x, &p.y, &p.theta, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.tq};
    static const char* const names[] = {"x", "y", "theta", "vx", "vy", "omega", "fx", "fy", "torque"};
    std::uint32_t best = kNoId;
    int best_q = 0;
    double best_v = 0;
    for (int q = 0; q < 9; ++q) {
      const double* a = arrays[q]->data();
      for (std::size_t i = 0; i < p.n; ++i)
        if (!std::isfinite(a[i]) && (p.id[i] < best || (p.id[i] == best && q < best_q))) {
          best = p.id[i];
          best_q = q;
          best_v = a[i];
        }
    }
    if (best != kNoId) {
      f.kind = "non-finite";
      f.id = best;
      f.quantity = names[best_q];
      f.message = at + ": particle id " + std::to_string(best) + " has " + f.quantity + " = " + g(best_v) +
                  " (non-finite); dt = " + g(s.integ.dt) + " may be above the stability limit";
      return f;
    }
  }

  // box
  if (p.n > 0 && (s.box.width() < s.max_diameter || s.box.height() < s.max_diameter)) {
    f.kind = "box";
    f.message = at + ": the box is " + g(s.box.width()) + " x " + g(s.box.height()) +
                ", smaller than the largest diameter " + g(s.max_diameter) + " (walls compressed below a diameter)";
    return f;
  }

  // overlap
  {
    const double fr = lim.max_overlap_fraction;
    std::uint32_t best = kNoId;
    std::string what;
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
      const double ri = 0.5 * p.diameter[i], rj = 0.5 * p.diameter[j];
      const double rmin = ri < rj ? ri : rj;
      const double reach = ri + rj - fr * rmin;             // overlap > fr * rmin  <=>  r < reach
      const double dx = pair_dx(s, k), dy = pair_dy(s, k);  // minimum image in a periodic box
      const double r2 = dx * dx + dy * dy;
      if (!(reach > 0.0 && r2 < reach * reach)) continue;
      const std::uint32_t lo = p.id[i] < p.id[j] ? p.id[i] : p.id[j];
      if (lo >= best) continue;
      best = lo;
      what = "particles id " + std::to_string(p.id[i]) + " and " + std::to_string(p.id[j]) + " overlap by " +
             g(ri + rj - std::sqrt(r2)) + ", more than " + g(fr) + " x the smaller radius " + g(rmin);
    }
    for (std::size_t i = 0; i < p.n; ++i) {
      const double r = 0.5 * p.diameter[i];
      for (int w = 0; w < kNumWalls; ++w) {
        const double delta = r - s.box.wall_distance(w, p.x[i], p.y[i]);
        if (!(delta > fr * r) || p.id[i] >= best) continue;
        static const char* const walls[] = {"left", "right", "bottom", "top"};
        best = p.id[i];
        what = "particle id " + std::to_string(p.id[i]) + " overlaps the " + walls[w] + " wall by " + g(delta) +
               ", more than " + g(fr) + " x its radius " + g(r);
      }
    }
    if (best != kNoId) {
      f.kind = "overlap";
      f.id = best;
      f.message = at + ": " + what + " (limit " + g(fr) + ")";
      return f;
    }
  }

  // displacement per step
  {
    const double lim_d = lim.max_step_fraction * s.nl.skin;
    const double dt = s.integ.dt;
    std::uint32_t best = kNoId;
    double best_d = 0;
    for (std::size_t i = 0; i < p.n; ++i) {
      const double v2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i];
      if (v2 * dt * dt > lim_d * lim_d && p.id[i] < best) {
        best = p.id[i];
        best_d = std::sqrt(v2) * dt;
      }
    }
    if (best != kNoId) {
      f.kind = "step";
      f.id = best;
      f.message = at + ": particle id " + std::to_string(best) + " moves " + g(best_d) + " per step, more than " +
                  g(lim.max_step_fraction) + " x the skin " + g(s.nl.skin) + " (= " + g(lim_d) +
                  "): contacts can be missed";
      return f;
    }
  }

  // history capacity
  {
    const std::size_t bytes = history_bytes(s.history), cap = history_limit(lim);
    if (bytes > cap) {
      f.kind = "history";
      f.message = at + ": the contact-history hash holds " + std::to_string(s.history.size()) + " entries in " +
                  std::to_string(bytes) + " bytes, above the limit of " + std::to_string(cap) + " bytes";
      return f;
    }
  }
  return std::nullopt;
}

namespace {

constexpr std::uint64_t kExponent = 0x7ff0000000000000ull;

// The fast path is boolean: each loop ORs its tests without an early exit, so that the
// compiler vectorises it (gathers for the pair list), and it is compiled for AVX-512 and AVX2
// besides the baseline, chosen when the program starts. No floating-point result is kept,
// only comparisons of values computed by the same IEEE operations, so every version gives
// the same answer as the detailed pass above.
[[gnu::target_clones("avx512f", "avx2", "default")]] bool any_failure_impl(
    const Particles& p, const std::uint32_t* pi, const std::uint32_t* pj, std::size_t npairs, double fr, double lim_v,
    double xlo, double xhi, double ylo, double yhi, const double* sx, const double* sy, double lx, double ly) {
  const std::size_t n = p.n;
  // Non-finite: exponent bits all ones.
  std::uint64_t bad = 0;
  for (const auto* a : {&p.x, &p.y, &p.theta, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.tq}) {
    const double* v = a->data();
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t b;
      std::memcpy(&b, v + i, sizeof b);
      bad |= static_cast<std::uint64_t>((b & kExponent) == kExponent);
    }
  }
  const double* x = p.x.data();
  const double* y = p.y.data();
  const double* d = p.diameter.data();
  if (sx == nullptr) {
    for (std::size_t k = 0; k < npairs; ++k) {
      const std::uint32_t i = pi[k], j = pj[k];
      const double ri = 0.5 * d[i], rj = 0.5 * d[j];
      const double reach = ri + rj - fr * (ri < rj ? ri : rj);
      const double dx = x[i] - x[j], dy = y[i] - y[j];
      // & rather than &&: both tests are computed, so the loop has no branch to vectorise around
      bad |= static_cast<std::uint64_t>((reach > 0.0) & (dx * dx + dy * dy < reach * reach));
    }
  } else {  // periodic box: the minimum image, as the kernels compute it
    for (std::size_t k = 0; k < npairs; ++k) {
      const std::uint32_t i = pi[k], j = pj[k];
      const double ri = 0.5 * d[i], rj = 0.5 * d[j];
      const double reach = ri + rj - fr * (ri < rj ? ri : rj);
      const double dx = (x[i] - x[j]) + sx[k] * lx, dy = (y[i] - y[j]) + sy[k] * ly;
      bad |= static_cast<std::uint64_t>((reach > 0.0) & (dx * dx + dy * dy < reach * reach));
    }
  }
  const double* vx = p.vx.data();
  const double* vy = p.vy.data();
  for (std::size_t i = 0; i < n; ++i) {
    const double r = 0.5 * d[i], inner = (1.0 - fr) * r;
    bad |= static_cast<std::uint64_t>((x[i] - xlo < inner) | (xhi - x[i] < inner) | (y[i] - ylo < inner) |
                                      (yhi - y[i] < inner) | (vx[i] * vx[i] + vy[i] * vy[i] > lim_v * lim_v));
  }
  return bad != 0;
}

bool any_failure(const System& s, const GuardLimits& lim) {
  const Particles& p = s.p;
  if (p.n > 0 && (s.box.width() < s.max_diameter || s.box.height() < s.max_diameter)) return true;
  if (history_bytes(s.history) > history_limit(lim)) return true;
  const double lim_v = lim.max_step_fraction * s.nl.skin / s.integ.dt;
  // no walls on a periodic axis: its ends are never too close
  const double inf = std::numeric_limits<double>::infinity();
  const bool px = s.box.periodic_x, py = s.box.periodic_y, per = s.variant.periodic && s.nl.size() > 0;
  return any_failure_impl(p, s.nl.i.data(), s.nl.j.data(), s.nl.size(), lim.max_overlap_fraction, lim_v,
                          px ? -inf : s.box.xlo, px ? inf : s.box.xhi, py ? -inf : s.box.ylo, py ? inf : s.box.yhi,
                          per ? s.nl.sx.data() : nullptr, per ? s.nl.sy.data() : nullptr, s.box.width(),
                          s.box.height());
}

}  // namespace

namespace {

// One quantity of the watch, by slot: a sign flip that keeps at least 99 % of the magnitude
// extends the slot's run, anything else ends it; the count of runs that reached
// kOscillationSteps. Branch-free over contiguous arrays of one width, so that it vectorises,
// compiled like any_failure_impl (only comparisons, so every version decides alike).
[[gnu::target_clones("avx512f", "avx2", "default")]] std::size_t count_flips(const double* v, double* prev,
                                                                             std::uint64_t* run, std::size_t n) {
  std::size_t flipping = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = v[i], y = prev[i];
    const auto flip = static_cast<std::uint64_t>((x * y < 0) & (std::fabs(x) >= 0.99 * std::fabs(y)));
    const std::uint64_t r = (run[i] + 1) * flip;
    run[i] = r;
    prev[i] = x;
    flipping += r >= kOscillationSteps;
  }
  return flipping;
}

}  // namespace

bool OscillationWatch::follow_permutation(const Particles& p) {
  const std::size_t n = p.n;
  if (std::equal(ids_.begin(), ids_.end(), p.id.begin())) return true;
  std::uint32_t max_id = 0;
  for (std::size_t i = 0; i < n; ++i) max_id = std::max(max_id, std::max(ids_[i], p.id[i]));
  slot_of_.assign(static_cast<std::size_t>(max_id) + 1, kNoId);
  for (std::size_t i = 0; i < n; ++i) slot_of_[ids_[i]] = static_cast<std::uint32_t>(i);
  for (std::size_t i = 0; i < n; ++i)
    if (slot_of_[p.id[i]] == kNoId) return false;  // not a permutation of the same particles
  for (int q = 0; q < 3; ++q) {
    moved_d_.resize(n);
    moved_u_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      moved_d_[i] = prev_[q][slot_of_[p.id[i]]];
      moved_u_[i] = run_[q][slot_of_[p.id[i]]];
    }
    prev_[q].swap(moved_d_);
    run_[q].swap(moved_u_);
  }
  ids_.assign(p.id.begin(), p.id.begin() + static_cast<std::ptrdiff_t>(n));
  return true;
}

std::optional<GuardFailure> OscillationWatch::observe(const System& s) {
  const std::uint64_t phase = s.step % kOscillationEvery;
  if (phase >= kOscillationWindow) {
    sys_ = nullptr;
    return std::nullopt;
  }
  const Particles& p = s.p;
  const std::size_t n = p.n;
  bool fresh = sys_ != &s || s.step != last_step_ + 1 || phase == 0 || ids_.size() != n;
  sys_ = &s;
  last_step_ = s.step;
  if (!fresh) fresh = !follow_permutation(p);
  if (fresh) {
    ids_.assign(p.id.begin(), p.id.begin() + static_cast<std::ptrdiff_t>(n));
    for (int q = 0; q < 3; ++q) {
      prev_[q].assign(n, 0.0);
      run_[q].assign(n, 0);
    }
  }
  const double* v[3] = {p.vx.data(), p.vy.data(), p.omega.data()};
  std::size_t flipping = 0;
  for (int q = 0; q < 3; ++q) flipping += count_flips(v[q], prev_[q].data(), run_[q].data(), n);
  if (flipping == 0) return std::nullopt;
  // The first by id, and of its quantities the first in the order vx, vy, omega.
  std::uint32_t first = kNoId;
  int first_q = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (int q = 0; q < 3; ++q)
      if (run_[q][i] >= kOscillationSteps && (p.id[i] < first || (p.id[i] == first && q < first_q))) {
        first = p.id[i];
        first_q = q;
      }
  if (flipping == 0) return std::nullopt;
  static const char* const names[] = {"vx", "vy", "omega"};
  GuardFailure f;
  f.kind = "oscillation";
  f.step = s.step;
  f.id = first;
  f.quantity = names[first_q];
  f.message = "period-2 oscillation at step " + std::to_string(s.step) + " (time " + g(s.time()) +
              "): " + std::to_string(flipping) + " velocity components or spins flipped sign at each of the last " +
              std::to_string(kOscillationSteps) + " steps without decaying (first: particle id " +
              std::to_string(first) + ", " + names[first_q] +
              "): the time step is past the stability limit of this packing's contact network";
  return f;
}

}  // namespace jamdem
