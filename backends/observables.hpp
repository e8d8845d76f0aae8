#pragma once
// Reference observables: every sum in fixed order (kernels/reduction.hpp).
#include "backends/backend.hpp"

namespace jamdem {
// threads > 1 computes the chunk sums in parallel; the bits do not depend on threads.
Observables compute_observables(const System& s, int threads);
inline Observables reference_observables(const System& s) { return compute_observables(s, 1); }
}  // namespace jamdem
