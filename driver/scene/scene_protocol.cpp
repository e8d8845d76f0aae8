// The sections of a scene that say what the run does: [protocol] (which keys each kind
// takes, the jump schedule of a compaction, its goals, when a relaxation is static),
// [biaxial], [measure] and [output].
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "driver/scene/scene_internal.hpp"

namespace jamdem::scene_toml {

namespace {

using Kind = Scene::Kind;

// protocol.kind, then every [protocol] key given checked against the keys that kind uses.
void parse_kind(const Reader& r, Scene::Protocol& pr) {
  std::string sv;
  static const std::map<std::string, Kind> kinds = {
      {"run", Kind::Run}, {"compact", Kind::Compact}, {"pressure_curve", Kind::PressureCurve}, {"relax", Kind::Relax}};
  if (r.choice("protocol", "kind", {"run", "compact", "pressure_curve", "relax"}, sv)) pr.kind = kinds.at(sv);
  // Keys each kind uses; any other [protocol] key is an error for that kind.
  static const std::map<Kind, std::set<std::string>> uses = {
      {Kind::Run, {"kind"}},
      {Kind::Relax,
       {"kind", "ke_threshold", "ke_criterion", "max_relax_steps", "min_relax_steps", "static_criterion",
        "force_tolerance", "drift_tolerance", "rattlers", "relaxation"}},
      {Kind::Compact,
       {"kind", "strain_rate", "delta_tau", "delta_w", "phi_target", "pressure_target", "ke_threshold", "ke_criterion",
        "max_relax_steps", "min_relax_steps", "probe_every", "keep_states", "phi_max", "pressure", "static_criterion",
        "force_tolerance", "drift_tolerance", "rattlers", "relaxation"}},
      {Kind::PressureCurve,
       {"kind", "strain_rate", "delta_tau", "delta_w", "phi_targets", "ke_threshold", "ke_criterion", "max_relax_steps",
        "min_relax_steps", "phi_max", "phi_c_threshold", "phi_c_fit_max_pressure", "pressure", "samples",
        "static_criterion", "force_tolerance", "drift_tolerance", "rattlers", "relaxation"}},
  };
  for (const auto& key : schema().at("protocol"))
    if (const auto* v = r.get("protocol", key); v && !uses.at(pr.kind).count(key))
      fail(*v, "protocol." + key,
           "not used with protocol.kind = \"" + kind_name(pr.kind) + "\"; it takes: " + join(uses.at(pr.kind)));
}

// protocol.delta_w and the rate (strain_rate or delta_tau, the other follows); a
// compaction's jumps must come no faster than the steps and their schedule must fit its
// step counter.
void parse_jumps(const Reader& r, Scene& s) {
  Scene::Protocol& pr = s.protocol;
  const bool compacts = pr.kind == Kind::Compact || pr.kind == Kind::PressureCurve;
  r.real("protocol", "delta_w", Range{0.0, kInf, true, true}, pr.delta_w);
  const bool has_rate = r.real("protocol", "strain_rate", kPositive, pr.strain_rate);
  const bool has_tau = r.real("protocol", "delta_tau", kPositive, pr.delta_tau);
  if (has_rate && has_tau)
    fail(*r.get("protocol", "delta_tau"), "protocol.delta_tau",
         "give protocol.strain_rate or protocol.delta_tau, not both (delta_tau = delta_w / (box.width * strain_rate))");
  if (compacts) {
    if (!(pr.delta_w < s.width))
      fail(*r.get("protocol", "delta_w"), "protocol.delta_w", "must be below box.width = " + fmt_num(s.width));
    pr.rate_given_as_strain_rate = !has_tau;
    if (has_tau)
      pr.strain_rate = pr.delta_w / (s.width * pr.delta_tau);
    else
      pr.delta_tau = pr.delta_w / (s.width * pr.strain_rate);
    if (pr.delta_tau < s.dt)
      fail(*r.get("protocol", has_tau ? "delta_tau" : "strain_rate"),
           has_tau ? "protocol.delta_tau" : "protocol.strain_rate",
           "gives delta_tau = " + fmt_num(pr.delta_tau) + ", below one time step run.dt = " + fmt_num(s.dt) +
               "; jumps would come faster than steps");
    // The jump schedule counts steps in 64 bits: at most box.width / delta_w jumps of
    // delta_tau / dt steps each must stay below 2^62, i.e. strain_rate * dt >= 2^-62.
    const double max_steps = std::ldexp(1.0, 62);
    if (!((s.width / pr.delta_w) * (pr.delta_tau / s.dt) < max_steps))
      fail(*r.get("protocol", has_tau ? "delta_tau" : "strain_rate"),
           has_tau ? "protocol.delta_tau" : "protocol.strain_rate",
           "gives one jump every " + fmt_num(pr.delta_tau / s.dt, 3) + " steps; the schedule of up to " +
               fmt_num(s.width / pr.delta_w, 3) + " jumps must stay below 2^62 steps: " +
               (has_tau ? "delta_tau <= " + fmt_num(max_steps * s.dt * pr.delta_w / s.width, 3)
                        : "strain_rate >= " + fmt_num(1.0 / (max_steps * s.dt), 3)));
  }
}

// Where a compaction stops (phi_max, phi_target or pressure_target, the phi_targets of a
// pressure curve), how the pressure is judged and how many samples a curve takes.
void parse_goals(const Reader& r, Scene& s) {
  Scene::Protocol& pr = s.protocol;
  std::string sv;
  std::int64_t iv = 0;
  r.real("protocol", "phi_max", Range{0.0, 1.0, true, true}, pr.phi_max);
  const Range unit_open{0.0, 1.0, true, true};
  const bool has_phi = r.real("protocol", "phi_target", unit_open, pr.phi_target);
  const bool has_p = r.real("protocol", "pressure_target", kPositive, pr.pressure_target);
  if (pr.kind == Kind::Compact) {
    if (has_phi == has_p) {
      const std::string msg =
          "protocol.kind = \"compact\" needs exactly one of protocol.phi_target and protocol.pressure_target";
      if (has_phi) fail(*r.get("protocol", "pressure_target"), "protocol.pressure_target", msg);
      throw InputError(s.origin + ": key 'protocol.phi_target': " + msg);
    }
    if (has_phi && !(pr.phi_target < pr.phi_max))
      fail(*r.get("protocol", "phi_target"), "protocol.phi_target",
           "must be below protocol.phi_max = " + fmt_num(pr.phi_max));
  }
  if (pr.kind == Kind::PressureCurve) {
    if (!r.reals("protocol", "phi_targets", unit_open, pr.phi_targets))
      throw InputError(s.origin +
                       ": key 'protocol.phi_targets': required with protocol.kind = \"pressure_curve\" (an ascending "
                       "array of interior packing fractions)");
    for (std::size_t k = 1; k < pr.phi_targets.size(); ++k)
      if (!(pr.phi_targets[k] > pr.phi_targets[k - 1]))
        fail(*r.get("protocol", "phi_targets"), "protocol.phi_targets",
             "must be strictly ascending (entry " + std::to_string(k + 1) + " is " + fmt_num(pr.phi_targets[k]) +
                 " after " + fmt_num(pr.phi_targets[k - 1]) + ")");
    if (!(pr.phi_targets.back() < pr.phi_max))
      fail(*r.get("protocol", "phi_targets"), "protocol.phi_targets",
           "the last target must be below protocol.phi_max = " + fmt_num(pr.phi_max));
  }
  if (r.choice("protocol", "pressure", {"wall", "virial"}, sv)) {
    pr.pressure_virial = sv == "virial";
    if (!pr.pressure_virial && s.periodic_x && s.periodic_y)
      fail(*r.get("protocol", "pressure"), "protocol.pressure",
           "\"wall\" on a box periodic in both axes, which has no walls: use \"virial\" (the default there)");
  } else if (s.periodic_x && s.periodic_y) {
    pr.pressure_virial = true;  // no walls: the virial pressure of the whole box
  }
  if (r.integer("protocol", "samples", 1, 100000, iv)) {
    pr.samples = static_cast<std::uint64_t>(iv);
    if (pr.samples > 1 && !s.file.empty())
      fail(*r.get("protocol", "samples"), "protocol.samples",
           "several samples need generated particles (particles.seed + k), not particles.file");
  }
}

// When a relaxation is static and how long it may take.
void parse_static(const Reader& r, Scene::Protocol& pr) {
  std::string sv;
  std::int64_t iv = 0;
  r.real("protocol", "ke_threshold", kPositive, pr.ke_threshold);
  if (r.choice("protocol", "ke_criterion", {"total", "no_free_spin"}, sv))
    pr.ke_without_free_spin = sv == "no_free_spin";
  if (r.choice("protocol", "static_criterion", {"network", "ke"}, sv)) pr.static_network = sv == "network";
  r.real("protocol", "force_tolerance", Range{0.0, 1.0, true, true}, pr.force_tolerance);
  r.real("protocol", "drift_tolerance", Range{0.0, 1.0, true, true}, pr.drift_tolerance);
  if (r.choice("protocol", "rattlers", {"keep", "zero"}, sv)) pr.zero_rattlers = sv == "zero";
  if (r.choice("protocol", "relaxation", {"plain", "fire"}, sv)) pr.fire = sv == "fire";
  if (r.integer("protocol", "max_relax_steps", 1, std::numeric_limits<std::int64_t>::max(), iv))
    pr.max_relax_steps = static_cast<std::uint64_t>(iv);
  if (r.integer("protocol", "min_relax_steps", 0, std::numeric_limits<std::int64_t>::max(), iv))
    pr.min_relax_steps = static_cast<std::uint64_t>(iv);
  if (pr.min_relax_steps > pr.max_relax_steps)
    fail(*r.get("protocol", r.get("protocol", "min_relax_steps") ? "min_relax_steps" : "max_relax_steps"),
         "protocol.min_relax_steps",
         "must not exceed protocol.max_relax_steps = " + std::to_string(pr.max_relax_steps));
}

// The probes of a compaction to a static pressure and the fit of phi_c.
void parse_probes_and_phi_c(const Reader& r, Scene::Protocol& pr) {
  std::int64_t iv = 0;
  if (r.integer("protocol", "probe_every", 1, 1000000, iv)) pr.probe_every = static_cast<std::uint64_t>(iv);
  if (r.integer("protocol", "keep_states", 2, 100000, iv)) pr.keep_states = static_cast<std::uint64_t>(iv);
  if (pr.keep_states < pr.probe_every + 1)
    fail(*r.get("protocol", r.get("protocol", "keep_states") ? "keep_states" : "probe_every"),
         r.get("protocol", "keep_states") ? "protocol.keep_states" : "protocol.probe_every",
         "protocol.keep_states must be at least protocol.probe_every + 1 (the bisection needs the states between two "
         "probes)");
  r.real("protocol", "phi_c_threshold", kPositive, pr.phi_c_threshold);
  r.real("protocol", "phi_c_fit_max_pressure", kPositive, pr.phi_c_fit_max_pressure);
  if (!(pr.phi_c_fit_max_pressure > pr.phi_c_threshold))
    fail(*r.get("protocol", r.get("protocol", "phi_c_fit_max_pressure") ? "phi_c_fit_max_pressure" : "phi_c_threshold"),
         "protocol.phi_c_fit_max_pressure", "must be above protocol.phi_c_threshold = " + fmt_num(pr.phi_c_threshold));
}

// [biaxial]: its keys need biaxial.enabled, and the test follows a compaction or a relaxation.
void parse_biaxial(const Reader& r, Scene& s) {
  const Scene::Protocol& pr = s.protocol;
  std::string sv;
  std::int64_t iv = 0;
  Scene::Biaxial& bx = s.biaxial;
  r.boolean("biaxial", "enabled", bx.enabled);
  r.real("biaxial", "strain", Range{0.0, 0.5, true, false}, bx.strain);
  if (r.integer("biaxial", "increments", 1, 100000, iv)) bx.increments = static_cast<int>(iv);
  if (r.choice("biaxial", "stress", {"virial", "wall"}, sv)) bx.virial_stress = sv == "virial";
  if (r.choice("biaxial", "strain_measure", {"box", "interior"}, sv)) bx.interior_strain = sv == "interior";
  if (!r.get("biaxial", "enabled"))
    for (const char* k : {"strain", "increments", "stress", "strain_measure"})
      if (const auto* v = r.get("biaxial", k))
        fail(*v, std::string("biaxial.") + k,
             "given without biaxial.enabled, which is false by default: set enabled = true to run the biaxial "
             "test (or enabled = false to keep it off with these keys)");
  if (bx.enabled && pr.kind != Kind::Compact && pr.kind != Kind::Relax)
    fail(*r.get("biaxial", "enabled"), "biaxial.enabled",
         "the biaxial test follows protocol.kind = \"compact\" or \"relax\", not \"" + kind_name(pr.kind) + "\"");
}

// [output]'s trajectory keys: the three files, and when frames are taken (which needs one of them).
void parse_trajectory(const Reader& r, Scene::Trajectory& t) {
  std::int64_t iv = 0;
  r.text("output", "trajectory", t.h5md);
  r.text("output", "dump", t.dump);
  r.text("output", "dump_contacts", t.dump_contacts);
  if (r.integer("output", "snapshot_every", 0, std::numeric_limits<std::int64_t>::max(), iv))
    t.every = static_cast<std::uint64_t>(iv);
  r.boolean("output", "snapshot_jumps", t.jumps);
  r.boolean("output", "snapshot_measured", t.measured);
  if (r.get("output", "trajectory") || r.get("output", "dump") || r.get("output", "dump_contacts")) return;
  for (const char* k : {"snapshot_every", "snapshot_jumps", "snapshot_measured"})
    if (const auto* v = r.get("output", k))
      fail(*v, std::string("output.") + k,
           "given without output.trajectory, output.dump or output.dump_contacts, which take the frames: name "
           "one of them (\"\" keeps it off with these keys)");
}

}  // namespace

void parse_protocol(const Reader& r, Scene& s) {
  parse_kind(r, s.protocol);
  parse_jumps(r, s);
  parse_goals(r, s);
  parse_static(r, s.protocol);
  parse_probes_and_phi_c(r, s.protocol);
  parse_biaxial(r, s);

  std::int64_t iv = 0;
  std::string sv;
  r.real("measure", "window", kNonNegative, s.measure.window);
  if (r.integer("measure", "rattler_min_contacts", 0, 100, iv)) s.measure.rattler_min_contacts = static_cast<int>(iv);

  r.text("output", "hdf5", s.out_hdf5);
  r.text("output", "png", s.out_png);
  if (r.choice("output", "packings", {"all", "final"}, sv))
    s.packings = sv == "all" ? Scene::Packings::All : Scene::Packings::Final;
  parse_trajectory(r, s.trajectory);
}

}  // namespace jamdem::scene_toml
