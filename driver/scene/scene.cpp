#include "driver/scene/scene.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <toml.hpp>

#include "driver/base/toml_text.hpp"
#include "kernels/contact_history.hpp"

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

namespace {

using Table = toml::table;

std::string where(const toml::value& v) {
  const auto loc = v.location();
  std::ostringstream os;
  os << loc.file_name();
  if (loc.line() > 0) os << ":" << loc.line();
  return os.str();
}

// x with `digits` significant digits (17: as read back exactly; 3 for derived numbers in messages).
std::string fmt_num(double x, int digits = 17) {
  std::ostringstream os;
  os.precision(digits);
  os << x;
  return os.str();
}

[[noreturn]] void fail(const toml::value& v, const std::string& key, const std::string& what) {
  throw InputError(where(v) + ": key '" + key + "': " + what);
}

// Allowed keys per section; anything else is an error.
const std::map<std::string, std::set<std::string>>& schema() {
  static const std::map<std::string, std::set<std::string>> s = {
      {"box", {"width", "height"}},
      {"particles",
       {"count", "phi", "diameters", "fractions", "seed", "speed", "density", "file", "placement", "allow_overlap"}},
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
      {"output", {"hdf5", "png"}},
  };
  return s;
}

std::string join(const std::set<std::string>& s) {
  std::string out;
  for (const auto& k : s) out += (out.empty() ? "" : ", ") + k;
  return out;
}

struct Range {
  double lo, hi;
  bool lo_open, hi_open;
  std::string text() const {
    std::string lo_s = std::isinf(lo) ? "-inf" : fmt_num(lo);
    std::string hi_s = std::isinf(hi) ? "inf" : fmt_num(hi);
    return std::string(lo_open ? "(" : "[") + lo_s + ", " + hi_s + (hi_open ? ")" : "]");
  }
  bool contains(double x) const {
    if (lo_open ? !(x > lo) : !(x >= lo)) return false;
    if (hi_open ? !(x < hi) : !(x <= hi)) return false;
    return true;
  }
};
constexpr double kInf = std::numeric_limits<double>::infinity();
const Range kPositive{0.0, kInf, true, true};
const Range kNonNegative{0.0, kInf, false, true};

class Reader {
 public:
  explicit Reader(const toml::value& root) : root_(root) {}

  const toml::value* get(const std::string& section, const std::string& key) const {
    if (!root_.contains(section)) return nullptr;
    const auto& t = root_.at(section);
    if (!t.contains(key)) return nullptr;
    return &t.at(key);
  }

  double real(const toml::value& v, const std::string& key, const Range& r) const {
    double x;
    if (v.is_floating())
      x = v.as_floating();
    else if (v.is_integer())
      x = static_cast<double>(v.as_integer());
    else
      fail(v, key, "expected a number in " + r.text() + ", got " + type_name(v));
    if (!std::isfinite(x)) fail(v, key, "value " + fmt_num(x) + " is not finite; allowed range " + r.text());
    if (!r.contains(x)) fail(v, key, "value " + fmt_num(x) + " is out of range; allowed range " + r.text());
    return x;
  }
  bool real(const std::string& sec, const std::string& key, const Range& r, double& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    out = real(*v, sec + "." + key, r);
    return true;
  }
  bool integer(const std::string& sec, const std::string& key, std::int64_t lo, std::int64_t hi,
               std::int64_t& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    const std::string k = sec + "." + key;
    if (!v->is_integer())
      fail(*v, k,
           "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + type_name(*v));
    const auto x = v->as_integer();
    // The TOML reader saturates a literal beyond 64 bits to the extreme value: refuse it
    // rather than run with a number the file does not hold.
    if (x == std::numeric_limits<std::int64_t>::max() || x == std::numeric_limits<std::int64_t>::min())
      fail(*v, k,
           "value does not fit in a 64-bit integer (|value| < 2^63 - 1); allowed range [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "]");
    if (x < lo || x > hi)
      fail(*v, k,
           "value " + std::to_string(x) + " is out of range; allowed range [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "]");
    out = x;
    return true;
  }
  bool boolean(const std::string& sec, const std::string& key, bool& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    if (!v->is_boolean()) fail(*v, sec + "." + key, "expected true or false, got " + type_name(*v));
    out = v->as_boolean();
    return true;
  }
  bool choice(const std::string& sec, const std::string& key, const std::set<std::string>& allowed,
              std::string& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    const std::string k = sec + "." + key;
    if (!v->is_string()) fail(*v, k, "expected a string, one of: " + join(allowed));
    const std::string s = v->as_string().str;
    if (!allowed.count(s)) fail(*v, k, "'" + s + "' is not allowed; one of: " + join(allowed));
    out = s;
    return true;
  }
  bool text(const std::string& sec, const std::string& key, std::string& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    if (!v->is_string()) fail(*v, sec + "." + key, "expected a string, got " + type_name(*v));
    out = v->as_string().str;
    return true;
  }
  bool reals(const std::string& sec, const std::string& key, const Range& r, std::vector<double>& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    const std::string k = sec + "." + key;
    if (!v->is_array()) fail(*v, k, "expected an array of numbers, each in " + r.text() + ", got " + type_name(*v));
    out.clear();
    for (const auto& e : v->as_array()) out.push_back(real(e, k, r));
    if (out.empty()) fail(*v, k, "the array is empty");
    return true;
  }

  static std::string type_name(const toml::value& v) {
    std::ostringstream os;
    os << v.type();
    return os.str();
  }

 private:
  const toml::value& root_;
};

void check_keys(const toml::value& root) {
  for (const auto& [sec, val] : root.as_table()) {
    auto it = schema().find(sec);
    if (it == schema().end()) {
      std::set<std::string> secs;
      for (const auto& [k, _] : schema()) secs.insert(k);
      fail(val, sec, "unknown section; allowed sections: " + join(secs));
    }
    if (!val.is_table()) fail(val, sec, "expected a table [" + sec + "]");
    for (const auto& [key, v] : val.as_table())
      if (!it->second.count(key))
        fail(v, sec + "." + key, "unknown key; allowed keys in [" + sec + "]: " + join(it->second));
  }
}

void apply_override(toml::value& root, const std::string& ov) {
  const auto eq = ov.find('=');
  const std::string name = "--set " + ov;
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
  std::istringstream is("value = " + value + "\n");
  toml::value parsed;
  try {
    parsed = toml::parse(is, name);
  } catch (const std::exception& e) {
    throw InputError(name + ": the value is not valid TOML (strings need quotes):\n" + e.what());
  }
  if (!schema().count(sec)) {
    std::set<std::string> secs;
    for (const auto& [k, _] : schema()) secs.insert(k);
    throw InputError(name + ": key '" + sec + "': unknown section; allowed sections: " + join(secs));
  }
  if (!root.contains(sec)) root.as_table()[sec] = toml::table{};
  auto& t = root.as_table()[sec];
  if (!t.is_table()) throw InputError(name + ": '" + sec + "' is not a table");
  t.as_table()[key] = parsed.at("value");
}

double mean_disk_area(const std::vector<double>& d, const std::vector<double>& f) {
  double a = 0.0;
  for (std::size_t k = 0; k < d.size(); ++k) a += f[k] * std::numbers::pi * d[k] * d[k] / 4.0;
  return a;
}

// [protocol], [biaxial], [measure], [output]
void parse_protocol(const Reader& r, Scene& s) {
  using Kind = Scene::Kind;
  Scene::Protocol& pr = s.protocol;
  std::string sv;
  std::int64_t iv = 0;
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
  if (r.choice("protocol", "pressure", {"wall", "virial"}, sv)) pr.pressure_virial = sv == "virial";
  if (r.integer("protocol", "samples", 1, 100000, iv)) {
    pr.samples = static_cast<std::uint64_t>(iv);
    if (pr.samples > 1 && !s.file.empty())
      fail(*r.get("protocol", "samples"), "protocol.samples",
           "several samples need generated particles (particles.seed + k), not particles.file");
  }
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

  r.real("measure", "window", kNonNegative, s.measure.window);
  if (r.integer("measure", "rattler_min_contacts", 0, 100, iv)) s.measure.rattler_min_contacts = static_cast<int>(iv);

  r.text("output", "hdf5", s.out_hdf5);
  r.text("output", "png", s.out_png);
}
}  // namespace

toml::value parse_toml_text(const std::string& text, const std::string& name) {
  try {
    std::istringstream is(text);
    return toml::parse(is, name);
  } catch (const toml::syntax_error& e) {
    throw InputError(name + ": TOML syntax error:\n" + e.what());
  } catch (const std::exception& e) {
    throw InputError(name + ": " + e.what());
  }
}

Scene parse_scene(const std::string& text, const std::string& name, const std::vector<std::string>& overrides,
                  const std::string& base_dir) {
  toml::value root = parse_toml_text(text, name);
  for (const auto& ov : overrides) apply_override(root, ov);
  check_keys(root);
  const Reader r(root);

  Scene s;
  s.origin = name;
  std::int64_t iv = 0;
  std::string sv;

  // [particles]
  const bool from_file = r.text("particles", "file", s.file);
  if (from_file) {
    for (const char* k : {"count", "phi", "diameters", "fractions", "seed", "speed", "placement"})
      if (const auto* v = r.get("particles", k))
        fail(*v, std::string("particles.") + k, "not used when particles.file is given (the file has every particle)");
    if (s.file.empty()) fail(*r.get("particles", "file"), "particles.file", "empty file name");
    if (!std::filesystem::path(s.file).is_absolute())
      s.file = (std::filesystem::path(base_dir) / s.file).lexically_normal().string();
  }
  r.reals("particles", "diameters", kPositive, s.diameters);
  if (!r.reals("particles", "fractions", Range{0.0, 1.0, false, false}, s.fractions) &&
      r.get("particles", "diameters")) {
    s.fractions.assign(s.diameters.size(), 1.0 / static_cast<double>(s.diameters.size()));
  }
  if (s.fractions.size() != s.diameters.size())
    fail(*r.get("particles", "fractions"), "particles.fractions",
         "has " + std::to_string(s.fractions.size()) + " entries but particles.diameters has " +
             std::to_string(s.diameters.size()));
  {
    double sum = 0.0;
    for (double f : s.fractions) sum += f;
    if (std::fabs(sum - 1.0) > 1e-9)
      fail(*r.get("particles", "fractions"), "particles.fractions", "must sum to 1 (they sum to " + fmt_num(sum) + ")");
  }
  if (r.integer("particles", "seed", 0, std::numeric_limits<std::int64_t>::max(), iv))
    s.seed = static_cast<std::uint64_t>(iv);
  r.real("particles", "speed", kNonNegative, s.speed);
  r.real("particles", "density", kPositive, s.density);
  r.choice("particles", "placement", {"random", "lattice"}, s.placement);
  r.boolean("particles", "allow_overlap", s.allow_overlap);

  // [box], count and phi: any two of width, count and phi determine the third (the box
  // is square unless box.height is given, which needs box.width).
  const bool has_width = r.real("box", "width", kPositive, s.width);
  const bool has_height = r.real("box", "height", kPositive, s.height);
  if (has_height && !has_width)
    fail(*r.get("box", "height"), "box.height", "needs box.width (a rectangular box is given by both sides)");
  const bool has_count = r.integer("particles", "count", 0, kFirstWallId - 1, iv);
  if (has_count) s.count = static_cast<std::size_t>(iv);
  const bool has_phi = r.real("particles", "phi", Range{0.0, 1.0, true, true}, s.phi);
  if (from_file) {
    if (!has_width) throw InputError(name + ": key 'box.width': required when particles.file is given");
    if (!has_height) s.height = s.width;
  } else {
    const double a = mean_disk_area(s.diameters, s.fractions);
    if (has_width && has_count && has_phi) {
      if (!has_height) s.height = s.width;
      const double implied = static_cast<double>(s.count) * a / (s.width * s.height);
      fail(*r.get("particles", "phi"), "particles.phi",
           "box.width, particles.count and particles.phi over-determine the scene (the box and count " +
               std::to_string(s.count) + " give phi = " + fmt_num(implied) + "); give two of the three");
    }
    if (has_width && has_count) {
      if (!has_height) s.height = s.width;
      s.phi = static_cast<double>(s.count) * a / (s.width * s.height);
      if (!(s.phi < 1.0))
        fail(*r.get("box", "width"), "box.width",
             "too small for particles.count disks (phi would be " + fmt_num(s.phi) + ")");
    } else if (has_width) {
      if (!has_height) s.height = s.width;
      if (!has_phi) s.phi = 0.5;
      s.count = static_cast<std::size_t>(std::llround(s.phi * s.width * s.height / a));
    } else {
      if (!has_count) s.count = 1000;
      if (!has_phi) s.phi = 0.5;
      s.width = std::sqrt(static_cast<double>(s.count) * a / s.phi);
      if (s.count == 0) s.width = 10.0;
      s.height = s.width;
    }
  }

  // [contact]
  r.real("contact", "kn", kPositive, s.law.kn);
  r.real("contact", "kt", kNonNegative, s.law.kt);
  r.real("contact", "eta_n", kNonNegative, s.law.eta_n);
  r.real("contact", "eta_t", kNonNegative, s.law.eta_t);
  r.real("contact", "mu", kNonNegative, s.law.mu);
  if (r.choice("contact", "slip", {"literal", "truncate"}, sv))
    s.law.slip = sv == "literal" ? SlipRule::Literal : SlipRule::Truncate;
  r.boolean("contact", "normal_clamp", s.law.normal_clamp);
  if (r.choice("contact", "torque_arm", {"half_diameter", "contact_point"}, sv))
    s.law.torque_arm = sv == "half_diameter" ? TorqueArm::HalfDiameter : TorqueArm::ContactPoint;

  // [run]
  r.real("run", "dt", kPositive, s.dt);
  if (r.choice("run", "integrator", {"adams", "verlet"}, sv))
    s.integrator = sv == "adams" ? IntegratorKind::Adams : IntegratorKind::Verlet;
  if (r.integer("run", "adams_order", 1, kMaxAdamsOrder, iv)) s.adams_order = static_cast<int>(iv);
  if (r.integer("run", "steps", 0, std::numeric_limits<std::int64_t>::max(), iv))
    s.steps = static_cast<std::uint64_t>(iv);
  r.real("run", "skin", Range{0.0, 10.0, true, false}, s.skin);
  if (r.integer("run", "reorder_every", 0, 1000000, iv)) s.reorder_every = static_cast<int>(iv);
  if (r.integer("run", "output_every", 0, std::numeric_limits<std::int64_t>::max(), iv))
    s.output_every = static_cast<std::uint64_t>(iv);
  if (r.choice("run", "kernel", {"auto", "general"}, sv)) s.kernel = sv;

  parse_protocol(r, s);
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
  os << "# resolved from " << origin << "\n[box]\nwidth = " << width << "\nheight = " << height << "\n\n[particles]\n";
  if (!file.empty()) {
    os << "file = \"" << file << "\"\n";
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
