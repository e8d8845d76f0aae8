// The protocol's state in a checkpoint (under /protocol, docs/checkpoint.md).
#include "driver/protocol/protocol_state.hpp"

#include "driver/output/checkpoint.hpp"

namespace jamdem {

namespace {

// A shared_ptr<System> that may be empty.
void io(Archive& a, const std::string& name, std::shared_ptr<System>& p) {
  bool have = p != nullptr;
  a.val(name + "_present", have);
  if (!have) {
    if (a.loading()) p.reset();
    return;
  }
  if (a.loading()) p = std::make_shared<System>();
  a.push(name);
  io(a, *p);
  a.pop();
}

void io(Archive& a, RelaxedFork& f) {
  io(a, f.r);
  io(a, "system", f.system);
  a.u64("branch_step", f.branch_step);
  a.push("series");
  io(a, f.series);
  a.pop();
}

void io(Archive& a, RelaxState& rs) {
  a.push("relax");
  a.val("active", rs.active);
  a.u64("steps", rs.steps);
  a.f64("ke_start", rs.ke_start);
  a.arr("p_hist", rs.p_hist);
  a.u64("judged_at", rs.judged_at);
  a.f64("measure_start", rs.measure_start);
  a.u64("unjammed_since", rs.unjammed_since);
  a.f64("fire_alpha", rs.fire_alpha);
  a.u64("fire_downhill", rs.fire_downhill);
  a.pop();
}

void io(Archive& a, CompactState& cs) {
  a.push("compact");
  a.val("active", cs.active);
  a.val("in_after", cs.in_after);
  a.u64("start", cs.start);
  a.u64("k", cs.k);
  a.f64("phi0", cs.phi0);
  a.f64("phi", cs.phi);
  a.f64("p_dyn", cs.p_dyn);
  a.pop();
}

void io(Archive& a, PressureSearch& ps) {
  a.push("pressure_target");
  a.u64("next_probe", ps.next_probe);
  a.f64("dyn_threshold", ps.dyn_threshold);
  a.u64("below", ps.below);
  a.u64("above", ps.above);
  a.groups("kept", ps.kept, [&](std::pair<std::uint64_t, System>& e) {
    a.u64("jump", e.first);
    io(a, e.second);
  });
  std::vector<std::pair<std::uint64_t, RelaxedFork>> probed(ps.probed.begin(), ps.probed.end());
  a.groups("probed", probed, [&](auto& e) {
    a.u64("jump", e.first);
    io(a, e.second);
  });
  if (a.loading()) ps.probed = {probed.begin(), probed.end()};
  a.pop();
}

void io(Archive& a, CurveState& cv) {
  a.push("pressure_curve");
  a.u64("sample", cv.sample);
  a.val("next", cv.next);
  a.val("first", cv.first);
  a.push("last_fork");
  io(a, cv.last_fork);
  a.pop();
  a.pop();
}

void io(Archive& a, BiaxialState& bs) {
  a.push("biaxial");
  a.val("started", bs.started);
  a.val("jumped", bs.jumped);
  a.f64("h0", bs.h0);
  a.val("k", bs.k);
  a.arr("ids", bs.ids);
  a.arr("x0", bs.x0);
  a.arr("y0", bs.y0);
  a.pop();
}

}  // namespace

void io(Archive& a, ProtocolState& st) {
  int stage = static_cast<int>(st.stage);
  a.val("stage", stage);
  st.stage = static_cast<Stage>(stage);
  a.val("phase", st.phase);
  a.val("main_path", st.main_path);
  io(a, st.relax);
  io(a, st.compact);
  io(a, "fork", st.fork);
  a.f64("fork_phi", st.fork_phi);
  a.u64("fork_branch", st.fork_branch);
  a.push("fork_series");
  io(a, st.fork_series);
  a.pop();
  io(a, st.search);
  io(a, st.curve);
  io(a, st.biaxial);
  a.push("result");
  io(a, st.result);
  a.pop();
}

}  // namespace jamdem
