// A scene from its TOML text: the key schema, `--set` overrides, the parse in section
// order (the sections are read in scene_sections.cpp and scene_protocol.cpp), the reading of
// input files and the resolved scene written back as TOML.
#include "driver/scene/scene.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <toml.hpp>

#include "driver/base/toml_text.hpp"
#include "driver/scene/scene_internal.hpp"

namespace jamdem {

std::string kind_name(Scene::Kind k) {
  switch (k) {
    case Scene::Kind::Run:
      return "run";
    case Scene::Kind::Compact:
      return "compact";
    case Scene::Kind::PressureCurve:
      return "pressure_curve";
    default:
      return "relax";
  }
}

namespace scene_toml {

// docs/scenes.md lists every key: a new key goes here, into its section's parser and into
// resolved_toml.
const std::map<std::string, std::set<std::string>>& schema() {
  static const std::map<std::string, std::set<std::string>> s = {
      {"box", {"width", "height", "boundary"}},
      {"particles",
       {"count", "phi", "diameters", "fractions", "seed", "speed", "density", "file", "packing", "placement",
        "allow_overlap"}},
      {"contact", {"kn", "kt", "eta_n", "eta_t", "mu", "slip", "normal_clamp", "torque_arm"}},
      {"run", {"dt", "integrator", "adams_order", "steps", "skin", "reorder_every", "output_every", "kernel"}},
      {"protocol",
       {"kind",
        "strain_rate",
        "delta_tau",
        "delta_w",
        "phi_target",
        "pressure_target",
        "phi_targets",
        "ke_threshold",
        "max_relax_steps",
        "probe_every",
        "keep_states",
        "phi_max",
        "phi_c_threshold",
        "phi_c_fit_max_pressure",
        "pressure",
        "ke_criterion",
        "min_relax_steps",
        "samples",
        "static_criterion",
        "force_tolerance",
        "drift_tolerance",
        "rattlers",
        "relaxation"}},
      {"biaxial", {"enabled", "strain", "increments", "stress", "strain_measure"}},
      {"measure", {"window", "rattler_min_contacts"}},
      {"output",
       {"hdf5", "png", "packings", "trajectory", "dump", "dump_contacts", "snapshot_every", "snapshot_jumps",
        "snapshot_measured"}},
  };
  return s;
}

namespace {

// "allowed sections: box, ...", for an unknown section in the file or in a --set.
std::string allowed_sections() {
  std::set<std::string> secs;
  for (const auto& [k, _] : schema()) secs.insert(k);
  return "allowed sections: " + join(secs);
}

void check_keys(const toml::value& root) {
  for (const auto& [sec, val] : root.as_table()) {
    auto it = schema().find(sec);
    if (it == schema().end()) fail(val, sec, "unknown section; " + allowed_sections());
    if (!val.is_table()) fail(val, sec, "expected a table [" + sec + "]");
    for (const auto& [key, v] : val.as_table())
      if (!it->second.count(key))
        fail(v, sec + "." + key, "unknown key; allowed keys in [" + sec + "]: " + join(it->second));
  }
}

void apply_override(toml::value& root, const std::string& ov) {
  const auto eq = ov.find('=');
  // A long value (a pasted file, a hostile one) is named by its start.
  const std::string name = "--set " + (ov.size() > 80 ? ov.substr(0, 72) + "..." : ov);
  if (eq == std::string::npos) throw InputError(name + ": expected section.key=value");
  std::string path = ov.substr(0, eq);
  const std::string value = ov.substr(eq + 1);
  if (value.find_first_of("\n\r") != std::string::npos)
    throw InputError(
        name.substr(0, name.find_first_of("\n\r")) +
        "...: the value has a line break; a --set value is one line (put longer values in the scene file)");
  path.erase(std::remove_if(path.begin(), path.end(), ::isspace), path.end());
  const auto dot = path.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == path.size() || path.find('.', dot + 1) != std::string::npos)
    throw InputError(name + ": expected section.key=value (one dot)");
  const std::string sec = path.substr(0, dot), key = path.substr(dot + 1);
  check_toml_nesting(value, name);
  std::istringstream is("value = " + value + "\n");
  toml::value parsed;
  try {
    parsed = toml::parse(is, name);
  } catch (const std::exception& e) {
    throw InputError(name + ": the value is not valid TOML (strings need quotes):\n" + e.what());
  }
  if (!schema().count(sec)) throw InputError(name + ": key '" + sec + "': unknown section; " + allowed_sections());
  if (!root.contains(sec)) root.as_table()[sec] = toml::table{};
  auto& t = root.as_table()[sec];
  if (!t.is_table()) throw InputError(name + ": '" + sec + "' is not a table");
  t.as_table()[key] = parsed.at("value");
}

}  // namespace

}  // namespace scene_toml

namespace {

// What a periodic box (box.boundary) cannot do yet: the static-pressure stop probes when the
// dynamic wall pressure after a jump passes the target, and the biaxial test's interior
// strain and wall stress need walls and unwrapped centres.
void refuse_on_periodic(const Scene& s) {
  const std::string at = s.origin + ": key '";
  const std::string why = "' on a periodic box (box.boundary): ";
  if (s.protocol.kind == Scene::Kind::Compact && s.protocol.pressure_target > 0)
    throw InputError(at + "protocol.pressure_target" + why +
                     "the static-pressure stop probes on the dynamic wall pressure, which a periodic box has not; "
                     "compact to protocol.phi_target, or measure p(phi) with protocol.kind = \"pressure_curve\"");
  if (s.biaxial.enabled && s.biaxial.interior_strain)
    throw InputError(at + "biaxial.strain_measure" + why +
                     "\"interior\" fits displacements of centres that wrap round the box; use \"box\"");
  if (s.biaxial.enabled && !s.biaxial.virial_stress && s.periodic_x && s.periodic_y)
    throw InputError(at + "biaxial.stress" + why + "\"wall\" with no walls; use \"virial\"");
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& name, const std::vector<std::string>& overrides,
                  const std::string& base_dir) {
  using namespace scene_toml;
  toml::value root = parse_toml_text(text, name);
  for (const auto& ov : overrides) apply_override(root, ov);
  check_keys(root);
  const Reader r(root);

  Scene s;
  s.origin = name;
  const bool from_file = parse_particles(r, s, base_dir);
  parse_box(r, s, from_file);
  parse_contact(r, s);
  parse_run(r, s);
  parse_protocol(r, s);
  if (s.periodic_x || s.periodic_y) refuse_on_periodic(s);
  if (s.protocol.kind != Scene::Kind::Run && s.file.empty() && s.count == 0)
    throw InputError(s.origin + ": key 'particles.count': the " + kind_name(s.protocol.kind) +
                     " protocol needs at least one particle (use protocol.kind = \"run\" for an empty box)");
  return s;
}

std::string read_input_file(const std::string& path, const char* what, std::uintmax_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    std::ifstream probe(path);  // for the system's reason (missing, permission)
    throw InputError(path + ": cannot read the " + what + " (" + std::strerror(errno ? errno : ENOENT) + ")");
  }
  if (fs::is_directory(st)) throw InputError(path + ": is a directory, not a " + what);
  if (!fs::is_regular_file(st))
    throw InputError(path + ": is not a regular file (a device, FIFO or socket), not a " + what);
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > max_bytes)
    throw InputError(path + ": " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) + " a " +
                     what + " may have");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the " + what + " (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  return text;
}

Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  const std::string text = read_input_file(path, "scene file", std::uintmax_t{16} << 20);
  const auto dir = std::filesystem::path(path).parent_path().string();
  return parse_scene(text, path, overrides, dir.empty() ? "." : dir);
}

Scene load_scene_or_default(const std::string& path, const std::vector<std::string>& overrides) {
  return path.empty() ? parse_scene(kDefaultScene, "<default scene>", overrides) : load_scene_file(path, overrides);
}

std::uint64_t Scene::sample_interval() const {
  if (output_every > 0) return output_every;
  return steps >= 100 ? steps / 100 : 1;
}

std::string Scene::resolved_toml() const {
  std::ostringstream os;
  os.precision(17);
  auto list = [&](const std::vector<double>& v) {
    os << "[";
    for (std::size_t k = 0; k < v.size(); ++k) os << (k ? ", " : "") << v[k];
    os << "]";
  };
  auto side = [](bool periodic) { return periodic ? "\"periodic\"" : "\"walls\""; };
  os << "# resolved from " << origin << "\n[box]\nwidth = " << width << "\nheight = " << height << "\nboundary = ";
  if (periodic_x == periodic_y)
    os << side(periodic_x);
  else
    os << "[" << side(periodic_x) << ", " << side(periodic_y) << "]";
  os << "\n\n[particles]\n";
  if (!file.empty()) {
    os << "file = \"" << file << "\"\n";
    if (!packing.empty()) os << "packing = \"" << packing << "\"\n";
  } else {
    os << "count = " << count << "\n# phi = " << phi << " (follows from box.width and count)\ndiameters = ";
    list(diameters);
    os << "\nfractions = ";
    list(fractions);
    os << "\nseed = " << seed << "\nspeed = " << speed << "\nplacement = \"" << placement << "\"\n";
  }
  os << "density = " << density << "\nallow_overlap = " << (allow_overlap ? "true" : "false")
     << "\n\n[contact]\nkn = " << law.kn << "\nkt = " << law.kt << "\neta_n = " << law.eta_n
     << "\neta_t = " << law.eta_t << "\nmu = " << law.mu << "\nslip = \""
     << (law.slip == SlipRule::Literal ? "literal" : "truncate")
     << "\"\nnormal_clamp = " << (law.normal_clamp ? "true" : "false") << "\ntorque_arm = \""
     << (law.torque_arm == TorqueArm::HalfDiameter ? "half_diameter" : "contact_point") << "\"\n\n[run]\ndt = " << dt
     << "\nintegrator = \"" << (integrator == IntegratorKind::Adams ? "adams" : "verlet")
     << "\"\nadams_order = " << adams_order << "\nsteps = " << steps << "\nskin = " << skin
     << "\nreorder_every = " << reorder_every << "\noutput_every = " << sample_interval() << "\nkernel = \"" << kernel
     << "\"\n";
  const Protocol& pr = protocol;
  os << "\n[protocol]\nkind = \"" << kind_name(pr.kind) << "\"\n";
  if (pr.kind == Kind::Compact || pr.kind == Kind::PressureCurve) {
    if (pr.rate_given_as_strain_rate)
      os << "strain_rate = " << pr.strain_rate << "\n# delta_tau = " << pr.delta_tau << " (follows)\n";
    else
      os << "delta_tau = " << pr.delta_tau << "\n# strain_rate = " << pr.strain_rate << " (follows)\n";
    os << "delta_w = " << pr.delta_w << "\nphi_max = " << pr.phi_max << "\npressure = \""
       << (pr.pressure_virial ? "virial" : "wall") << "\"\n";
  }
  if (pr.kind == Kind::Compact) {
    if (pr.phi_target > 0)
      os << "phi_target = " << pr.phi_target << "\n";
    else
      os << "pressure_target = " << pr.pressure_target << "\nprobe_every = " << pr.probe_every
         << "\nkeep_states = " << pr.keep_states << "\n";
  }
  if (pr.kind == Kind::PressureCurve) {
    os << "phi_targets = ";
    list(pr.phi_targets);
    os << "\nsamples = " << pr.samples << "\nphi_c_threshold = " << pr.phi_c_threshold
       << "\nphi_c_fit_max_pressure = " << pr.phi_c_fit_max_pressure << "\n";
  }
  if (pr.kind != Kind::Run)
    os << "ke_threshold = " << pr.ke_threshold << "\nke_criterion = \""
       << (pr.ke_without_free_spin ? "no_free_spin" : "total") << "\"\nmax_relax_steps = " << pr.max_relax_steps
       << "\nmin_relax_steps = " << pr.min_relax_steps << "\nstatic_criterion = \""
       << (pr.static_network ? "network" : "ke") << "\"\nforce_tolerance = " << pr.force_tolerance
       << "\ndrift_tolerance = " << pr.drift_tolerance << "\nrattlers = \"" << (pr.zero_rattlers ? "zero" : "keep")
       << "\"\nrelaxation = \"" << (pr.fire ? "fire" : "plain") << "\"\n";
  os << "\n[biaxial]\nenabled = " << (biaxial.enabled ? "true" : "false") << "\nstrain = " << biaxial.strain
     << "\nincrements = " << biaxial.increments << "\nstress = \"" << (biaxial.virial_stress ? "virial" : "wall")
     << "\"\nstrain_measure = \"" << (biaxial.interior_strain ? "interior" : "box")
     << "\"\n\n[measure]\nwindow = " << measure.window << "\nrattler_min_contacts = " << measure.rattler_min_contacts
     << "\n";
  return os.str();
}

}  // namespace jamdem
