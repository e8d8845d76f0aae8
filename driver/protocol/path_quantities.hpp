#pragma once
// The quantities of the protocol's paths and of its phi_c estimate, declared once as those
// of a relaxed packing are (driver/protocol/relaxed_quantities.hpp): a compaction jump, the
// own fields of a probe, a p(phi) point and a biaxial increment (their packings are
// Relaxed), a PhiC, and the run's own results. The run's HDF5 groups /compaction, /probes, /pressure_curve and
// /biaxial, the checkpoint, the sweep's own columns of these and phi_c's JSON keys are made
// from them.
#include <span>

#include "driver/output/quantities.hpp"
#include "driver/protocol/protocol.hpp"

namespace jamdem {

std::span<const QuantitySpec<CompactionSample>> compaction_quantities();
std::span<const QuantitySpec<Probe>> probe_quantities();
std::span<const QuantitySpec<CurvePoint>> curve_point_quantities();
std::span<const QuantitySpec<BiaxialPoint>> biaxial_point_quantities();
std::span<const QuantitySpec<PhiC>> phi_c_quantities();
// The run's own results (its moduli, the counts of its relaxations): the attributes of the
// run's HDF5 groups, the protocol's JSON keys, a sweep task's /summary columns.
std::span<const QuantitySpec<ProtocolResult>> run_quantities();

}  // namespace jamdem
