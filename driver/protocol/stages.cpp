#include "driver/protocol/stages.hpp"

#include <stdexcept>

#include "driver/output/checkpoint.hpp"
#include "driver/protocol/protocol_internal.hpp"

namespace jamdem {

struct Stages::Impl {
  const Scene& scene;
  ProtocolState st;
  StepLoop loop;
  Impl(const Scene& sc, Backend& b, TimeSeries* series, std::uint64_t steps_run)
      : scene(sc), st(initial_state(sc)), loop(b, hooks(sc, series), steps_run) {}
  static StepHooks hooks(const Scene& sc, TimeSeries* series) {
    StepHooks h;
    h.series = series;
    h.sample_every = sc.sample_interval();
    h.dt = sc.dt;
    return h;
  }
  Context ctx() { return Context{scene, scene.protocol, loop, st, false}; }
  void count() { st.result.steps_total = loop.steps_run(); }
};

Stages::Stages(const Scene& scene, Backend& backend, TimeSeries* series, std::uint64_t steps_run)
    : impl_(std::make_unique<Impl>(scene, backend, series, steps_run)) {
  impl_->st.result.steps_total = steps_run;
}

Stages::~Stages() = default;

void Stages::steps(System& s, std::uint64_t n) {
  for (std::uint64_t k = 0; k < n; ++k) impl_->loop.step(s, true);
  impl_->count();
}

CompactionSample Stages::jump(System& s) {
  Context ctx = impl_->ctx();
  CompactState& cs = impl_->st.compact;
  begin_compaction(ctx, s);
  compaction_jump(ctx, s, impl_->scene.protocol.phi_max);
  const CompactionSample out{cs.k, s.step, s.time(), s.box.width(), s.box.height(), cs.phi, cs.p_dyn};
  ++cs.k;
  impl_->count();
  return out;
}

Relaxed Stages::relax(System& s) {
  Context ctx = impl_->ctx();
  Relaxed r = relax_measure(ctx, s, "relax", true);
  ProtocolResult& res = impl_->st.result;
  res.final = r;
  res.has_final = true;
  impl_->count();
  return r;
}

BiaxialPoint Stages::biaxial_increment(System& s) {
  if (!impl_->st.result.has_final)
    throw std::logic_error("a biaxial test starts from a relaxed packing: relax() it first");
  if (impl_->scene.biaxial.increments < 1) throw std::logic_error("biaxial.increments is 0");
  Context ctx = impl_->ctx();
  BiaxialPoint p = jamdem::biaxial_increment(ctx, s);
  impl_->count();
  return p;
}

const ProtocolResult& Stages::results() const { return impl_->st.result; }
std::uint64_t Stages::steps_run() const { return impl_->loop.steps_run(); }

void Stages::io(Archive& a) { jamdem::io(a, impl_->st); }

void Stages::copy_from(const Stages& other) { impl_->st = other.impl_->st; }

}  // namespace jamdem
