// The checkpoint contents of a protocol's results (docs/checkpoint.md). The fields of a
// relaxed packing and of the protocol's paths are their declared quantities
// (driver/protocol/relaxed_quantities.hpp, path_quantities.hpp), as are the run's own
// results, each under its checkpoint name, so a quantity declared there is checkpointed
// with no line here.
#include <algorithm>
#include <stdexcept>

#include "driver/output/checkpoint.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/protocol/path_quantities.hpp"
#include "driver/protocol/relaxed_quantities.hpp"

namespace jamdem {

void io(Archive& a, Relaxed& r) { io_quantities(a, relaxed_quantities(), r); }

namespace {

// The packing of a record, kept apart from its scalar fields (a record's fields are columns).
void io_packing(Archive& a, Relaxed& r) {
  bool have = r.packing != nullptr;
  a.val("packing_present", have);
  if (!have) {
    if (a.loading()) r.packing.reset();
    return;
  }
  Snapshot snap = a.loading() ? Snapshot{} : *r.packing;
  a.push("packing");
  io(a, snap);
  a.pop();
  if (a.loading()) r.packing = std::make_shared<const Snapshot>(std::move(snap));
}

// The packings of records already read (one group each, in their order).
void io_packings(Archive& a, const std::string& name, const std::vector<Relaxed*>& rs) {
  std::vector<char> slots(rs.size());
  std::size_t k = 0;
  a.groups(name, slots, [&](char&) {
    if (k >= rs.size()) throw std::runtime_error("checkpoint: more packings under " + name + " than records");
    io_packing(a, *rs[k++]);
  });
}

template <class T>
std::vector<Relaxed*> records_of(std::vector<T>& v) {
  std::vector<Relaxed*> rs;
  for (T& x : v) rs.push_back(&x.r);
  return rs;
}

}  // namespace

void io(Archive& a, PhiC& c) { io_quantities(a, phi_c_quantities(), c); }

void io(Archive& a, ProtocolResult& r) {
  a.val("has_final", r.has_final);
  a.push("final");
  io(a, r.final);
  a.pop();
  a.records("compaction", r.compaction, [&](CompactionSample& c) { io_quantities(a, compaction_quantities(), c); });
  a.records("probes", r.probes, [&](Probe& p) {
    io_quantities(a, probe_quantities(), p);
    io(a, p.r);
  });
  a.records("curve", r.curve, [&](CurvePoint& c) {
    io_quantities(a, curve_point_quantities(), c);
    io(a, c.r);
  });
  a.records("phi_c_samples", r.phi_c_samples, [&](PhiC& c) { io(a, c); });
  a.push("phi_c");
  io(a, r.phi_c);
  a.pop();
  a.records("biaxial", r.biaxial, [&](BiaxialPoint& b) {
    io_quantities(a, biaxial_point_quantities(), b);
    io(a, b.r);
  });
  a.arr("relax_steps", r.relax_steps);
  io_quantities(a, run_quantities(), r);
  a.push("packings");
  io_packings(a, "final", {&r.final});
  io_packings(a, "probes", records_of(r.probes));
  io_packings(a, "curve", records_of(r.curve));
  io_packings(a, "biaxial", records_of(r.biaxial));
  a.pop();
  a.u64("branch_step", r.branch_step);
  a.u64("chosen_jump", r.chosen_jump);
  a.push("discarded");
  io(a, r.discarded);
  a.pop();
}

StepStats step_stats(std::vector<std::uint64_t> steps) {
  StepStats st;
  if (steps.empty()) return st;
  std::sort(steps.begin(), steps.end());
  st.min = steps.front();
  st.median = steps[(steps.size() - 1) / 2];
  st.max = steps.back();
  return st;
}

}  // namespace jamdem
