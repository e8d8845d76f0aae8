#pragma once
// Reference observables: every sum in fixed order (kernels/reduction.hpp).
#include "backends/backend.hpp"

namespace jamdem {
Observables reference_observables(const System& s);
}
