#include "driver/protocol/protocol.hpp"

#include <memory>

#include "driver/output/checkpoint.hpp"
#include "driver/protocol/protocol_internal.hpp"
#include "driver/run/run_guard.hpp"

namespace jamdem {

void affine_jump(System& s, double sx, double sy) {
  Box& b = s.box;
  const double cx = 0.5 * (b.xlo + b.xhi), cy = 0.5 * (b.ylo + b.yhi);
  b.xlo = cx - (cx - b.xlo) * sx;
  b.xhi = cx + (b.xhi - cx) * sx;
  b.ylo = cy - (cy - b.ylo) * sy;
  b.yhi = cy + (b.yhi - cy) * sy;
  Particles& p = s.p;
  for (std::size_t i = 0; i < p.n; ++i) {
    p.x[i] = cx + (p.x[i] - cx) * sx;
    p.y[i] = cy + (p.y[i] - cy) * sy;
  }
  s.integ.restart();
}

ProtocolState initial_state(const Scene& scene) {
  ProtocolState st;
  st.search.dyn_threshold = scene.protocol.pressure_target;
  return st;
}

namespace {

// The protocol of the scene, from where its state stands.
void run_stages(Context& ctx, System& s) {
  ProtocolState& st = ctx.st;
  if (st.stage == Stage::Protocol) {
    switch (ctx.pr.kind) {
      case Scene::Kind::Compact:
        if (ctx.pr.phi_target > 0)
          compact_to_phi(ctx, s);
        else
          compact_to_pressure(ctx, s);
        break;
      case Scene::Kind::PressureCurve:
        pressure_curve(ctx, s);
        break;
      case Scene::Kind::Relax:
        st.result.final = relax_measure(ctx, s, "relax", true);
        st.result.has_final = true;
        break;
      default:
        break;
    }
    st.stage = Stage::Biaxial;
  }
  if (st.stage == Stage::Biaxial) {
    if (ctx.sc.biaxial.enabled) biaxial(ctx, s);
    st.stage = Stage::Done;
  }
}

}  // namespace

ProtocolResult run_protocol(const Scene& scene, System& sys, Backend& backend, TimeSeries& ts, std::uint64_t every,
                            bool progress, RunGuard* guard, Checkpointer* checkpoints, Bag* resume) {
  if (sys.p.n == 0)  // a compaction or relaxation of nothing would never reach its target
    throw std::runtime_error("the " + kind_name(scene.protocol.kind) + " protocol needs at least one particle");
  ProtocolState st = initial_state(scene);
  if (resume) {
    Archive a(*resume, true);
    a.push("protocol");
    io(a, st);
    a.pop();
  } else {
    ts.add(sys.step, sys.time(), backend.observe(sys));
  }
  StepLoop* loop = nullptr;
  StepHooks hooks;
  hooks.guard = guard;
  hooks.checkpoints = checkpoints;
  hooks.save = [&](Archive& a) {
    st.result.steps_total = loop->steps_run();
    io_run_state(a, sys, ts);
    a.push("protocol");
    io(a, st);
    a.pop();
  };
  hooks.series = &ts;
  hooks.sample_every = every;
  hooks.dt = scene.dt;
  hooks.progress = progress;
  StepLoop steps(backend, std::move(hooks), st.result.steps_total);
  loop = &steps;
  Context ctx{scene, scene.protocol, steps, st, progress};
  run_stages(ctx, sys);
  st.result.steps_total = steps.steps_run();
  return std::move(st.result);
}

// ---- checkpoint contents of the protocol (docs/checkpoint.md) ----

void io(Archive& a, Measurement& m) {
  a.f64("phi", m.phi);
  a.f64("window_xlo", m.window.xlo);
  a.f64("window_xhi", m.window.xhi);
  a.f64("window_ylo", m.window.ylo);
  a.f64("window_yhi", m.window.yhi);
  for (int w = 0; w < kNumWalls; ++w) a.f64("wall_pressure_" + std::to_string(w), m.wall_pressure[w]);
  a.f64("pressure_wall", m.pressure_wall);
  a.f64("sigma_xx", m.sigma_xx);
  a.f64("sigma_xy", m.sigma_xy);
  a.f64("sigma_yx", m.sigma_yx);
  a.f64("sigma_yy", m.sigma_yy);
  a.f64("pressure_virial", m.pressure_virial);
  a.f64("z", m.z);
  a.f64("z_no_rattlers", m.z_no_rattlers);
  a.f64("rattler_fraction", m.rattler_fraction);
  a.val("n_contacts", m.n_contacts);
  a.val("n_wall_contacts", m.n_wall_contacts);
  a.f64("psi6", m.psi6);
  a.val("n_bond_angles", m.n_bond_angles);
  a.f64("kinetic_energy", m.kinetic_energy);
  a.f64("time", m.time);
  a.u64("step", m.step);
}

void io(Archive& a, Relaxed& r) {
  io(a, r.m);
  a.u64("relax_steps", r.relax.steps);
  a.val("relax_reached", r.relax.reached);
  a.f64("relax_kinetic_energy", r.relax.kinetic_energy);
  a.f64("relax_pressure_drift", r.relax.pressure_drift);
  a.val("relax_literal_static", r.relax.literal_static);
  a.f64("relax_force_imbalance", r.relax.force_imbalance);
  a.f64("relax_torque_imbalance", r.relax.torque_imbalance);
  a.f64("relax_ke_network", r.relax.ke_network);
  a.f64("relax_ke_rattlers", r.relax.ke_rattlers);
  a.val("relax_unjammed", r.relax.unjammed);
  a.f64("pressure", r.pressure);
  a.u64("hash", r.hash);
  a.f64("dt_crit", r.dt_crit);
  a.f64("dt_over_limit", r.dt_over_limit);
}

void io(Archive& a, PhiC& c) {
  a.f64("fit", c.fit);
  a.f64("fit_error", c.fit_error);
  a.val("fit_points", c.fit_points);
  a.f64("slope", c.slope);
  a.f64("threshold", c.threshold);
  a.f64("threshold_error", c.threshold_error);
}

void io(Archive& a, ProtocolResult& r) {
  a.val("has_final", r.has_final);
  a.push("final");
  io(a, r.final);
  a.pop();
  a.records("compaction", r.compaction, [&](CompactionSample& c) {
    a.u64("jump", c.jump);
    a.u64("step", c.step);
    a.f64("time", c.time);
    a.f64("width", c.width);
    a.f64("height", c.height);
    a.f64("phi", c.phi);
    a.f64("pressure_wall", c.pressure_wall);
  });
  a.records("probes", r.probes, [&](Probe& p) {
    a.u64("jump", p.jump);
    a.f64("phi_before_relax", p.phi_before_relax);
    io(a, p.r);
  });
  a.val("pressure_bracketed", r.pressure_bracketed);
  a.records("curve", r.curve, [&](CurvePoint& c) {
    a.f64("phi_target", c.phi_target);
    a.u64("jump", c.jump);
    a.u64("sample", c.sample);
    io(a, c.r);
  });
  a.records("phi_c_samples", r.phi_c_samples, [&](PhiC& c) { io(a, c); });
  a.push("phi_c");
  io(a, r.phi_c);
  a.pop();
  a.records("biaxial", r.biaxial, [&](BiaxialPoint& b) {
    a.f64("eps_yy", b.eps_yy);
    a.f64("sigma_xx", b.sigma_xx);
    a.f64("sigma_yy", b.sigma_yy);
    a.f64("eps_xx_interior", b.eps_xx_interior);
    a.f64("eps_yy_interior", b.eps_yy_interior);
    io(a, b.r);
  });
  a.f64("E", r.E);
  a.f64("nu", r.nu);
  a.u64("relax_guard_hits", r.relax_guard_hits);
  a.u64("relaxations", r.relaxations);
  a.u64("relax_steps_total", r.relax_steps_total);
  a.u64("steps_total", r.steps_total);
  a.arr("relax_steps", r.relax_steps);
  a.u64("literal_static", r.literal_static);
  a.u64("unjammed", r.unjammed);
  a.f64("dt_over_limit", r.dt_over_limit);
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
