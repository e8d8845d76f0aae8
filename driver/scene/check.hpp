#pragma once
// `jamdem check SCENE`: the derived physics of a scene and the stability limit of each
// integrator (docs/stability.md); the dt refusal shared with `jamdem run`.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "driver/scene/scene.hpp"
#include "kernels/stability.hpp"
#include "kernels/system.hpp"

namespace jamdem {

// One contact type: two disk sizes, or a disk and a wall (dj = 0).
struct PairPhysics {
  double di = 0, dj = 0;
  double meff = 0;              // m_i m_j / (m_i + m_j); wall: m_i
  ModeModel normal;             // k_n/meff, eta_n/meff
  ModeModel tangential;         // 3 k_t/meff, 3 eta_t/meff (translation and rotation, arm d/2)
  bool has_tangential = false;  // mu > 0 and (k_t > 0 or eta_t > 0)
  bool overdamped = false;      // normal damping ratio >= 1: no rebound
  double restitution = 0;       // e = exp(-pi g / w); 0 when overdamped
  double contact_time = 0;      // pi / w; infinite when overdamped
  double tunnel_speed = 0;      // approach speed at which the largest overlap reaches
                                // d_i/2 + d_j/2 (the centres meet; pairs pass through each
                                // other above it) or, at a wall, d_i/2 (the centre reaches it)
  std::string name() const;     // "1-1", "1-0.714", "1-wall"
};

struct ModeLimit {
  Method method;
  double dt_crit = 0;  // the smallest over the pair types and both modes
  std::string mode;    // which one: "normal 0.714-0.714", "tangential 0.714-wall", ...
};

struct SceneStability {
  std::vector<PairPhysics> pairs;
  NetworkStiffness network;       // the collective modes used (scene_stability: the larger of bound and reference)
  std::vector<ModeLimit> limits;  // verlet, adams-1 .. adams-5
  ModeLimit scene;                // the scene's integrator
  // scene_stability only: the bound for any packing of these disks, the reference packing
  // (and the scene's own initial contacts), and the limits of that reference alone.
  NetworkStiffness bound, reference;
  std::vector<ModeLimit> reference_limits;
};

// Distinct diameters of the particles (sorted; for more than 8 sizes: the 4 smallest and
// the 4 largest, which hold the stiffest and the softest modes).
std::vector<double> distinct_diameters(const System& s);

// The limits over the isolated contact types and, with a network, over the collective
// normal and tangential modes of that packing (kernels/stability.hpp).
SceneStability analyse_stability(const ContactParams& law, const std::vector<double>& diameters, double density,
                                 IntegratorKind kind, int order, const NetworkStiffness* network = nullptr,
                                 bool only_scene_method = false);

// The contact network of a dense packing of the scene's disks: 256 disks of its sizes (equal
// numbers) and law on a shuffled lattice at phi = 0.85, relaxed for 5 time units (at most
// 2000 steps) with Verlet at a fifth of its pair limit; and of the scene's own initial
// state when it has contacts. The larger eigenvalues of the two.
NetworkStiffness dense_reference(const Scene& scene, const System& initial);

// A bound on the collective modes of any packing of disks of these diameters (no
// overlap between neighbours): the largest eigenvalues of M^-1 G_n and M^-1 G_t are at most
// the largest over disks of a per-disk matrix of its contacts (docs/stability.md, "A bound
// for any packing"), maximised over the neighbourhoods these sizes allow. For one size it
// is attained by the triangular crystal (normal 6/m, tangential with rotation 24/m).
NetworkStiffness neighbourhood_bound(const std::vector<double>& diameters, double density);

// The limits over the pairs and the larger of neighbourhood_bound and dense_reference:
// what `jamdem check` prints and what `jamdem run` enforces.
SceneStability scene_stability(const Scene& scene, const System& initial, bool only_scene_method = false);

// The message `jamdem run` and `jamdem check` print when dt is above the scene's limit
// (or when the integrator has no stable dt for it); nothing when dt is below it.
std::optional<std::string> dt_refusal(const Scene& scene, const SceneStability& st);

class Backend;  // backends/backend.hpp

// Particle-steps per second of backend stepping a copy of sys: `warm` untimed steps, then
// steps until `seconds` have passed or max_steps were timed. steps: how many were timed.
struct Throughput {
  double rate = 0;
  std::uint64_t steps = 0;
};
Throughput measure_throughput(Backend& backend, const System& sys, std::uint64_t warm, std::uint64_t max_steps,
                              double seconds);

struct CheckOptions {
  std::string scene_path;
  std::vector<std::string> overrides;
  std::string backend = "auto";  // as `jamdem run`
  int threads = 1;
  double throughput = 0;  // particle-steps/s; 0: measured on a short run of the scene
  bool force = false;
};

// Exit status: 0 fine, 2 bad input or dt above the limit (unless force).
int check_command(const CheckOptions& opt);

}  // namespace jamdem
