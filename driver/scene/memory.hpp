#pragma once
// What a scene needs in memory, estimated before anything is allocated, and what the
// machine has (docs/reliability.md, "Memory"). A scene whose estimate is past the memory
// available is refused (exit 2) with both numbers, instead of dying of std::bad_alloc or
// the kernel's OOM killer hours into the run.
#include <cstddef>
#include <string>

#include "driver/scene/scene.hpp"

namespace jamdem {

struct MemoryNeed {
  std::size_t disks = 0;
  double pairs_per_disk = 0;  // neighbour-list pairs, at the densest packing the scene may reach
  double state_bytes = 0;     // one state of the system: disks, integrator, list, history, grid
  double states = 0;          // states held at once: the run's, a fork, stored jump states, file images
  double working_bytes = 0;   // the running state's buffers beyond a stored state
  double bytes() const { return state_bytes * states + working_bytes; }
  // "1000000000 disks x 496 B x 2 states + 520 GB working = 1.5 TB"
  std::string describe() const;
};

// An upper estimate: the list's pairs from the densest packing the scene allows (the larger
// of its phi and protocol.phi_max) with the smallest disks, each array at the capacity the
// engine grows it to; the states a protocol holds at once (pressure_target: its
// protocol.keep_states stored jump states and a probe), and with checkpoints or an output
// file the in-memory image of what is written.
MemoryNeed memory_need(const Scene& sc, bool checkpoints);

struct MemoryAvailable {
  double bytes = 0;    // the least of the limits below (infinity when none could be read)
  std::string source;  // which one: "MemAvailable (/proc/meminfo)", "cgroup memory.max", "RLIMIT_AS"
};
MemoryAvailable memory_available();

// Throws InputError when `copies` runs of the scene (sweep workers) need more than is
// available, naming the estimate, the limit and what to lower.
void check_memory(const Scene& sc, bool checkpoints, int copies = 1);

// Bytes as "1.1 kB", "3.3 GB" (powers of 1000, two significant digits and more).
std::string format_bytes(double bytes);

}  // namespace jamdem
