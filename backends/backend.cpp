#include "backends/backend.hpp"

#include <stdexcept>

namespace jamdem {

std::unique_ptr<Backend> make_scalar_backend();

void Backend::rebuild(System& s) {
  if (s.p.n == 0) {
    s.nl.i.clear();
    s.nl.j.clear();
    s.nl.ut.clear();
    s.nl.active.clear();
    ++s.nl.builds;
    return;
  }
  build_list(s);
}

void Backend::ensure_list(System& s) {
  const double half = 0.5 * s.nl.skin;
  if (s.nl.builds == 0 || !(max_displacement2(s) <= half * half)) rebuild(s);
}

void Backend::step(System& s) {
  IntegratorState& in = s.integ;
  if (in.needs_start) {
    // Forces at the current state without advancing u^t: Verlet's first kick needs them,
    // Adams needs f_n to start its history.
    ensure_list(s);
    forces(s, false);
    if (in.kind == IntegratorKind::Adams) {
      in.head = 0;
      adams_store(s, 0);
      in.count = 1;
    }
    in.needs_start = false;
  }
  if (in.kind == IntegratorKind::Verlet) {
    verlet_first(s);
    ensure_list(s);
    forces(s, true);
    verlet_second(s);
  } else {
    const int m = in.count < in.order ? in.count : in.order;
    adams_predict(s, m);
    ensure_list(s);
    forces(s, true);
    const int new_slot = (in.head + 1) % in.order;
    adams_correct(s, m, new_slot);
    in.head = new_slot;
    if (in.count < in.order) ++in.count;
  }
  ++s.step;
}

std::vector<BackendInfo> list_backends() {
  return {
      {"scalar", true, "reference: one thread, plain loops (the oracle)"},
      {"simd", false, "not in this build"},
      {"omp", false, "not in this build"},
      {"omp-simd", false, "not in this build"},
  };
}

std::unique_ptr<Backend> make_backend(const std::string& name, int threads) {
  if (name == "scalar") {
    if (threads != 1)
      throw std::invalid_argument("backend 'scalar' runs on one thread; --threads " +
                                  std::to_string(threads) + " needs a threaded backend");
    return make_scalar_backend();
  }
  std::string known;
  for (const auto& b : list_backends())
    known += "\n  " + b.name + (b.compiled ? "" : " (" + b.note + ")");
  throw std::invalid_argument("unknown or unavailable backend '" + name + "'; backends:" + known);
}

}  // namespace jamdem
