#include "driver/studies/divergence.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <numeric>
#include <stdexcept>

#include "driver/scene/setup.hpp"
#include "kernels/contact_history.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace {

constexpr int kFields = 9;
constexpr const char* kFieldNames[kFields] = {"x", "y", "theta", "vx", "vy", "omega", "fx", "fy", "tq"};
constexpr const char* kQuantityNames[kNumQuantities] = {"x", "y", "theta", "vx", "vy", "omega"};
constexpr const char* kWallNames[kNumWalls] = {"left", "right", "bottom", "top"};

std::array<const AlignedVector<double>*, kFields> field_arrays(const Particles& p) {
  return {&p.x, &p.y, &p.theta, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.tq};
}

// What one comparison reads of a state: pointers into a live System or into a Frame.
struct View {
  std::size_t n = 0;
  const std::uint32_t* id = nullptr;
  std::array<const double*, kFields> f{};
  std::array<double, 4> box{};
  std::uint64_t builds = 0;
  std::size_t np = 0;
  const std::uint32_t* pi = nullptr;
  const std::uint32_t* pj = nullptr;
  const std::uint8_t* active = nullptr;
  const double* ut = nullptr;  // null: u^t is not part of the state (mu = 0 or no array)
  std::array<std::size_t, kNumWalls> wall_n{};
  std::array<const std::uint8_t*, kNumWalls> wall_active{};
  std::array<const double*, kNumWalls> wall_ut{};  // null as ut
  bool adams = false;
  int count = 0;  // valid stored derivatives
  std::array<bool, kNumQuantities> integrated{};
  std::array<const double*, kNumQuantities> y0{};
  std::array<std::array<const double*, kMaxAdamsOrder>, kNumQuantities> hist{};  // by age j
};

bool is_integrated(const System& s, int q) { return s.variant.rotation || (q != kTheta && q != kOmega); }

View view_of(const System& s) {
  View v;
  v.n = s.p.n;
  v.id = s.p.id.data();
  const auto fa = field_arrays(s.p);
  for (int k = 0; k < kFields; ++k) v.f[k] = fa[k]->data();
  v.box = {s.box.xlo, s.box.xhi, s.box.ylo, s.box.yhi};
  v.builds = s.nl.builds;
  v.np = s.nl.size();
  v.pi = s.nl.i.data();
  v.pj = s.nl.j.data();
  v.active = s.nl.active.data();
  const bool inert = s.law.mu == 0.0;  // as state_hash: u^t acts on nothing
  v.ut = !inert && s.nl.ut.size() >= v.np ? s.nl.ut.data() : nullptr;
  for (int w = 0; w < kNumWalls; ++w) {
    v.wall_n[w] = std::min(s.p.n, s.wall.active[w].size());
    v.wall_active[w] = s.wall.active[w].data();
    v.wall_ut[w] = !inert && s.wall.ut[w].size() >= v.wall_n[w] ? s.wall.ut[w].data() : nullptr;
  }
  v.adams = s.integ.kind == IntegratorKind::Adams;
  if (v.adams) {
    v.count = std::min(s.integ.count, s.integ.order);
    for (int q = 0; q < kNumQuantities; ++q) {
      v.integrated[q] = is_integrated(s, q);
      v.y0[q] = s.integ.y0[q].data();
      for (int j = 0; j < v.count; ++j) v.hist[q][j] = s.integ.hist[q][s.integ.ring_slot(j)].data();
    }
  }
  return v;
}

// A copy of what View reads, taken from copy a after each phase (copy b is compared live).
// The buffers are reused from step to step.
struct Frame {
  StepPhase phase = StepPhase::Start;
  std::vector<std::uint32_t> id;
  std::array<std::vector<double>, kFields> f;
  std::vector<std::uint32_t> pi, pj;
  std::vector<std::uint8_t> active;
  std::vector<double> ut;
  std::array<std::vector<std::uint8_t>, kNumWalls> wall_active;
  std::array<std::vector<double>, kNumWalls> wall_ut;
  std::array<std::vector<double>, kNumQuantities> y0;
  std::array<std::array<std::vector<double>, kMaxAdamsOrder>, kNumQuantities> hist;
  View v;  // pointers into the vectors above

  template <class T>
  static const T* copy(std::vector<T>& dst, const T* src, std::size_t len) {
    if (src == nullptr) return nullptr;
    dst.assign(src, src + len);
    return dst.data();
  }

  void capture(StepPhase p, const System& s) {
    phase = p;
    const View live = view_of(s);
    v = live;
    v.id = copy(id, live.id, live.n);
    for (int k = 0; k < kFields; ++k) v.f[k] = copy(f[k], live.f[k], live.n);
    v.pi = copy(pi, live.pi, live.np);
    v.pj = copy(pj, live.pj, live.np);
    v.active = copy(active, live.active, live.np);
    v.ut = copy(ut, live.ut, live.np);
    for (int w = 0; w < kNumWalls; ++w) {
      v.wall_active[w] = copy(wall_active[w], live.wall_active[w], live.wall_n[w]);
      v.wall_ut[w] = copy(wall_ut[w], live.wall_ut[w], live.wall_n[w]);
    }
    if (live.adams)
      for (int q = 0; q < kNumQuantities; ++q) {
        if (!live.integrated[q]) continue;
        v.y0[q] = copy(y0[q], live.y0[q], live.n);
        for (int j = 0; j < live.count; ++j) v.hist[q][j] = copy(hist[q][j], live.hist[q][j], live.n);
      }
  }
};

template <class T>
bool same_bytes(const T* a, const T* b, std::size_t len) {
  if (len == 0) return true;
  if ((a == nullptr) != (b == nullptr)) return false;
  return a == nullptr || std::memcmp(a, b, len * sizeof(T)) == 0;
}

// Every compared bit equal, slot by slot (the common case, and cheap): then there is
// nothing to scan by id.
bool identical(const View& a, const View& b) {
  if (a.n != b.n || a.builds != b.builds || a.np != b.np || a.adams != b.adams || a.count != b.count) return false;
  for (int k = 0; k < 4; ++k)
    if (std::bit_cast<std::uint64_t>(a.box[k]) != std::bit_cast<std::uint64_t>(b.box[k])) return false;
  if (!same_bytes(a.id, b.id, a.n)) return false;
  for (int k = 0; k < kFields; ++k)
    if (!same_bytes(a.f[k], b.f[k], a.n)) return false;
  if (!same_bytes(a.pi, b.pi, a.np) || !same_bytes(a.pj, b.pj, a.np) || !same_bytes(a.active, b.active, a.np) ||
      !same_bytes(a.ut, b.ut, a.np))
    return false;
  for (int w = 0; w < kNumWalls; ++w)
    if (a.wall_n[w] != b.wall_n[w] || !same_bytes(a.wall_active[w], b.wall_active[w], a.wall_n[w]) ||
        !same_bytes(a.wall_ut[w], b.wall_ut[w], a.wall_n[w]))
      return false;
  if (a.adams)
    for (int q = 0; q < kNumQuantities; ++q) {
      if (a.integrated[q] != b.integrated[q]) return false;
      if (!a.integrated[q]) continue;
      if (!same_bytes(a.y0[q], b.y0[q], a.n)) return false;
      for (int j = 0; j < a.count; ++j)
        if (!same_bytes(a.hist[q][j], b.hist[q][j], a.n)) return false;
    }
  return true;
}

std::string contact_where(std::uint64_t key) {
  const auto hi = static_cast<std::uint32_t>(key >> 32), lo = static_cast<std::uint32_t>(key);
  if (key_is_wall(key)) return "wall " + std::to_string(hi) + "/" + kWallNames[lo - kFirstWallId];
  return "pair " + std::to_string(hi) + "-" + std::to_string(lo);
}

// Active contacts (key, u^t) in key order, as sorted_history (kernels/state_hash.cpp).
std::vector<std::pair<std::uint64_t, std::uint64_t>> contacts(const View& v) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> e;
  for (std::size_t k = 0; k < v.np; ++k)
    if (v.active[k])
      e.emplace_back(pair_key(v.id[v.pi[k]], v.id[v.pj[k]]), v.ut ? std::bit_cast<std::uint64_t>(v.ut[k]) : 0);
  for (int w = 0; w < kNumWalls; ++w)
    for (std::size_t i = 0; i < v.wall_n[w]; ++i)
      if (v.wall_active[w][i])
        e.emplace_back(wall_key(v.id[i], w), v.wall_ut[w] ? std::bit_cast<std::uint64_t>(v.wall_ut[w][i]) : 0);
  std::sort(e.begin(), e.end());
  return e;
}

std::vector<std::uint32_t> slots_by_id(const View& v) {
  std::vector<std::uint32_t> order(v.n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto x, auto y) { return v.id[x] < v.id[y]; });
  return order;
}

class Collector {
 public:
  explicit Collector(std::size_t max_listed) : max_(std::max<std::size_t>(1, max_listed)) {}
  void real(std::string field, std::string where, std::uint32_t id, std::uint64_t key, double a, double b) {
    const auto ab = std::bit_cast<std::uint64_t>(a), bb = std::bit_cast<std::uint64_t>(b);
    if (ab == bb) return;
    ++count_;
    if (list_.size() < max_) list_.push_back({std::move(field), std::move(where), id, key, true, a, b, ab, bb});
  }
  void integer(std::string field, std::string where, std::uint32_t id, std::uint64_t key, std::uint64_t a,
               std::uint64_t b) {
    if (a == b) return;
    ++count_;
    if (list_.size() < max_)
      list_.push_back(
          {std::move(field), std::move(where), id, key, false, static_cast<double>(a), static_cast<double>(b), a, b});
  }
  std::size_t count() const { return count_; }
  std::vector<Difference> take() { return std::move(list_); }

 private:
  std::size_t max_;
  std::size_t count_ = 0;
  std::vector<Difference> list_;
};

std::string particle_name(const View& v, std::uint32_t slot) { return "particle " + std::to_string(v.id[slot]); }

// Particles, matched by id: each one in only one copy is a difference; the slots of those in
// both are returned as (slot in a, slot in b) in id order.
std::vector<std::pair<std::uint32_t, std::uint32_t>> match_particles(const View& a, const View& b, Collector& c) {
  const auto oa = slots_by_id(a), ob = slots_by_id(b);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> both;
  std::size_t i = 0, j = 0;
  while (i < oa.size() || j < ob.size()) {
    if (j == ob.size() || (i < oa.size() && a.id[oa[i]] < b.id[ob[j]])) {
      c.integer("particle", particle_name(a, oa[i]), a.id[oa[i]], 0, 1, 0);
      ++i;
    } else if (i == oa.size() || b.id[ob[j]] < a.id[oa[i]]) {
      c.integer("particle", particle_name(b, ob[j]), b.id[ob[j]], 0, 0, 1);
      ++j;
    } else {
      both.emplace_back(oa[i++], ob[j++]);
    }
  }
  return both;
}

// Contacts (pairs and walls) by key: one in only one copy, or u^t differing.
void compare_contacts(const View& a, const View& b, Collector& c) {
  const auto ca = contacts(a), cb = contacts(b);
  std::size_t i = 0, j = 0;
  while (i < ca.size() || j < cb.size()) {
    if (j == cb.size() || (i < ca.size() && ca[i].first < cb[j].first)) {
      c.integer("contact", contact_where(ca[i].first), static_cast<std::uint32_t>(ca[i].first >> 32), ca[i].first, 1,
                0);
      ++i;
    } else if (i == ca.size() || cb[j].first < ca[i].first) {
      c.integer("contact", contact_where(cb[j].first), static_cast<std::uint32_t>(cb[j].first >> 32), cb[j].first, 0,
                1);
      ++j;
    } else {
      if (ca[i].second != cb[j].second)
        c.real("ut", contact_where(ca[i].first), static_cast<std::uint32_t>(ca[i].first >> 32), ca[i].first,
               std::bit_cast<double>(ca[i].second), std::bit_cast<double>(cb[j].second));
      ++i, ++j;
    }
  }
}

// Adams: the count of stored derivatives, then y0 and the derivatives of the particles in
// both copies.
void compare_adams(const View& a, const View& b, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& both,
                   Collector& c) {
  c.integer("adams count", "integrator", 0, 0, static_cast<std::uint64_t>(a.count),
            static_cast<std::uint64_t>(b.count));
  const int m = std::min(a.count, b.count);
  for (int q = 0; q < kNumQuantities; ++q) {
    if (!a.integrated[q] || !b.integrated[q]) continue;
    auto arr = [&](const char* what, const double* pa, const double* pb) {
      const std::string field = std::string(what) + kQuantityNames[q];
      for (auto [sa, sb] : both)
        if (std::bit_cast<std::uint64_t>(pa[sa]) != std::bit_cast<std::uint64_t>(pb[sb]))
          c.real(field, particle_name(a, sa), a.id[sa], 0, pa[sa], pb[sb]);
    };
    arr("y0.", a.y0[q], b.y0[q]);
    for (int j = 0; j < m; ++j) {
      const std::string what = j == 0 ? "f[n]." : "f[n-" + std::to_string(j) + "].";
      arr(what.c_str(), a.hist[q][j], b.hist[q][j]);
    }
  }
}

// Structure: list builds, list entries (ordered id pairs), storage order.
void compare_structure(const View& a, const View& b, Collector& c) {
  c.integer("builds", "neighbour list", 0, 0, a.builds, b.builds);
  c.integer("list size", "neighbour list", 0, 0, a.np, b.np);
  for (std::size_t k = 0; k < std::min(a.np, b.np); ++k) {
    const std::uint64_t ka = (std::uint64_t{a.id[a.pi[k]]} << 32) | a.id[a.pj[k]];
    const std::uint64_t kb = (std::uint64_t{b.id[b.pi[k]]} << 32) | b.id[b.pj[k]];
    if (ka != kb) {
      c.integer("list", "list entry " + std::to_string(k), a.id[a.pi[k]], k, ka, kb);
    } else if (!a.active[k] && !b.active[k] && a.ut && b.ut) {
      // u^t of an entry not in contact must be 0 in both (ended contacts are zeroed)
      c.real("ut", contact_where(pair_key(a.id[a.pi[k]], a.id[a.pj[k]])) + " (not in contact)", a.id[a.pi[k]],
             pair_key(a.id[a.pi[k]], a.id[a.pj[k]]), a.ut[k], b.ut[k]);
    }
  }
  for (std::size_t k = 0; k < std::min(a.n, b.n); ++k)
    c.integer("slot", "slot " + std::to_string(k), a.id[k], k, a.id[k], b.id[k]);
}

// The scan of docs in divergence.hpp, in that order.
std::vector<Difference> differences(const View& a, const View& b, std::size_t max_listed, std::size_t* count) {
  Collector c(max_listed);
  static const char* const box_names[4] = {"box.xlo", "box.xhi", "box.ylo", "box.yhi"};
  for (int k = 0; k < 4; ++k) c.real(box_names[k], "box", 0, 0, a.box[k], b.box[k]);
  const auto both = match_particles(a, b, c);
  for (int k = 0; k < kFields; ++k)
    for (auto [sa, sb] : both)
      if (std::bit_cast<std::uint64_t>(a.f[k][sa]) != std::bit_cast<std::uint64_t>(b.f[k][sb]))
        c.real(kFieldNames[k], particle_name(a, sa), a.id[sa], 0, a.f[k][sa], b.f[k][sb]);
  compare_contacts(a, b, c);
  if (a.adams && b.adams) compare_adams(a, b, both, c);
  compare_structure(a, b, c);
  if (count) *count = c.count();
  return c.take();
}

bool last_phase(StepPhase p) { return p == StepPhase::Correct || p == StepPhase::Kick; }

// Copy a: a frame after each phase compared, in the order the phases ran.
class Recorder final : public StepObserver {
 public:
  explicit Recorder(bool every_phase) : every_phase_(every_phase) {}
  void begin_step() { used_ = 0; }
  void after(StepPhase phase, System& s) override {
    if (!every_phase_ && !last_phase(phase)) return;
    if (used_ == frames_.size()) frames_.emplace_back();
    frames_[used_++].capture(phase, s);
  }
  std::size_t used() const { return used_; }
  const Frame& frame(std::size_t k) const { return frames_[k]; }

 private:
  bool every_phase_;
  std::vector<Frame> frames_;
  std::size_t used_ = 0;
};

// Copy b: the test hook, then the comparison with copy a's frame of the same phase.
class Checker final : public StepObserver {
 public:
  Checker(const Recorder& rec, const DivergenceOptions& opt, Divergence& out) : rec_(rec), opt_(opt), out_(out) {}
  void begin_step(std::uint64_t step) {
    step_ = step;
    next_ = 0;
  }
  void after(StepPhase phase, System& s) override {
    if (opt_.perturb_b) opt_.perturb_b(s, step_, phase);
    if (!opt_.every_phase && !last_phase(phase)) return;
    if (next_ >= rec_.used() || rec_.frame(next_).phase != phase)
      throw std::logic_error(std::string("divergence: the copies ran different phases (b: ") + phase_name(phase) + ")");
    const Frame& fa = rec_.frame(next_++);
    if (out_.found) return;  // the first is kept; b finishes its step
    const View vb = view_of(s);
    if (identical(fa.v, vb)) return;
    std::size_t count = 0;
    auto diffs = differences(fa.v, vb, opt_.max_listed, &count);
    if (diffs.empty()) return;  // slot-wise apart only where nothing is compared (padding)
    out_.found = true;
    out_.step = step_;
    out_.phase = phase_name(phase);
    out_.system_step = s.step;
    out_.count = count;
    out_.listed = std::move(diffs);
  }

 private:
  const Recorder& rec_;
  const DivergenceOptions& opt_;
  Divergence& out_;
  std::uint64_t step_ = 0;
  std::size_t next_ = 0;
};

}  // namespace

std::string BackendSpec::label() const { return name + " x" + std::to_string(threads); }

BackendSpec parse_backend_spec(const std::string& text) {
  BackendSpec spec;
  spec.name = text;
  const auto colon = text.rfind(':');
  if (colon != std::string::npos) {
    const std::string tail = text.substr(colon + 1);
    const bool digits =
        !tail.empty() && std::all_of(tail.begin(), tail.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
    if (digits) {
      if (tail.size() > 4 || std::stoi(tail) < 1)
        throw InputError("backend '" + text + "': the thread count after ':' must be 1 to 9999");
      spec.threads = std::stoi(tail);
      spec.name = text.substr(0, colon);
    }
  }
  if (spec.name.empty()) throw InputError("backend '" + text + "': no backend name (e.g. scalar, omp:2, simd:avx2)");
  return spec;
}

AlignedVector<double>* particle_field(Particles& p, const std::string& name) {
  AlignedVector<double>* arrays[kFields] = {&p.x, &p.y, &p.theta, &p.vx, &p.vy, &p.omega, &p.fx, &p.fy, &p.tq};
  for (int k = 0; k < kFields; ++k)
    if (name == kFieldNames[k]) return arrays[k];
  return nullptr;
}

std::optional<StepPhase> parse_phase(const std::string& name) {
  for (auto p : {StepPhase::Start, StepPhase::Predict, StepPhase::KickDrift, StepPhase::List, StepPhase::Forces,
                 StepPhase::Correct, StepPhase::Kick})
    if (name == phase_name(p)) return p;
  return std::nullopt;
}

std::vector<Difference> compare_states(const System& a, const System& b, std::size_t max_listed, std::size_t* count) {
  const View va = view_of(a), vb = view_of(b);
  if (identical(va, vb)) {
    if (count) *count = 0;
    return {};
  }
  return differences(va, vb, max_listed, count);
}

Divergence find_divergence(const System& s, const BackendSpec& a, const BackendSpec& b, std::uint64_t steps,
                           const DivergenceOptions& opt) {
  BackendOptions oa, ob;
  oa.parallel_min = a.parallel_min;
  ob.parallel_min = b.parallel_min;
  auto ba = make_backend(a.name, a.threads, oa);
  auto bb = make_backend(b.name, b.threads, ob);
  Divergence d;
  d.a = {ba->name(), ba->threads()};
  d.b = {bb->name(), bb->threads()};
  d.particles = s.p.n;
  d.integrator = s.integ.kind == IntegratorKind::Adams ? "adams" : "verlet";
  d.kernel = s.variant.name();
  d.every_phase = opt.every_phase;
  d.steps_requested = steps;
  System sa = s, sb = s;
  Recorder rec(opt.every_phase);
  Checker chk(rec, opt, d);
  for (std::uint64_t k = 1; k <= steps && !d.found; ++k) {
    rec.begin_step();
    ba->step(sa, &rec);
    chk.begin_step(k);
    bb->step(sb, &chk);
    d.steps_done = k;
  }
  d.hash_a = state_hash(sa);
  d.hash_b = state_hash(sb);
  return d;
}

Divergence find_divergence(const Scene& scene, const BackendSpec& a, const BackendSpec& b, std::uint64_t steps,
                           const DivergenceOptions& opt) {
  System s;
  build_system(scene, s);
  return find_divergence(s, a, b, steps, opt);
}

}  // namespace jamdem
