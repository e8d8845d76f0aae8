// What a checkpoint holds of a System and of a time series: every field that later
// arithmetic depends on (docs/checkpoint.md), one io() per part of the state, the same
// function for writing and for loading (Archive knows which), and the checks that what
// was loaded fits together.
#include <algorithm>
#include <string>
#include <vector>

#include "driver/output/checkpoint.hpp"
#include "driver/output/hdf5_out.hpp"

namespace jamdem {

#if defined(__x86_64__) && defined(__GLIBCXX__)
// A member added to the state must be added to io() below too, or a resumed run silently
// loses it; these sizes (x86-64, libstdc++) make such a change fail to compile here.
#define JAMDEM_STATE_SIZE(T, n)                                         \
  static_assert(sizeof(T) == (n), #T                                    \
                " changed: add the new state to io(Archive&, System&) " \
                "in driver/output/checkpoint_state.cpp, then update this size")
JAMDEM_STATE_SIZE(System, 2080);
JAMDEM_STATE_SIZE(Particles, 320);
JAMDEM_STATE_SIZE(Box, 40);
JAMDEM_STATE_SIZE(ContactParams, 48);
JAMDEM_STATE_SIZE(IntegratorState, 1072);
JAMDEM_STATE_SIZE(NeighborList, 208);
JAMDEM_STATE_SIZE(WallHistory, 192);
JAMDEM_STATE_SIZE(KernelVariant, 16);
#undef JAMDEM_STATE_SIZE
#endif

namespace {

void io(Archive& a, Particles& p) {
  a.push("p");
  a.arr("x", p.x);
  a.arr("y", p.y);
  a.arr("vx", p.vx);
  a.arr("vy", p.vy);
  a.arr("theta", p.theta);
  a.arr("omega", p.omega);
  a.arr("fx", p.fx);  // Verlet's first kick uses the forces of the last evaluation
  a.arr("fy", p.fy);
  a.arr("tq", p.tq);
  a.arr("diameter", p.diameter);
  a.arr("inv_mass", p.inv_mass);
  a.arr("inv_inertia", p.inv_inertia);
  a.arr("id", p.id);
  a.pop();
}

void io(Archive& a, Box& b) {
  a.push("box");
  a.f64("xlo", b.xlo);
  a.f64("xhi", b.xhi);
  a.f64("ylo", b.ylo);
  a.f64("yhi", b.yhi);
  a.val("periodic_x", b.periodic_x);
  a.val("periodic_y", b.periodic_y);
  a.pop();
}

void io(Archive& a, ContactParams& law) {
  a.push("law");
  a.f64("kn", law.kn);
  a.f64("kt", law.kt);
  a.f64("eta_n", law.eta_n);
  a.f64("eta_t", law.eta_t);
  a.f64("mu", law.mu);
  a.val("slip", law.slip);
  a.val("normal_clamp", law.normal_clamp);
  a.val("torque_arm", law.torque_arm);
  a.pop();
}

void io(Archive& a, IntegratorState& in) {
  a.push("integrator");
  a.val("kind", in.kind);
  a.val("order", in.order);
  a.f64("dt", in.dt);
  a.val("count", in.count);
  a.val("head", in.head);
  a.val("needs_start", in.needs_start);
  for (int q = 0; q < kNumQuantities; ++q) {
    a.arr("y0_" + std::to_string(q), in.y0[q]);
    for (int k = 0; k < kMaxAdamsOrder; ++k)
      a.arr("hist_" + std::to_string(q) + "_" + std::to_string(k), in.hist[q][k]);
  }
  // The prediction made ahead (pred) is not kept: it is the predictor's result from what is
  // kept, which the resumed run's first step computes again, bit for bit.
  if (a.loading()) in.drop_prediction();
  a.pop();
}

void io(Archive& a, NeighborList& nl) {
  // The list as it is (its order is the force summation order) and its reference positions:
  // the resumed run rebuilds it at the same step as the uninterrupted one.
  a.push("neighbor_list");
  a.f64("skin", nl.skin);
  a.arr("i", nl.i);
  a.arr("j", nl.j);
  a.arr("ut", nl.ut);
  a.arr("active", nl.active);
  a.arr("sx", nl.sx);  // image shifts (periodic box; empty otherwise)
  a.arr("sy", nl.sy);
  a.arr("x_ref", nl.x_ref);
  a.arr("y_ref", nl.y_ref);
  a.u64("builds", nl.builds);
  a.pop();
}

void io(Archive& a, WallHistory& wall) {
  a.push("wall_history");
  for (int w = 0; w < kNumWalls; ++w) {
    a.arr("ut_" + std::to_string(w), wall.ut[w]);
    a.arr("active_" + std::to_string(w), wall.active[w]);
  }
  a.pop();
}

void io(Archive& a, ContactHistory& history) {
  // The hash: its capacity (the history guard measures it) and its entries sorted by key.
  // Finds give the same answers whatever the slot layout, and the next list build clears it
  // before inserting (ContactHistory::reserve), so the layout never reaches the arithmetic.
  a.push("contact_history");
  std::uint64_t cap = history.capacity();
  a.u64("capacity", cap);
  std::vector<std::uint64_t> keys;
  std::vector<double> values;
  if (!a.loading()) {
    auto e = history.entries();
    std::sort(e.begin(), e.end());
    for (const auto& [k, u] : e) {
      keys.push_back(k);
      values.push_back(u);
    }
  }
  a.arr("keys", keys);
  a.arr("ut", values);
  if (a.loading()) {
    if (keys.size() != values.size()) throw CheckpointError("checkpoint: contact_history keys and ut differ in length");
    if (cap == 0) {
      history.release();
    } else {
      history = ContactHistory(cap);
      if (history.capacity() != cap)
        throw CheckpointError("checkpoint: contact_history capacity is not a power of two");
      for (std::size_t k = 0; k < keys.size(); ++k)
        if (history.insert(keys[k], values[k]) != ContactHistory::Insert::Inserted)
          throw CheckpointError("checkpoint: contact_history holds a duplicate key or more entries than its capacity");
    }
  }
  a.pop();
}

void io(Archive& a, KernelVariant& v) {
  a.push("variant");  // the kernel variant chosen at the start holds for the whole run
  a.val("friction", v.friction);
  a.val("rotation", v.rotation);
  a.val("damping", v.damping);
  a.val("polydisperse", v.polydisperse);
  a.val("walls", v.walls);
  a.val("periodic", v.periodic);
  a.f64("diameter", v.diameter);
  a.pop();
}

// The arrays loaded fit the particles and each other (a checkpoint that passed its checksum
// but was written by a broken run is refused, not stepped).
void check_loaded(System& s) {
  Particles& p = s.p;
  const IntegratorState& in = s.integ;
  const std::size_t cap8 = padded_size(p.n);
  for (auto* v : p.double_arrays())
    if (v->size() != cap8) throw CheckpointError("checkpoint: a particle array does not have n (padded) elements");
  if (p.id.size() != cap8 || s.nl.j.size() != s.nl.i.size() || s.nl.active.size() != s.nl.i.size() ||
      s.nl.x_ref.size() != cap8)
    throw CheckpointError("checkpoint: the neighbour list does not fit the particles");
  if (s.box.periodic_any() != s.variant.periodic ||
      (s.box.periodic_any() && s.nl.builds > 0 &&
       (s.nl.sx.size() != padded_size(s.nl.i.size()) || s.nl.sy.size() != s.nl.sx.size())))
    throw CheckpointError("checkpoint: the image shifts of the neighbour list do not fit its periodic box");
  for (std::size_t k = 0; k < s.nl.i.size(); ++k)
    if (s.nl.i[k] >= p.n || s.nl.j[k] >= p.n)
      throw CheckpointError("checkpoint: a neighbour-list slot is out of range");
  if (in.order < 1 || in.order > kMaxAdamsOrder) throw CheckpointError("checkpoint: integrator order out of range");
}

}  // namespace

void io(Archive& a, System& s) {
  Particles& p = s.p;
  a.val("n", p.n);
  io(a, p);
  io(a, s.box);
  io(a, s.law);
  io(a, s.integ);
  io(a, s.nl);
  io(a, s.wall);
  io(a, s.history);
  io(a, s.variant);
  a.val("reorder_every", s.reorder_every);
  a.f64("max_diameter", s.max_diameter);
  a.u64("step", s.step);
  if (a.loading()) check_loaded(s);
}

void io(Archive& a, TimeSeries& ts) {
  a.arr("step", ts.step);
  a.arr("time", ts.time);
  a.arr("kinetic_energy", ts.kinetic_energy);
  a.arr("potential_energy", ts.potential_energy);
  a.arr("pressure_wall", ts.pressure_wall);
  a.arr("n_contacts", ts.n_contacts);
}

void io_run_state(Archive& a, System& s, TimeSeries& ts) {
  a.push("system");
  io(a, s);
  a.pop();
  a.push("timeseries");
  io(a, ts);
  a.pop();
}

}  // namespace jamdem
