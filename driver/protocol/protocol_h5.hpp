#pragma once
// The measurements of a protocol run in the run's HDF5 file: groups /measurements,
// /compaction, /probes, /pressure_curve and /biaxial (layout in docs/hdf5.md).
#include <hdf5.h>

#include "driver/protocol/protocol.hpp"
#include "driver/scene/scene.hpp"

namespace jamdem {

void write_protocol_h5(hid_t file, const Scene& scene, const ProtocolResult& r);

}  // namespace jamdem
