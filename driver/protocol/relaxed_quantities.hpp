#pragma once
// The measured quantities of a relaxed packing (a Relaxed: its Measurement, how its
// relaxation ended, the judged pressure and the stability margin), declared once. Every
// writer of a Relaxed is made from this table (driver/output/quantities.hpp): the summary
// line of `jamdem run`, its --json summary, the measurement arrays of the run's HDF5 file,
// the checkpoint, and the sweep's /summary, curve/ and biaxial/ columns.
#include <span>

#include "driver/output/quantities.hpp"
#include "driver/protocol/protocol.hpp"

namespace jamdem {

std::span<const QuantitySpec<Relaxed>> relaxed_quantities();

}  // namespace jamdem
