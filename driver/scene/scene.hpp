#pragma once
// A scene: the complete, validated input of a run (docs/scenes.md lists every key).
#include "driver/base/errors.hpp"
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/contact_law.hpp"
#include "kernels/integrators.hpp"
#include "kernels/measure.hpp"

namespace jamdem {

// The whole text of an input file (scene, particle CSV), read only if it is a regular file
// (a directory, a device or a FIFO is refused by name: reading /dev/zero would never end)
// of at most max_bytes; a UTF-8 byte-order mark at the start is dropped. `what` names the
// file in messages ("scene file"). Throws InputError.
std::string read_input_file(const std::string& path, const char* what, std::uintmax_t max_bytes);

struct Scene {
  std::string origin = "<default scene>";  // where it was read from

  // [box]
  double width = 0.0;   // resolved: walls at x = 0 and width
  double height = 0.0;  // resolved: walls at y = 0 and height (default: width)
  // box.boundary: "walls" (default) or "periodic", for both axes or as [x, y]
  bool periodic_x = false, periodic_y = false;

  // [particles]
  std::string file;       // CSV or a run's HDF5 file to read (empty: generate)
  std::string packing;    // with an HDF5 file: the stored packing's group ("": the file's final state)
  std::size_t count = 0;  // resolved
  double phi = 0.0;       // resolved (generated); 0 for a scene read from a file
  std::vector<double> diameters{1.0, 1.0 / 1.4};
  std::vector<double> fractions{0.5, 0.5};
  std::uint64_t seed = 1;
  double speed = 0.0;
  double density = 1.0;
  std::string placement = "random";  // random | lattice
  bool allow_overlap = false;

  // [contact]
  ContactParams law;

  // [run]
  double dt = 0.022;
  IntegratorKind integrator = IntegratorKind::Adams;
  int adams_order = 1;
  std::uint64_t steps = 10000;
  double skin = 0.3;
  int reorder_every = 1;
  std::uint64_t output_every = 0;  // 0: steps / 100 (at least 1)
  std::string kernel = "auto";     // auto: the leanest kernel variant; general: all parts

  // [protocol] (docs/scenes.md): what the run does with the system.
  enum class Kind { Run, Compact, PressureCurve, Relax };
  struct Protocol {
    Kind kind = Kind::Run;
    bool rate_given_as_strain_rate = true;  // which of the two the scene gave
    double strain_rate = 1.42e-3;           // resolved from delta_tau if that was given
    double delta_tau = 0.0;                 // resolved: delta_w / (width * strain_rate)
    double delta_w = 0.05;
    double phi_target = 0.0;          // compact: stop at this interior phi (0: unused)
    double pressure_target = 0.0;     // compact: stop at this static pressure (0: unused)
    std::vector<double> phi_targets;  // pressure_curve
    std::uint64_t samples = 1;        // pressure_curve: compactions, seeds seed, seed + 1, ...
    double ke_threshold = 1e-14;
    bool ke_without_free_spin = false;  // ke_criterion = "total" or "no_free_spin"
    std::uint64_t max_relax_steps = 200000;
    std::uint64_t min_relax_steps = 100;  // KE is judged only after these (a jump leaves KE as it was)
    // static_criterion = "network" (default): static when the load-bearing network (after
    // rattler removal) has net force and torque per disk below force_tolerance of the mean
    // contact force, its kinetic energy below ke_threshold and the judged pressure changed
    // by less than drift_tolerance of itself over the last 1000 steps (judged every 100
    // steps). "ke": the paper's literal criterion, total KE (or ke_criterion) < ke_threshold.
    bool static_network = true;
    double force_tolerance = 1e-6;
    double drift_tolerance = 1e-6;
    bool zero_rattlers = false;            // rattlers = "zero": rattlers stopped once static
    bool fire = false;                     // relaxation = "fire": FIRE instead of plain dynamics
    std::uint64_t probe_every = 4;         // pressure_target: jumps between relaxed probes
    std::uint64_t keep_states = 64;        // pressure_target: stored jump states to bisect on
    double phi_max = 0.95;                 // compaction gives up beyond this interior phi
    bool pressure_virial = false;          // pressure = "wall" (mean of the four) or "virial"
    double phi_c_threshold = 1e-4;         // phi_c: first phi with static p above this
    double phi_c_fit_max_pressure = 1e-2;  // phi_c: linear fit over threshold < p <= this
  } protocol;

  // [biaxial] (after compact or relax)
  struct Biaxial {
    bool enabled = false;
    double strain = 0.01;
    int increments = 10;
    bool virial_stress = true;     // stress = "virial" (interior window) or "wall"
    bool interior_strain = false;  // strain_measure = "box" (imposed) or "interior" (fitted)
  } biaxial;

  // [measure]
  MeasureOptions measure;

  // [output] (command-line --out / --png take precedence; not part of the resolved scene)
  std::string out_hdf5, out_png;
  // output.packings: which measured packings keep their state and contact network in the
  // HDF5 file (all; the final one only; none, as a run without an HDF5 file or a sweep task).
  enum class Packings { All, Final, None } packings = Packings::All;
  // [output] trajectories (docs/trajectories.md): the files, each "" when off, and when
  // frames are taken.
  struct Trajectory {
    std::string h5md;           // trajectory: H5MD file (and its XDMF sidecar h5md + ".xdmf")
    std::string dump;           // dump: LAMMPS `dump custom` text
    std::string dump_contacts;  // dump_contacts: LAMMPS `dump local` text of the contacts
    std::uint64_t every = 0;    // snapshot_every: a frame every this many main-path steps (0: none)
    bool jumps = false;         // snapshot_jumps: a frame after every compaction jump
    bool measured = false;      // snapshot_measured: a frame at every measured relaxed packing
    bool any() const { return !h5md.empty() || !dump.empty() || !dump_contacts.empty(); }
  } trajectory;

  // The scene with every default filled in, as TOML (stored in output files).
  std::string resolved_toml() const;
  std::uint64_t sample_interval() const;
};

std::string kind_name(Scene::Kind k);  // "run", "compact", "pressure_curve", "relax"
// The mean area of a disk drawn with these diameters and number fractions.
double mean_disk_area(const std::vector<double>& diameters, const std::vector<double>& fractions);

// Parses TOML text (name is used in messages) and applies `--set section.key=value`
// overrides. `base_dir` resolves a relative particles.file. Throws InputError.
Scene parse_scene(const std::string& text, const std::string& name, const std::vector<std::string>& overrides,
                  const std::string& base_dir = ".");
Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides);
// load_scene_file, or the embedded default scene when path is empty.
Scene load_scene_or_default(const std::string& path, const std::vector<std::string>& overrides);

// The scene `jamdem run` uses when none is given.
extern const char* const kDefaultScene;

}  // namespace jamdem
