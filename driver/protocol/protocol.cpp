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

void Context::take_path_of(const RelaxedFork& f) {
  TimeSeries* ts = loop.hooks().series;
  if (!ts) return;
  res().discarded.append(ts->split_after(f.branch_step));
  ts->append(f.series);
  res().branch_step = f.branch_step;
}

void Context::restart_path(System& s) {
  TimeSeries* ts = loop.hooks().series;
  if (!ts) return;
  *ts = TimeSeries{};
  res().compaction.clear();
  loop.sample_now(s);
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
                            bool progress, RunGuard* guard, Checkpointer* checkpoints, Bag* resume,
                            Trajectory* trajectory, std::atomic<std::uint64_t>* particle_steps) {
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
  hooks.trajectory = trajectory;
  hooks.particle_steps = particle_steps;
  StepLoop steps(backend, std::move(hooks), st.result.steps_total);
  loop = &steps;
  Context ctx{scene, scene.protocol, steps, st, progress};
  run_stages(ctx, sys);
  st.result.steps_total = steps.steps_run();
  if (scene.packings == Scene::Packings::Final) {  // only the final packing keeps its state
    for (auto& p : st.result.probes) p.r.packing.reset();
    for (auto& c : st.result.curve) c.r.packing.reset();
    for (auto& b : st.result.biaxial) b.r.packing.reset();
  }
  return std::move(st.result);
}

}  // namespace jamdem
