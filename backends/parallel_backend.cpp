// The "omp", "simd" and "omp-simd" backends: one class, two choices.
//   lanes:   which LaneKernels table runs the per-element work (scalar doubles, AVX2, AVX-512);
//   threads: how many OpenMP threads split the ranges.
// Force accumulation keeps the reference order (docs/ARCHITECTURE.md, rule 3): one thread
// adds the pairs in list order; several threads each take a contiguous share of the list
// and add directly to the slots only they touch, holding back the contributions to slots
// shared with another share, which are then replayed share by share. Either way every slot
// adds the same terms in the same order as the scalar backend.
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>

#include "backends/backend.hpp"
#include "backends/lanes/lane_kernels.hpp"
#include "backends/observables.hpp"

namespace jamdem {

namespace {

class ParallelBackend final : public Backend {
 public:
  ParallelBackend(std::string name, const LaneKernels& k, int threads, const BackendOptions& options)
      : name_(std::move(name)), k_(k), nt_(threads), min_parallel_(options.parallel_min) {}

  std::string name() const override { return name_; }
  int threads() const override { return nt_; }
  Observables observe(const System& s) override { return compute_observables(s, parallel(s.nl.size()) ? nt_ : 1); }
  std::string isa() const { return k_.isa; }

 protected:
  // Splits [0, n) into blocks starting on multiples of kPadLanes and runs f(b, e) on them.
  // Ranges shorter than BackendOptions::parallel_min run on the calling thread; only the
  // schedule changes, never the bits.
  bool parallel(std::size_t n) const { return nt_ > 1 && n >= min_parallel_; }

  template <class F>
  void for_blocks(std::size_t n, F&& f) {
    if (n == 0) return;
    const std::size_t parts = static_cast<std::size_t>(nt_) * 4;
    std::size_t block = (n + parts - 1) / parts;
    block = (block + kPadLanes - 1) / kPadLanes * kPadLanes;
    const std::size_t nb = (n + block - 1) / block;
    if (!parallel(n)) {
      for (std::size_t b = 0; b < nb; ++b) f(b * block, std::min(n, (b + 1) * block));
      return;
    }
#pragma omp parallel for schedule(static) num_threads(nt_)
    for (std::size_t b = 0; b < nb; ++b) f(b * block, std::min(n, (b + 1) * block));
  }

  double max_displacement2(const System& s) override {
    const std::size_t n = s.p.n;
    const StepView v = make_view(const_cast<System&>(s));  // read only
    const double* xr = s.nl.x_ref.data();
    const double* yr = s.nl.y_ref.data();
    if (!parallel(n)) return k_.max_disp2(v, xr, yr, 0, n);
    const std::size_t parts = static_cast<std::size_t>(nt_);
    std::vector<double> m(parts, 0.0);
#pragma omp parallel for schedule(static) num_threads(nt_)
    for (std::size_t t = 0; t < parts; ++t) m[t] = k_.max_disp2(v, xr, yr, n * t / parts, n * (t + 1) / parts);
    double r = 0.0;
    for (const double x : m) {
      if (x != x) return x;
      r = x > r ? x : r;
    }
    return r;  // exact: max has no order
  }

  void build_list(System& s) override {
    // 1. history -> hash (concurrent inserts; sized first so it cannot fill); the
    // frictionless variant keeps no tangential history
    const bool friction = s.variant.friction;
    constexpr std::size_t kBatch = 512;
    if (friction) {
      std::size_t live = 0;
      for (auto a : s.nl.active) live += a;
      s.history.reserve(live);
      std::atomic<bool> full{false};
      for_blocks(s.nl.size(), [&](std::size_t b, std::size_t e) {
        std::uint64_t keys[kBatch];
        double ut[kBatch];
        for (std::size_t k0 = b; k0 < e; k0 += kBatch) {
          std::size_t m = 0;
          for (std::size_t k = k0; k < std::min(e, k0 + kBatch); ++k)
            if (s.nl.active[k]) {
              keys[m] = pair_key(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]);
              ut[m++] = s.nl.ut[k];
            }
          if (s.history.insert_batch(keys, ut, m) != 0) full = true;
        }
      });
      if (full) collect_history(s);  // not expected; the serial path grows the table as needed
    }

    // 2. reorder storage by cell
    if (s.reorder_every > 0 && s.nl.builds % static_cast<std::uint64_t>(s.reorder_every) == 0) {
      s.grid.build(s.p, s.box, s.list_cutoff());
      const auto perm = s.grid.sorted();
      std::vector<AlignedVector<double>*> arrays = s.p.double_arrays();
      if (s.integ.kind == IntegratorKind::Adams)
        for (auto* a : s.integ.arrays()) arrays.push_back(a);
      if (scratch_.size() < arrays.size()) scratch_.resize(arrays.size());
#pragma omp parallel for schedule(dynamic) num_threads(nt_) if (parallel(s.p.n))
      for (std::size_t a = 0; a < arrays.size(); ++a) permute_array(*arrays[a], perm, scratch_[a]);
      permute_array(s.p.id, perm, id_scratch_);
      permute_wall_history(s.wall, perm, scratch_[0], flag_scratch_);
    }

    // 3. enumerate pairs by row blocks, joined in row order
    s.grid.build(s.p, s.box, s.list_cutoff());
    const int rows = s.grid.ncy();
    const int nblocks = std::min(rows, nt_ * 4);
    // The block buffers persist across builds: fresh ones would be paged in anew at every
    // build (page faults serialise the threads in the kernel).
    if (block_i_.size() < static_cast<std::size_t>(nblocks)) {
      block_i_.resize(nblocks);
      block_j_.resize(nblocks);
    }
    const bool periodic = s.box.periodic_any();
    if (periodic && block_sx_.size() < static_cast<std::size_t>(nblocks)) {
      block_sx_.resize(nblocks);
      block_sy_.resize(nblocks);
    }
    auto& bi = block_i_;
    auto& bj = block_j_;
#pragma omp parallel for schedule(dynamic) num_threads(nt_) if (parallel(s.p.n))
    for (int b = 0; b < nblocks; ++b) {
      const int r0 = static_cast<int>(static_cast<long>(rows) * b / nblocks);
      const int r1 = static_cast<int>(static_cast<long>(rows) * (b + 1) / nblocks);
      // Filled through thread-local vectors: the headers of neighbouring blocks share a
      // cache line, and pushing into them in place made two threads slower than one.
      std::vector<std::uint32_t> li, lj;
      li.swap(bi[b]);
      lj.swap(bj[b]);
      li.clear();
      lj.clear();
      if (periodic) {  // the pairs and their image shifts (kernels/neighbor_list.hpp)
        std::vector<double> lsx, lsy;
        lsx.swap(block_sx_[b]);
        lsy.swap(block_sy_[b]);
        lsx.clear();
        lsy.clear();
        enumerate_pairs(s.p, s.grid, s.box, s.nl.skin, r0, r1, li, lj, lsx, lsy);
        block_sx_[b].swap(lsx);
        block_sy_[b].swap(lsy);
      } else {
        enumerate_pairs(s.p, s.grid, s.nl.skin, r0, r1, li, lj);
      }
      bi[b].swap(li);
      bj[b].swap(lj);
    }
    s.nl.i.clear();
    s.nl.j.clear();
    for (int b = 0; b < nblocks; ++b) {
      s.nl.i.insert(s.nl.i.end(), bi[b].begin(), bi[b].end());
      s.nl.j.insert(s.nl.j.end(), bj[b].begin(), bj[b].end());
    }
    if (periodic) {
      std::vector<double> sx, sy;
      for (int b = 0; b < nblocks; ++b) {
        sx.insert(sx.end(), block_sx_[b].begin(), block_sx_[b].end());
        sy.insert(sy.end(), block_sy_[b].begin(), block_sy_[b].end());
      }
      set_shifts(s.nl, sx, sy);
    } else {
      s.nl.sx.clear();
      s.nl.sy.clear();
    }

    // 4. hash -> history beside the new list
    const std::size_t np = s.nl.size();
    s.nl.active.resize(np);
    if (friction) s.nl.ut.resize(np);
    if (!friction) std::fill(s.nl.active.begin(), s.nl.active.end(), 0);
    if (friction)
      for_blocks(np, [&](std::size_t b, std::size_t e) {
        std::uint64_t keys[kBatch];
        for (std::size_t k0 = b; k0 < e; k0 += kBatch) {
          const std::size_t m = std::min(e, k0 + kBatch) - k0;
          for (std::size_t q = 0; q < m; ++q) keys[q] = pair_key(s.p.id[s.nl.i[k0 + q]], s.p.id[s.nl.j[k0 + q]]);
          s.history.find_batch(keys, m, s.nl.ut.data() + k0, s.nl.active.data() + k0);
        }
      });
    for_blocks(s.p.n, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        s.nl.x_ref[i] = s.p.x[i];
        s.nl.y_ref[i] = s.p.y[i];
      }
    });
    ++s.nl.builds;
  }

  // For several threads the pair list is cut into nt_ shares (on multiples of kPadLanes).
  // A slot that receives contributions from two or more shares is a boundary slot: its
  // contributions are recorded in the share's side buffer and replayed afterwards, share
  // by share; every other slot is written by the one share that touches it. The shares,
  // the boundary flags and the side capacities are made once per list build.
  void prepare_shares(const System& s) {
    if (stamp_system_ == &s && stamp_builds_ == s.nl.builds && stamp_pairs_ == s.nl.size()) return;
    stamp_system_ = &s;
    stamp_builds_ = s.nl.builds;
    stamp_pairs_ = s.nl.size();
    const std::size_t np = s.nl.size(), n = s.p.n;
    const std::size_t T = static_cast<std::size_t>(nt_);
    share_.assign(T + 1, np);
    for (std::size_t t = 0; t < T; ++t) share_[t] = std::min(np, (np * t / T) / kPadLanes * kPadLanes);
    constexpr std::uint16_t kNone = 0xFFFF;
    auto& first = share_first_;
    auto& last = share_last_;
    first.assign(n, kNone);
    last.assign(n, kNone);
    for (std::size_t t = 0; t < T; ++t)
      for (std::size_t k = share_[t]; k < share_[t + 1]; ++k)
        for (const std::uint32_t a : {s.nl.i[k], s.nl.j[k]}) {
          if (first[a] == kNone) first[a] = static_cast<std::uint16_t>(t);
          last[a] = static_cast<std::uint16_t>(t);
        }
    boundary_.assign(padded_size(n), 0);
    for (std::size_t a = 0; a < n; ++a) boundary_[a] = first[a] != last[a];
    side_.resize(T);
    for (std::size_t t = 0; t < T; ++t) {
      const std::size_t cap = cut_segments(s, t);
      side_[t].slot.resize(cap);
      side_[t].f.resize(3 * cap);
    }
  }

  // A share's pairs in segments (starting on multiples of kPadLanes): those that touch a
  // boundary slot go through the kernel that checks every slot, the others through the one
  // that writes directly and sums a first member's run in registers (as one thread does).
  // Both add in list order, so only the speed differs. Cell-sorted storage puts the
  // boundary slots' pairs at the two ends of a share. A direct stretch shorter than
  // kMinDirect stays with the checking kernel. Returns the share's contributions to
  // boundary slots (its side buffer's capacity).
  static constexpr std::size_t kMinDirect = 256;
  std::size_t cut_segments(const System& s, std::size_t t) {
    std::vector<Segment>& segs = side_[t].segments;
    segs.clear();
    const std::size_t k0 = share_[t], k1 = share_[t + 1];
    auto add = [&](std::size_t b, std::size_t e, bool checked) {
      if (b == e) return;
      if (!segs.empty() && segs.back().checked == checked)
        segs.back().end = e;
      else
        segs.push_back(Segment{b, e, checked});
    };
    std::size_t direct_from = k0;  // start of the current run of blocks touching no boundary slot
    std::size_t cap = 0;
    for (std::size_t b = k0; b < k1; b += kPadLanes) {
      const std::size_t e = std::min(k1, b + kPadLanes);
      std::size_t touches = 0;
      for (std::size_t k = b; k < e; ++k) touches += boundary_[s.nl.i[k]] + boundary_[s.nl.j[k]];
      cap += touches;
      if (touches == 0) continue;
      add(direct_from, b, b - direct_from < kMinDirect);
      add(b, e, true);
      direct_from = e;
    }
    add(direct_from, k1, k1 - direct_from < kMinDirect);
    return cap;
  }

  void forces(System& s, bool advance) override {
    const StepView v = make_view(s);
    Particles& p = s.p;
    if (!parallel(v.npairs)) {  // one thread (or a short list): the whole list in order
      std::fill(p.fx.begin(), p.fx.begin() + p.n, 0.0);
      std::fill(p.fy.begin(), p.fy.begin() + p.n, 0.0);
      std::fill(p.tq.begin(), p.tq.begin() + p.n, 0.0);
      k_.pair_forces(v, advance, 0, v.npairs, nullptr, nullptr);
    } else {
      prepare_shares(s);
      for_blocks(p.n, [&](std::size_t b, std::size_t e) {
        std::fill(p.fx.begin() + b, p.fx.begin() + e, 0.0);
        std::fill(p.fy.begin() + b, p.fy.begin() + e, 0.0);
        std::fill(p.tq.begin() + b, p.tq.begin() + e, 0.0);
      });
      const int T = nt_;
#pragma omp parallel for schedule(static, 1) num_threads(nt_)
      for (int t = 0; t < T; ++t) {
        Side& sd = side_[static_cast<std::size_t>(t)];
        const std::size_t cap = sd.slot.size();
        SideBuffer buf{sd.slot.data(), sd.f.data(), sd.f.data() + cap, sd.f.data() + 2 * cap, 0};
        for (const Segment& g : sd.segments)
          k_.pair_forces(v, advance, g.begin, g.end, g.checked ? boundary_.data() : nullptr, &buf);
        sd.used = buf.n;
      }
      for (const Side& sd : side_) {  // replay in share order: list order per slot
        const std::size_t cap = sd.slot.size();
        for (std::size_t e = 0; e < sd.used; ++e) {
          const std::uint32_t a = sd.slot[e];
          p.fx[a] += sd.f[e];
          p.fy[a] += sd.f[cap + e];
          p.tq[a] += sd.f[2 * cap + e];
        }
      }
    }
    // the nowalls variant (both axes periodic) leaves the wall kernel out
    if (s.variant.walls) for_blocks(p.n, [&](std::size_t b, std::size_t e) { k_.walls(v, advance, b, e); });
  }

  // Integration runs over whole lanes up to the padded size: padding slots have zero
  // inverse mass and are never read by reductions.
  std::size_t lane_end(const System& s) const {
    const std::size_t w = static_cast<std::size_t>(k_.lanes);
    return (s.p.n + w - 1) / w * w;
  }
  void verlet_first(System& s) override {
    const StepView v = make_view(s);
    for_blocks(lane_end(s), [&](std::size_t b, std::size_t e) { k_.verlet_first(v, b, e); });
  }
  void verlet_second(System& s) override {
    const StepView v = make_view(s);
    for_blocks(lane_end(s), [&](std::size_t b, std::size_t e) { k_.verlet_second(v, b, e); });
  }
  void adams_store(System& s, int slot) override {
    const StepView v = make_view(s);
    for_blocks(lane_end(s), [&](std::size_t b, std::size_t e) { k_.adams_store(v, b, e, slot); });
  }
  void adams_predict(System& s, int m) override {
    const StepView v = make_view(s);
    for_blocks(lane_end(s), [&](std::size_t b, std::size_t e) { k_.adams_predict(v, b, e, m); });
  }
  void adams_correct(System& s, int m, int new_slot) override {
    const StepView v = make_view(s);
    for_blocks(lane_end(s), [&](std::size_t b, std::size_t e) { k_.adams_correct(v, b, e, m, new_slot); });
  }
  void adams_correct_predict(System& s, int m, int new_slot) override {
    const StepView v = make_view(s);
    for_blocks(lane_end(s), [&](std::size_t b, std::size_t e) { k_.adams_correct_predict(v, b, e, m, new_slot); });
  }

 private:
  std::string name_;
  const LaneKernels& k_;
  int nt_;
  std::size_t min_parallel_;
  struct Segment {
    std::size_t begin, end;
    bool checked;  // touches a boundary slot: the kernel checks each slot
  };
  struct Side {
    std::vector<std::uint32_t> slot;
    std::vector<double> f;  // fx, fy, tq blocks of slot.size() each
    std::size_t used = 0;
    std::vector<Segment> segments;  // the share's pairs, in order
  };
  std::vector<std::size_t> share_;
  std::vector<std::uint16_t> share_first_, share_last_;
  std::vector<std::uint8_t> boundary_;
  std::vector<Side> side_;
  std::vector<AlignedVector<double>> scratch_;
  AlignedVector<std::uint32_t> id_scratch_;
  std::vector<std::uint8_t> flag_scratch_;
  std::vector<std::vector<std::uint32_t>> block_i_, block_j_;
  std::vector<std::vector<double>> block_sx_, block_sy_;
  const System* stamp_system_ = nullptr;
  std::uint64_t stamp_builds_ = ~std::uint64_t{0};
  std::size_t stamp_pairs_ = 0;
};

}  // namespace

std::unique_ptr<Backend> make_parallel_backend(const std::string& name, const LaneKernels& k, int threads,
                                               const BackendOptions& options) {
  return std::make_unique<ParallelBackend>(name, k, threads, options);
}

}  // namespace jamdem
