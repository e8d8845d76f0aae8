#include "driver/scene.hpp"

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

#include "kernels/contact_history.hpp"

namespace jamdem {

namespace {

using Table = toml::table;

std::string where(const toml::value& v) {
  const auto loc = v.location();
  std::ostringstream os;
  os << loc.file_name();
  if (loc.line() > 0) os << ":" << loc.line();
  return os.str();
}

std::string fmt_num(double x) {
  std::ostringstream os;
  os.precision(17);
  os << x;
  return os.str();
}

[[noreturn]] void fail(const toml::value& v, const std::string& key, const std::string& what) {
  throw InputError(where(v) + ": key '" + key + "': " + what);
}

// Allowed keys per section; anything else is an error.
const std::map<std::string, std::set<std::string>>& schema() {
  static const std::map<std::string, std::set<std::string>> s = {
      {"box", {"width"}},
      {"particles",
       {"count", "phi", "diameters", "fractions", "seed", "speed", "density", "file",
        "placement", "allow_overlap"}},
      {"contact", {"kn", "kt", "eta_n", "eta_t", "mu", "slip", "normal_clamp", "torque_arm"}},
      {"run",
       {"dt", "integrator", "adams_order", "steps", "skin", "reorder_every", "output_every"}},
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
    if (v.is_floating()) x = v.as_floating();
    else if (v.is_integer()) x = static_cast<double>(v.as_integer());
    else fail(v, key, "expected a number in " + r.text() + ", got " + type_name(v));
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
      fail(*v, k, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                      "], got " + type_name(*v));
    const auto x = v->as_integer();
    if (x < lo || x > hi)
      fail(*v, k, "value " + std::to_string(x) + " is out of range; allowed range [" +
                      std::to_string(lo) + ", " + std::to_string(hi) + "]");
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
  bool reals(const std::string& sec, const std::string& key, const Range& r,
             std::vector<double>& out) const {
    const auto* v = get(sec, key);
    if (!v) return false;
    const std::string k = sec + "." + key;
    if (!v->is_array())
      fail(*v, k, "expected an array of numbers, each in " + r.text() + ", got " + type_name(*v));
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
  if (eq == std::string::npos)
    throw InputError(name + ": expected section.key=value");
  std::string path = ov.substr(0, eq);
  const std::string value = ov.substr(eq + 1);
  path.erase(std::remove_if(path.begin(), path.end(), ::isspace), path.end());
  const auto dot = path.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == path.size() ||
      path.find('.', dot + 1) != std::string::npos)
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

}  // namespace

Scene parse_scene(const std::string& text, const std::string& name,
                  const std::vector<std::string>& overrides, const std::string& base_dir) {
  toml::value root;
  try {
    std::istringstream is(text);
    root = toml::parse(is, name);
  } catch (const toml::syntax_error& e) {
    throw InputError(name + ": TOML syntax error:\n" + e.what());
  } catch (const std::exception& e) {
    throw InputError(name + ": " + e.what());
  }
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
        fail(*v, std::string("particles.") + k,
             "not used when particles.file is given (the file has every particle)");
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
      fail(*r.get("particles", "fractions"), "particles.fractions",
           "must sum to 1 (they sum to " + fmt_num(sum) + ")");
  }
  if (r.integer("particles", "seed", 0, std::numeric_limits<std::int64_t>::max(), iv))
    s.seed = static_cast<std::uint64_t>(iv);
  r.real("particles", "speed", kNonNegative, s.speed);
  r.real("particles", "density", kPositive, s.density);
  r.choice("particles", "placement", {"random", "lattice"}, s.placement);
  r.boolean("particles", "allow_overlap", s.allow_overlap);

  // [box], count and phi: any two of the three determine the third.
  const bool has_width = r.real("box", "width", kPositive, s.width);
  const bool has_count = r.integer("particles", "count", 0, kFirstWallId - 1, iv);
  if (has_count) s.count = static_cast<std::size_t>(iv);
  const bool has_phi = r.real("particles", "phi", Range{0.0, 1.0, true, true}, s.phi);
  if (from_file) {
    if (!has_width)
      throw InputError(name + ": key 'box.width': required when particles.file is given");
  } else {
    const double a = mean_disk_area(s.diameters, s.fractions);
    if (has_width && has_count && has_phi) {
      const double implied = static_cast<double>(s.count) * a / (s.width * s.width);
      fail(*r.get("particles", "phi"), "particles.phi",
           "box.width, particles.count and particles.phi over-determine the scene (width " +
               fmt_num(s.width) + " and count " + std::to_string(s.count) + " give phi = " +
               fmt_num(implied) + "); give two of the three");
    }
    if (has_width && has_count) {
      s.phi = static_cast<double>(s.count) * a / (s.width * s.width);
      if (!(s.phi < 1.0))
        fail(*r.get("box", "width"), "box.width",
             "too small for particles.count disks (phi would be " + fmt_num(s.phi) + ")");
    } else if (has_width) {
      if (!has_phi) s.phi = 0.5;
      s.count = static_cast<std::size_t>(std::llround(s.phi * s.width * s.width / a));
    } else {
      if (!has_count) s.count = 1000;
      if (!has_phi) s.phi = 0.5;
      s.width = std::sqrt(static_cast<double>(s.count) * a / s.phi);
      if (s.count == 0) s.width = 10.0;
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
  return s;
}

Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the scene file (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto dir = std::filesystem::path(path).parent_path().string();
  return parse_scene(ss.str(), path, overrides, dir.empty() ? "." : dir);
}

Scene load_scene_or_default(const std::string& path, const std::vector<std::string>& overrides) {
  return path.empty() ? parse_scene(kDefaultScene, "<default scene>", overrides)
                      : load_scene_file(path, overrides);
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
  os << "# resolved from " << origin << "\n[box]\nwidth = " << width << "\n\n[particles]\n";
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
     << (law.slip == SlipRule::Literal ? "literal" : "truncate") << "\"\nnormal_clamp = "
     << (law.normal_clamp ? "true" : "false") << "\ntorque_arm = \""
     << (law.torque_arm == TorqueArm::HalfDiameter ? "half_diameter" : "contact_point")
     << "\"\n\n[run]\ndt = " << dt << "\nintegrator = \""
     << (integrator == IntegratorKind::Adams ? "adams" : "verlet") << "\"\nadams_order = "
     << adams_order << "\nsteps = " << steps << "\nskin = " << skin
     << "\nreorder_every = " << reorder_every << "\noutput_every = " << sample_interval() << "\n";
  return os.str();
}

}  // namespace jamdem
