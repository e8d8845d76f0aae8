// The scalar backend: the reference every other backend must match bit for bit.
// Each phase is the plainest loop over the kernels in kernels/step_kernels.hpp.
#include "backends/backend.hpp"
#include "backends/observables.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

namespace {

// One instantiation per kernel variant, each a function of its own: inlined into one body,
// the twelve of them left GCC's inliner short of budget for the kernels inside.
template <class F>
[[gnu::noinline]] void forces_of(System& s, bool advance) {
  if (advance) {
    kernels::pair_forces_scatter<true, F>(s, 0, s.nl.size());
    if (s.variant.walls) kernels::wall_forces<true, F>(s, 0, s.p.n);
  } else {
    kernels::pair_forces_scatter<false, F>(s, 0, s.nl.size());
    if (s.variant.walls) kernels::wall_forces<false, F>(s, 0, s.p.n);
  }
}

class ScalarBackend final : public Backend {
 public:
  std::string name() const override { return "scalar"; }
  int threads() const override { return 1; }
  Observables observe(const System& s) override { return reference_observables(s); }

 protected:
  double max_displacement2(const System& s) override { return jamdem::max_displacement2(s); }

  void build_list(System& s) override {
    collect_history(s);
    if (s.reorder_every > 0 && s.nl.builds % static_cast<std::uint64_t>(s.reorder_every) == 0) reorder_by_cell(s);
    build_pairs(s);
    restore_history(s);
  }

  void forces(System& s, bool advance) override {
    kernels::zero_forces(s, 0, s.p.n);
    // the kernel variant picks the instantiation (kernels/variant.hpp)
    with_variant(s.variant, [&]<class F>() { forces_of<F>(s, advance); });
  }

  void verlet_first(System& s) override { kernels::verlet_kick_drift(s, 0, s.p.n); }
  void verlet_second(System& s) override { kernels::verlet_kick(s, 0, s.p.n); }
  void adams_store(System& s, int slot) override { kernels::adams_store(s, 0, s.p.n, slot); }
  void adams_predict(System& s, int m) override { kernels::adams_predict_range(s, 0, s.p.n, m); }
  void adams_correct(System& s, int m, int new_slot) override {
    kernels::adams_correct_range(s, 0, s.p.n, m, new_slot);
  }
  void adams_correct_predict(System& s, int m, int new_slot) override {
    kernels::ScalarLoops::adams_correct_predict(make_view(s), 0, s.p.n, m, new_slot);
  }
};

}  // namespace

std::unique_ptr<Backend> make_scalar_backend() { return std::make_unique<ScalarBackend>(); }

}  // namespace jamdem
