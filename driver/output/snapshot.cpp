#include "driver/output/snapshot.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "driver/base/h5.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/output/quantities.hpp"
#include "kernels/measure.hpp"
#include "kernels/state_hash.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

namespace {

bool slides(const System& s, const LawResult<double>& r) {
  if (!s.variant.friction || s.law.mu == 0.0) return false;
  return std::abs(r.ft) >= s.law.mu * std::abs(r.fn) * (1.0 - 1e-9) && r.fn != 0.0;
}

}  // namespace

ContactNetwork contact_network(const System& s) {
  ContactNetwork c;
  const Particles& p = s.p;
  const bool history = s.variant.friction;  // else no u^t is stored (kernels/variant.hpp)
  auto add = [&](std::int64_t i, std::int64_t j, const LawResult<double>& r, double ut) {
    c.i.push_back(i);
    c.j.push_back(j);
    c.fn.push_back(r.fn);
    c.ft.push_back(r.ft);
    c.ut.push_back(ut);
    c.sliding.push_back(slides(s, r) ? 1 : 0);
  };
  LawResult<double> r;  // dt = 0: the forces implied by the stored u^t
  for (std::size_t k = 0; k < s.nl.size(); ++k)
    if (kernels::observe_pair(s, k, r)) add(p.id[s.nl.i[k]], p.id[s.nl.j[k]], r, history ? s.nl.ut[k] : 0.0);
  for (std::size_t i = 0; i < p.n; ++i)
    for (int w = 0; w < kNumWalls; ++w)
      if (kernels::observe_wall(s, i, w, r)) add(p.id[i], -1 - w, r, history ? s.wall.ut[w][i] : 0.0);
  return c;
}

Snapshot take_snapshot(const System& s, int rattler_min_contacts) {
  Snapshot snap;
  const Particles& p = s.p;
  snap.step = s.step;
  snap.time = s.time();
  snap.hash = hash_hex(state_hash(s));
  snap.box = {s.box.xlo, s.box.xhi, s.box.ylo, s.box.yhi};
  std::vector<std::uint32_t> order(p.n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return p.id[a] < p.id[b]; });
  auto pick = [&](const AlignedVector<double>& a, std::vector<double>& out) {
    out.resize(p.n);
    for (std::size_t k = 0; k < p.n; ++k) out[k] = a[order[k]];
  };
  snap.id.resize(p.n);
  for (std::size_t k = 0; k < p.n; ++k) snap.id[k] = p.id[order[k]];
  pick(p.x, snap.x);
  pick(p.y, snap.y);
  pick(p.vx, snap.vx);
  pick(p.vy, snap.vy);
  pick(p.theta, snap.theta);
  pick(p.omega, snap.omega);
  pick(p.diameter, snap.diameter);
  pick(p.fx, snap.fx);
  pick(p.fy, snap.fy);
  if (p.tq.size() == p.n) {
    pick(p.tq, snap.torque);
  } else {
    snap.torque.assign(p.n, 0.0);
  }
  MeasureOptions opt;
  opt.rattler_min_contacts = rattler_min_contacts;
  const std::vector<std::uint8_t> by_slot = rattler_flags(s, opt);
  snap.rattler.resize(p.n);
  for (std::size_t k = 0; k < p.n; ++k) snap.rattler[k] = by_slot[order[k]];
  snap.contacts = contact_network(s);
  return snap;
}

void io(Archive& a, Snapshot& snap) {
  a.u64("step", snap.step);
  a.f64("time", snap.time);
  a.text("hash", snap.hash);
  std::vector<double> box(snap.box.begin(), snap.box.end());
  a.arr("box", box);
  if (a.loading()) {
    if (box.size() != 4) throw std::runtime_error("checkpoint: a stored packing's box has not 4 values");
    std::copy(box.begin(), box.end(), snap.box.begin());
  }
  a.arr("id", snap.id);
  a.arr("x", snap.x);
  a.arr("y", snap.y);
  a.arr("vx", snap.vx);
  a.arr("vy", snap.vy);
  a.arr("theta", snap.theta);
  a.arr("omega", snap.omega);
  a.arr("diameter", snap.diameter);
  a.arr("fx", snap.fx);
  a.arr("fy", snap.fy);
  a.arr("torque", snap.torque);
  a.arr("rattler", snap.rattler);
  ContactNetwork& c = snap.contacts;
  // ids as their uint64 bits (a wall partner is negative)
  std::vector<std::uint64_t> ci(c.i.begin(), c.i.end()), cj(c.j.begin(), c.j.end());
  a.arr("contact_i", ci);
  a.arr("contact_j", cj);
  a.arr("contact_fn", c.fn);
  a.arr("contact_ft", c.ft);
  a.arr("contact_ut", c.ut);
  a.arr("contact_sliding", c.sliding);
  if (a.loading()) {
    c.i.assign(ci.begin(), ci.end());
    c.j.assign(cj.begin(), cj.end());
  }
}

void write_snapshot_h5(hid_t g, const Snapshot& snap) {
  auto put = [](hid_t loc, const char* name, const auto& v, const char* unit, const char* meaning) {
    h5::put(loc, name, v);
    describe_dataset(loc, name, unit, meaning);
  };
  {
    h5::Handle st(h5::create_group(g, "state"), H5Gclose, "create group state");
    put(st, "id", snap.id, "1", "particle id, ascending; every /state array is in this order");
    put(st, "x", snap.x, "d", "centre position x");
    put(st, "y", snap.y, "d", "centre position y");
    put(st, "vx", snap.vx, "d / sqrt(rho d^2 / k_n)", "velocity x");
    put(st, "vy", snap.vy, "d / sqrt(rho d^2 / k_n)", "velocity y");
    put(st, "theta", snap.theta, "rad", "rotation angle");
    put(st, "omega", snap.omega, "rad / sqrt(rho d^2 / k_n)", "angular velocity");
    put(st, "diameter", snap.diameter, "d", "diameter");
    put(st, "fx", snap.fx, "k_n d", "force x of the last evaluation (contacts and walls)");
    put(st, "fy", snap.fy, "k_n d", "force y of the last evaluation (contacts and walls)");
    put(st, "torque", snap.torque, "k_n d^2", "torque of the last evaluation");
    std::vector<std::uint32_t> rat(snap.rattler.begin(), snap.rattler.end());
    put(st, "rattler", rat, "1",
        "1: a rattler (fewer than measure.rattler_min_contacts, 3 by default, contacts with non-rattlers and "
        "walls, removed repeatedly)");
    h5::put(st, "box", std::vector<double>(snap.box.begin(), snap.box.end()));
    describe_dataset(st, "box", "d", "wall positions", {"xlo", "xhi", "ylo", "yhi"});
    h5::put_attr<std::uint64_t>(st, "step", snap.step);
    h5::put_attr<double>(st, "time", snap.time);
    h5::put_attr(st, "state_hash", snap.hash);
  }
  {
    const ContactNetwork& c = snap.contacts;
    h5::Handle ct(h5::create_group(g, "contacts"), H5Gclose, "create group contacts");
    put(ct, "i", c.i, "1", "id of the first disk");
    put(ct, "j", c.j, "1", "id of the second disk; a wall: -1 left, -2 right, -3 bottom, -4 top");
    put(ct, "fn", c.fn, "k_n d", "F^n of equation (1), negative: repulsive (force on i is -F^n n - F^t t)");
    put(ct, "ft", c.ft, "k_n d", "F^t of equation (2)");
    put(ct, "ut", c.ut, "d", "tangential displacement u^t (stored history)");
    std::vector<std::uint32_t> sl(c.sliding.begin(), c.sliding.end());
    put(ct, "sliding", sl, "1", "1: |F^t| at the Coulomb cap mu |F^n|");
  }
}

}  // namespace jamdem
