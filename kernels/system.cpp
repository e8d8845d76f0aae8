#include "kernels/system.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>

#include "kernels/element_loops.hpp"
#include "kernels/step_view.hpp"

namespace jamdem {

void IntegratorState::resize(std::size_t n) {
  const std::size_t cap = padded_size(n);
  for (auto& a : y0) a.assign(cap, 0.0);
  for (auto& q : hist)
    for (int k = 0; k < kMaxAdamsOrder; ++k) q[k].assign(k < order ? cap : 0, 0.0);
  restart();
}

std::vector<AlignedVector<double>*> IntegratorState::arrays() {
  std::vector<AlignedVector<double>*> out;
  for (auto& a : y0) out.push_back(&a);
  for (auto& q : hist)
    for (int k = 0; k < order; ++k) out.push_back(&q[k]);
  return out;
}

void WallHistory::resize(std::size_t n) {
  for (auto& a : ut) a.assign(padded_size(n), 0.0);
  for (auto& a : active) a.assign(padded_size(n), 0);
}

void System::prepare() {
  max_diameter = 0.0;
  for (std::size_t i = 0; i < p.n; ++i) max_diameter = std::max(max_diameter, p.diameter[i]);
  integ.resize(p.n);
  wall.resize(p.n);
  nl.i.clear();
  nl.j.clear();
  nl.ut.clear();
  nl.active.clear();
  nl.sx.clear();
  nl.sy.clear();
  nl.x_ref.assign(padded_size(p.n), 0.0);
  nl.y_ref.assign(padded_size(p.n), 0.0);
  nl.builds = 0;
}

KernelVariant choose_variant(const System& s, bool force_general) {
  KernelVariant v;
  v.periodic = s.box.periodic_any();  // the geometry, whatever the variant
  if (force_general) return v;
  v.walls = !s.box.periodic_both();
  v.friction = !(s.law.mu == 0.0);
  if (!v.friction) {
    bool spin_free = true;
    for (std::size_t i = 0; i < s.p.n && spin_free; ++i)
      spin_free =
          s.p.omega[i] == 0.0 && !std::signbit(s.p.omega[i]) && !(s.p.theta[i] == 0.0 && std::signbit(s.p.theta[i]));
    v.rotation = !spin_free;
    v.damping = !(s.law.eta_n == 0.0);
  }
  // one diameter, bit for bit (a signed zero or NaN diameter is refused long before this)
  bool mono = s.p.n > 0;
  for (std::size_t i = 1; i < s.p.n && mono; ++i)
    mono = std::bit_cast<std::uint64_t>(s.p.diameter[i]) == std::bit_cast<std::uint64_t>(s.p.diameter[0]);
  if (mono) {
    v.polydisperse = false;
    v.diameter = s.p.diameter[0];
  }
  return v;
}

void apply_variant(System& s, KernelVariant v) {
  s.variant = v;
  s.integ.drop_prediction();  // made for the integrated quantities of the old variant
  if (v.friction) {
    if (s.wall.ut[0].size() < padded_size(s.p.n))
      for (auto& a : s.wall.ut) a.assign(padded_size(s.p.n), 0.0);
    return;
  }
  // Nothing of the tangential history is kept: no u^t beside the list or the walls, no hash.
  for (auto& a : s.wall.ut) AlignedVector<double>().swap(a);
  AlignedVector<double>().swap(s.nl.ut);
  s.history.release();
}

void copy_without_history(System& to, const System& from) {
  // Every member by name: a member added to System without being added here fails to compile.
  const auto& [p, box, law, integ, nl, wall, grid, history, variant, reorder_every, max_diameter, step] = from;
  (void)history;
  to.p = p;
  to.box = box;
  to.law = law;
  to.integ = integ;
  to.nl = nl;
  to.wall = wall;
  to.grid = grid;
  to.variant = variant;
  to.reorder_every = reorder_every;
  to.max_diameter = max_diameter;
  to.step = step;
}

void seed_pair_history(System& s, const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b,
                       const std::vector<double>& ut) {
  if (!s.variant.friction || s.nl.builds != 0) return;
  s.nl.i.assign(a.begin(), a.end());
  s.nl.j.assign(b.begin(), b.end());
  s.nl.ut.assign(ut.begin(), ut.end());
  s.nl.active.assign(a.size(), 1);
}

void collect_history(System& s) {
  if (!s.variant.friction) return;  // no tangential history in this variant
  std::size_t live = 0;
  for (auto a : s.nl.active) live += a;
  s.history.reserve(live);
  auto put = [&](std::uint64_t key, double u) {
    while (s.history.insert(key, u) == ContactHistory::Insert::Full) s.history.grow();
  };
  for (std::size_t k = 0; k < s.nl.size(); ++k)
    if (s.nl.active[k]) put(pair_key(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]), s.nl.ut[k]);
}

void permute_wall_history(WallHistory& w, const std::vector<std::uint32_t>& perm, AlignedVector<double>& scratch,
                          std::vector<std::uint8_t>& bscratch) {
  for (int k = 0; k < kNumWalls; ++k) {
    if (!w.ut[k].empty()) permute_array(w.ut[k], perm, scratch);  // empty: no friction
    permute_array(w.active[k], perm, bscratch);
  }
}

void reorder_by_cell(System& s) {
  s.grid.build(s.p, s.box, s.list_cutoff());
  const auto& perm = s.grid.sorted();
  s.p.permute(perm);
  AlignedVector<double> scratch;
  if (s.integ.kind == IntegratorKind::Adams)
    for (auto* a : s.integ.arrays()) permute_array(*a, perm, scratch);
  std::vector<std::uint8_t> bscratch;
  permute_wall_history(s.wall, perm, scratch, bscratch);
}

void build_pairs(System& s) {
  s.grid.build(s.p, s.box, s.list_cutoff());
  s.nl.i.clear();
  s.nl.j.clear();
  if (!s.box.periodic_any()) {
    s.nl.sx.clear();
    s.nl.sy.clear();
    enumerate_pairs(s.p, s.grid, s.nl.skin, 0, s.grid.ncy(), s.nl.i, s.nl.j);
    return;
  }
  std::vector<double> sx, sy;
  enumerate_pairs(s.p, s.grid, s.box, s.nl.skin, 0, s.grid.ncy(), s.nl.i, s.nl.j, sx, sy);
  set_shifts(s.nl, sx, sy);
}

namespace {
// x moved by one length into [lo, hi) when outside (list builds come before a disk has
// moved skin/2, so one length is enough; a NaN stays, for the guards). Returns the
// length added.
double wrap_one(double& x, double lo, double hi) {
  const double len = hi - lo;
  double add = 0.0;
  if (x < lo)
    add = len;
  else if (x >= hi)
    add = -len;
  else
    return 0.0;
  x = x + add;
  if (!(x >= lo)) x = lo;  // rounding: x + L can land on an end
  if (!(x < hi)) x = lo;
  return add;
}
}  // namespace

void wrap_into_box(System& s) {
  if (!s.box.periodic_any()) return;
  const bool adams = s.integ.kind == IntegratorKind::Adams;
  const bool axis[2] = {s.box.periodic_x, s.box.periodic_y};
  AlignedVector<double>* pos[2] = {&s.p.x, &s.p.y};
  const double lo[2] = {s.box.xlo, s.box.ylo}, hi[2] = {s.box.xhi, s.box.yhi};
  for (int a = 0; a < 2; ++a) {
    if (!axis[a]) continue;
    AlignedVector<double>& x = *pos[a];
    AlignedVector<double>& y0 = s.integ.y0[a == 0 ? kX : kY];
    const bool shift_y0 = adams && y0.size() >= s.p.n;
    for (std::size_t i = 0; i < s.p.n; ++i) {
      const double add = wrap_one(x[i], lo[a], hi[a]);
      if (add != 0.0 && shift_y0) y0[i] = y0[i] + add;
    }
  }
}

void restore_history(System& s) {
  const std::size_t np = s.nl.size();
  s.nl.active.assign(np, 0);
  if (s.variant.friction) s.nl.ut.assign(np, 0.0);
  for (std::size_t k = 0; k < np && s.variant.friction; ++k) {
    double u;
    if (s.history.find(pair_key(s.p.id[s.nl.i[k]], s.p.id[s.nl.j[k]]), u)) {
      s.nl.ut[k] = u;
      s.nl.active[k] = 1;
    }
  }
  for (std::size_t i = 0; i < s.p.n; ++i) {
    s.nl.x_ref[i] = s.p.x[i];
    s.nl.y_ref[i] = s.p.y[i];
  }
  ++s.nl.builds;
}

// NaN wins: it forces a rebuild, and the run's guard catches it.
double max_displacement2(const System& s) {
  return kernels::ElementLoops<double>::max_disp2(s.p.x.data(), s.p.y.data(), s.nl.x_ref.data(), s.nl.y_ref.data(), 0,
                                                  s.p.n);
}

}  // namespace jamdem

namespace jamdem {

StepView make_view(System& s) {
  StepView v;
  Particles& p = s.p;
  v.n = p.n;
  v.x = p.x.data();
  v.y = p.y.data();
  v.vx = p.vx.data();
  v.vy = p.vy.data();
  v.theta = p.theta.data();
  v.omega = p.omega.data();
  v.fx = p.fx.data();
  v.fy = p.fy.data();
  v.tq = p.tq.data();
  v.diameter = p.diameter.data();
  v.inv_mass = p.inv_mass.data();
  v.inv_inertia = p.inv_inertia.data();
  v.npairs = s.nl.size();
  v.pi = s.nl.i.data();
  v.pj = s.nl.j.data();
  v.ut = s.nl.ut.data();
  v.active = s.nl.active.data();
  v.sx = s.nl.sx.data();
  v.sy = s.nl.sy.data();
  for (int w = 0; w < kNumWalls; ++w) {
    v.wall_ut[w] = s.wall.ut[w].data();
    v.wall_active[w] = s.wall.active[w].data();
  }
  v.box = s.box;
  v.law = s.law;
  v.friction = s.variant.friction;
  v.rotation = s.variant.rotation;
  v.damping = s.variant.damping;
  v.polydisperse = s.variant.polydisperse;
  v.periodic = s.variant.periodic;
  v.d0 = s.variant.diameter;
  v.dt = s.integ.dt;
  v.order = s.integ.order;
  v.head = s.integ.head;
  for (int q = 0; q < kNumQuantities; ++q) {
    v.y0[q] = s.integ.y0[q].data();
    v.pred[q] = s.integ.pred[q].data();
    for (int k = 0; k < kMaxAdamsOrder; ++k) v.hist[q][k] = s.integ.hist[q][k].data();
  }
  return v;
}

}  // namespace jamdem
