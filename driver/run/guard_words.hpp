#pragma once
// A guard failure as the user reads it: the kernel's facts (kernels/guards.hpp: step,
// particle, quantity, limit) and what to do about it in the terms of the command line and
// the scene file, which the kernels do not know.
#include <string>

#include "kernels/guards.hpp"

namespace jamdem {

std::string guard_message(const GuardFailure& f);

}  // namespace jamdem
