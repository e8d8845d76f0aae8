#pragma once
// Trajectories (docs/trajectories.md): the state over time in the formats visualisers open.
// One Trajectory owns the files of [output] trajectory, dump and dump_contacts while a run
// writes them, each at a temporary beside its target (FILE.partial), and appends one frame
// at a time; close() completes them (the XDMF sidecar of the H5MD file, the seal of the H5MD
// file) and puts each in place by a rename. Every frame is a Snapshot (snapshot.hpp), so the
// formats and the run's own HDF5 file show the same numbers; taking one only reads the
// System, so writing trajectories never changes a run's bits.
//   trajectory     H5MD 1.1 (particles/all: box, position, velocity, force, ...; the
//                  contact network per frame in /contacts; why each frame was taken in
//                  /frames; the sidecar's connectivity in /xdmf), and FILE.xdmf, XDMF 2
//                  pointing into it: per frame the disks and the contacts as lines
//                  (ParaView's "XDMF Reader")
//   dump           LAMMPS `dump custom` text (OVITO, LAMMPS's read_dump)
//   dump_contacts  LAMMPS `dump local` text of the disk-disk contacts (OVITO: bonds)
// The step of a frame is the run's step clock (every step the run has taken, main path and
// forks), which only grows, as H5MD asks; the state's own step is beside it in /frames.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "driver/base/errors.hpp"
#include "driver/output/output_policy.hpp"
#include "driver/output/snapshot.hpp"
#include "driver/scene/scene.hpp"
#include "kernels/system.hpp"

namespace jamdem {

// A trajectory file that cannot be written (the path and why): the run fails (exit 3).
class TrajectoryError : public Error {
 public:
  explicit TrajectoryError(const std::string& what) : Error(what, Exit::Failed) {}
};

// The headers of jamdem's LAMMPS dumps: the columns of `dump custom` (ids from 1, as
// LAMMPS numbers atoms: jamdem's id + 1) and of the contacts' `dump local`.
inline constexpr const char* kDumpAtomsColumns = "ITEM: ATOMS id type x y z radius vx vy omegaz fx fy";
inline constexpr const char* kDumpContactsColumns = "ITEM: ENTRIES id1 id2 fn ft ut sliding";
inline constexpr const char* kDumpZBounds = "-0.5 0.5";  // a 2D box as LAMMPS writes one: z in [-0.5, 0.5]

// The type of each disk: 1 for the largest diameter, 2 for the next, ... (bidisperse: 1
// large, 2 small).
std::vector<int> diameter_types(const std::vector<double>& diameter);

// One frame of each dump as text (step: the TIMESTEP written; types: diameter_types).
std::string dump_atoms_frame(const Snapshot& snap, std::uint64_t step, const std::vector<int>& types);
std::string dump_contacts_frame(const Snapshot& snap, std::uint64_t step);

// Whether path holds a dump jamdem wrote: kind "dump" (atoms) or "dump_contacts". A dump has
// no room for a marker (a comment line would break its readers), so its first frame's
// header lines are compared with jamdem's own (the z bounds line and the column line).
bool jamdem_dump(const std::string& path, const std::string& kind);

class Trajectory {
 public:
  // Opens the files of scene.trajectory that are named (none: a Trajectory that writes
  // nothing). Throws TrajectoryError.
  explicit Trajectory(const Scene& scene);
  ~Trajectory();  // not closed: the temporaries are removed, the targets are as they were
  Trajectory(const Trajectory&) = delete;
  Trajectory& operator=(const Trajectory&) = delete;

  // snapshot_every: a frame is due after a main-path step that ends at a multiple of it.
  bool due(std::uint64_t state_step) const { return every_ > 0 && state_step % every_ == 0; }
  // Whether frames of this reason are written: "jump" with snapshot_jumps, "measured" with
  // snapshot_measured, any other reason always.
  bool takes(const char* reason) const;

  // A frame of s, taken for reason, at the run's step clock (StepLoop::steps_run()). A frame
  // of the same clock and state hash as the one before is not written again: its reason is
  // added to that one's ("every,measured").
  void frame(const System& s, const char* reason, std::uint64_t clock);
  // The same from a snapshot already taken of the state (with the scene's rattler rule);
  // dt converts the clock to the frame's time.
  void frame(const Snapshot& snap, const char* reason, std::uint64_t clock, double dt);
  // The first frame of a fresh run (reason "start"): a System whose neighbour list was never
  // built is copied and given one, so the frame holds its contacts.
  void start(const System& s, std::uint64_t clock);

  // Completes the files and puts them in place; status ("complete", "stopped") goes into the
  // H5MD file. Throws TrajectoryError (the targets are then as they were).
  void close(const std::string& status);

  std::size_t frames() const { return frames_; }
  // The files of t (those named), as the output policy judges them (kinds "trajectory",
  // "xdmf", "dump", "dump_contacts"; output_policy.hpp).
  static std::vector<OutputPath> outputs(const Scene::Trajectory& t);

 private:
  class H5md;
  class Dump;
  std::unique_ptr<H5md> h5md_;
  std::unique_ptr<Dump> atoms_, contacts_;
  std::uint64_t every_ = 0;
  bool jumps_ = false, measured_ = false;
  int rattler_min_contacts_ = 3;
  std::vector<int> types_;  // of the first frame (diameters never change)
  std::size_t frames_ = 0;
  std::uint64_t last_clock_ = 0;
  std::string last_hash_;
};

}  // namespace jamdem
