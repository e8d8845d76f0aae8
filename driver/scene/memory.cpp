#include "driver/scene/memory.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "kernels/integrators.hpp"

namespace jamdem {

namespace {

// Bytes per disk that do not depend on the list: 12 float64 arrays and the id of
// Particles, the integrator's y_n, its prediction made ahead and its stored derivatives
// (6 quantities each), the u^t and flags of four walls, the list's reference positions, the
// cell grid's two indices and a cell, the permutation and scratch of a reorder.
double per_disk_bytes(const Scene& sc) {
  const double particles = 12 * 8 + 4 + 2 * 8;
  const double integrator = 6 * 8 * (2.0 + static_cast<double>(sc.adams_order));
  const double walls = 4 * (8 + 1);
  const double grid = 3 * 4;
  const double reorder = 4 + 8;
  return particles + integrator + walls + grid + reorder;
}

// Bytes per list pair: the two slots, u^t and the contact flag, with a quarter more for a
// vector's growth; and, were every pair a contact, its entry in the history hash: a 16-byte
// slot at the 3/4 load limit, the table a power of two (1.5x on average).
constexpr double kPairBytes = 1.25 * (4 + 4 + 8 + 1) + 16.0 / 0.75 * 1.5;

// The list's pairs per disk at the densest packing: the disks within a pair's cutoff
// (their mean diameter + skin) of one disk, at the number density of that packing fraction
// (phi over the mean disk area: the scene's species, or the smallest disk when the disks
// come from a file), halved (each pair once), with a quarter more for the fluctuations of
// a disordered packing.
double pairs_per_disk(const Scene& sc) {
  double dmin = std::numeric_limits<double>::infinity(), mean_d = 0, mean_area = 0, weight = 0;
  for (std::size_t k = 0; k < sc.diameters.size(); ++k) {
    const double d = sc.diameters[k], w = k < sc.fractions.size() ? sc.fractions[k] : 0.0;
    dmin = std::min(dmin, d);
    mean_d += w * d;
    mean_area += w * std::numbers::pi * d * d / 4;
    weight += w;
  }
  if (!(dmin > 0) || !std::isfinite(dmin)) return 0;
  if (!sc.file.empty() || !(weight > 0)) {
    mean_d = dmin;
    mean_area = std::numbers::pi * dmin * dmin / 4;
  } else {
    mean_d /= weight;
    mean_area /= weight;
  }
  const double phi = std::min(1.0, std::max(sc.phi, sc.protocol.phi_max));
  const double rc = mean_d + sc.skin;
  return 1.25 * 0.5 * (phi / mean_area) * std::numbers::pi * rc * rc;
}

// What the running state needs beyond a stored copy: the backend's buffers, the list
// build's candidate pairs and keys, the sort and reorder scratch. Measured as the peak
// resident set of 20 steps of 10^6 disks (lattice, simd and scalar backends, phi 0.5 and
// 0.84) less the state: about 400 bytes a disk and 35 a pair; taken a little above.
constexpr double kWorkingPerDisk = 450, kWorkingPerPair = 40;

// The least of the readable limits on this process's memory.
void limit(MemoryAvailable& m, double bytes, const char* source) {
  if (bytes > 0 && bytes < m.bytes) {
    m.bytes = bytes;
    m.source = source;
  }
}

double meminfo_available() {
  std::ifstream f("/proc/meminfo");
  std::string key;
  double kb = 0;
  std::string unit;
  while (f >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return 0;
}

double cgroup_left() {
  std::ifstream max("/sys/fs/cgroup/memory.max"), cur("/sys/fs/cgroup/memory.current");
  std::string m;
  double used = 0;
  if (!(max >> m) || m == "max" || !(cur >> used)) return 0;
  try {
    return std::stod(m) - used;
  } catch (const std::exception&) {
    return 0;
  }
}

}  // namespace

std::string format_bytes(double b) {
  static const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (b >= 1000 && u < 6) {
    b /= 1000;
    ++u;
  }
  char s[32];
  std::snprintf(s, sizeof s, b < 10 ? "%.1f %s" : "%.0f %s", b, units[u]);
  return s;
}

std::string MemoryNeed::describe() const {
  std::ostringstream os;
  os << disks << " disks x " << format_bytes(disks ? state_bytes / static_cast<double>(disks) : 0) << " x " << states
     << (states == 1 ? " state" : " states") << " + " << format_bytes(working_bytes)
     << " working = " << format_bytes(bytes());
  return os.str();
}

MemoryNeed memory_need(const Scene& sc, bool checkpoints) {
  MemoryNeed m;
  m.disks = sc.count;
  m.pairs_per_disk = pairs_per_disk(sc);
  const double n = static_cast<double>(sc.count);
  m.state_bytes = n * (per_disk_bytes(sc) + m.pairs_per_disk * kPairBytes);
  m.working_bytes = n * (kWorkingPerDisk + m.pairs_per_disk * kWorkingPerPair);
  const Scene::Protocol& pr = sc.protocol;
  double held = 1;                             // the run's own state
  if (pr.kind != Scene::Kind::Run) held += 1;  // a fork: a probe, a p(phi) point, the biaxial start
  if (pr.kind == Scene::Kind::Compact && pr.pressure_target > 0) held += static_cast<double>(pr.keep_states);
  // The file being written is built in memory first (driver/base/h5_image.hpp): a
  // checkpoint holds every state held; an output file (always possible, --out) one.
  m.states = held + (checkpoints ? held : 1);
  return m;
}

MemoryAvailable memory_available() {
  MemoryAvailable m;
  m.bytes = std::numeric_limits<double>::infinity();
  limit(m, meminfo_available(), "MemAvailable (/proc/meminfo)");
  limit(m, cgroup_left(), "cgroup memory.max");
  rlimit r{};
  if (getrlimit(RLIMIT_AS, &r) == 0 && r.rlim_cur != RLIM_INFINITY)
    limit(m, static_cast<double>(r.rlim_cur), "RLIMIT_AS (ulimit -v)");
  return m;
}

void check_memory(const Scene& sc, bool checkpoints, int copies) {
  const MemoryNeed need = memory_need(sc, checkpoints);
  const MemoryAvailable have = memory_available();
  const double total = need.bytes() * std::max(1, copies);
  if (!(total > have.bytes)) return;
  std::string msg = sc.origin + ": this run needs about " + need.describe();
  if (copies > 1) msg += " for each of " + std::to_string(copies) + " workers";
  msg += ", more than the " + format_bytes(have.bytes) + " available (" + have.source + "); lower particles.count";
  if (sc.protocol.kind == Scene::Kind::Compact && sc.protocol.pressure_target > 0)
    msg += " or protocol.keep_states (" + std::to_string(sc.protocol.keep_states) + " stored states)";
  if (copies > 1) msg += ", or run fewer workers (--workers)";
  throw InputError(msg);
}

}  // namespace jamdem
