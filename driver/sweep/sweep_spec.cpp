// The sweep file (docs/sweep.md, "The sweep file"): [sweep], [set] and [grid] read into a
// SweepSpec, every key checked against the scene's, each grid point's overrides, and the
// definition that identifies a sweep in its result file.
#include <toml.hpp>

#include <charconv>
#include <set>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "driver/base/toml_text.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem {

namespace fs = std::filesystem;
using namespace sweep_detail;

namespace {

std::string where(const toml::value& v) {
  const auto loc = v.location();
  std::string s = loc.file_name();
  if (loc.line() > 0) s += ":" + std::to_string(loc.line());
  return s;
}

[[noreturn]] void fail(const toml::value& v, const std::string& key, const std::string& what) {
  throw InputError(where(v) + ": key '" + key + "': " + what);
}

std::string type_name(const toml::value& v) {
  std::ostringstream os;
  os << v.type();
  return os.str();
}

std::string real_literal(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, x);  // shortest form that reads back exactly
  std::string s(b, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string string_literal(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += b;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A TOML value as the literal --set takes (arrays without spaces, so that a task's
// overrides can be listed space-separated).
std::string literal(const toml::value& v, const std::string& key) {
  if (v.is_boolean()) return v.as_boolean() ? "true" : "false";
  if (v.is_integer()) return std::to_string(v.as_integer());
  if (v.is_floating()) return real_literal(v.as_floating());
  if (v.is_string()) return string_literal(v.as_string().str);
  if (v.is_array()) {
    std::string s = "[";
    bool first = true;
    for (const auto& e : v.as_array()) {
      s += (first ? "" : ",") + literal(e, key);
      first = false;
    }
    return s + "]";
  }
  fail(v, key, "a value here must be a number, boolean, string or array, not a " + type_name(v));
}

struct Located {
  std::string key;
  const toml::value* value;
};

// The entries of [set] or [grid] as dotted keys, in file order: "contact.mu" = ... and
// contact.mu = ... (a nested table) alike.
std::vector<Located> dotted_entries(const toml::value& table, const std::string& section) {
  std::vector<Located> out;
  for (const auto& [k, v] : table.as_table()) {
    if (v.is_table()) {
      for (const auto& [k2, v2] : v.as_table()) {
        if (v2.is_table())
          fail(v2, section + "." + k + "." + k2, "too deep: keys here are section.key (e.g. contact.mu)");
        out.push_back({k + "." + k2, &v2});
      }
    } else {
      const auto dot = k.find('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == k.size() || k.find('.', dot + 1) != std::string::npos)
        fail(v, section + "." + k, "expected a scene key section.key, e.g. \"contact.mu\" (docs/scenes.md)");
      out.push_back({k, &v});
    }
  }
  std::sort(out.begin(), out.end(), [](const Located& a, const Located& b) {
    const auto la = a.value->location(), lb = b.value->location();
    if (la.line() != lb.line()) return la.line() < lb.line();
    return la.column() < lb.column();
  });
  return out;
}

void check_scene_key(const Located& e, const std::string& section) {
  const std::string sec = e.key.substr(0, e.key.find('.'));
  if (sec == "output")
    fail(*e.value, section + "." + e.key, "a sweep writes its own result file (--out); [output] keys are not used");
  if (e.key == "protocol.samples")
    fail(*e.value, section + "." + e.key, "each task is one sample: give the number of samples as sweep.samples");
}

// [sweep]: the base scene and the samples per grid point.
void read_sweep_section(const toml::value& t, SweepSpec& sp) {
  for (const auto& [k, v] : t.as_table()) {
    if (k == "scene") {
      if (!v.is_string()) fail(v, "sweep.scene", "expected a string: a scene file, or \"default\"");
      sp.scene = v.as_string().str;
      if (sp.scene.empty()) fail(v, "sweep.scene", "empty file name (\"default\" is the embedded default scene)");
    } else if (k == "samples") {
      if (!v.is_integer() || v.as_integer() < 1 || v.as_integer() > 1000000)
        fail(v, "sweep.samples", "expected an integer in [1, 1000000]");
      sp.samples = static_cast<std::uint64_t>(v.as_integer());
    } else {
      fail(v, "sweep." + k, "unknown key; allowed keys in [sweep]: samples, scene");
    }
  }
}

// The values of one grid axis, as literals and typed (all integers, all numbers, ...).
void type_axis(const toml::array& arr, const std::string& k, GridAxis& ax) {
  bool all_int = true, all_num = true, all_bool = true, all_str = true;
  for (const auto& v : arr) {
    ax.literals.push_back(literal(v, k));
    all_int = all_int && v.is_integer();
    all_num = all_num && (v.is_integer() || v.is_floating());
    all_bool = all_bool && v.is_boolean();
    all_str = all_str && v.is_string();
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < ax.literals.size(); ++i)
    if (!seen.insert(ax.literals[i]).second) fail(arr[i], k, "value " + ax.literals[i] + " is given twice");
  if (all_int) {
    ax.type = GridAxis::Type::Integer;
    for (const auto& v : arr) ax.integers.push_back(v.as_integer());
  } else if (all_num) {
    ax.type = GridAxis::Type::Real;
    for (const auto& v : arr)
      ax.reals.push_back(v.is_integer() ? static_cast<double>(v.as_integer()) : v.as_floating());
  } else if (all_bool) {
    ax.type = GridAxis::Type::Boolean;
    for (const auto& v : arr) ax.integers.push_back(v.as_boolean() ? 1 : 0);
  } else if (all_str) {
    ax.type = GridAxis::Type::String;
    for (const auto& v : arr) ax.strings.push_back(v.as_string().str);
  } else {
    ax.type = GridAxis::Type::Other;
    ax.strings = ax.literals;
  }
}

// [set] and [grid]: fixed scene keys and the axes of the grid (a key is one or the other).
void read_set_and_grid(const toml::value& root, SweepSpec& sp) {
  std::set<std::string> set_keys;
  if (root.contains("set"))
    for (const auto& e : dotted_entries(root.at("set"), "set")) {
      check_scene_key(e, "set");
      sp.set.emplace_back(e.key, literal(*e.value, "set." + e.key));
      sp.set_lines.push_back(e.value->location().line());
      set_keys.insert(e.key);
    }
  if (!root.contains("grid")) return;
  for (const auto& e : dotted_entries(root.at("grid"), "grid")) {
    const std::string k = "grid." + e.key;
    check_scene_key(e, "grid");
    if (set_keys.count(e.key)) fail(*e.value, k, "also given under [set]: a key is either fixed or on the grid");
    if (!e.value->is_array())
      fail(*e.value, k, "expected an array of the values of the axis, got " + type_name(*e.value));
    const auto& arr = e.value->as_array();
    if (arr.empty()) fail(*e.value, k, "the axis is empty");
    GridAxis ax;
    ax.key = e.key;
    ax.line = e.value->location().line();
    type_axis(arr, k, ax);
    sp.axes.push_back(std::move(ax));
  }
}

// The base scene's text: given (tests), the embedded default, or the file, whose path is
// relative to the sweep file.
void read_base_scene(const toml::value& root, const std::string& base_dir, const std::string* scene_text,
                     SweepSpec& sp) {
  if (scene_text) {
    sp.scene_text = *scene_text;
    sp.scene_name = sp.scene == "default" ? "<default scene>" : sp.scene;
    sp.scene_dir = ".";
    return;
  }
  if (sp.scene == "default") {
    sp.scene_text = kDefaultScene;
    sp.scene_name = "<default scene>";
    sp.scene_dir = fs::absolute(".").lexically_normal().string();
    return;
  }
  fs::path p(sp.scene);
  if (p.is_relative()) p = fs::path(base_dir) / p;
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    const std::string why = std::strerror(errno);
    fail(root.at("sweep").at("scene"), "sweep.scene",
         "cannot read the scene file " + p.string() + " (" + why + "); the path is relative to the sweep file");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  sp.scene_text = ss.str();
  sp.scene_name = p.lexically_normal().string();
  sp.scene_dir = fs::absolute(p).parent_path().lexically_normal().string();
}

SweepSpec parse_sweep_impl(const std::string& text, const std::string& name, const std::string& base_dir,
                           const std::string* scene_text) {
  const toml::value root = parse_toml_text(text, name);
  SweepSpec sp;
  sp.origin = name;
  const std::set<std::string> sections = {"sweep", "set", "grid"};
  for (const auto& [k, v] : root.as_table()) {
    if (!sections.count(k)) fail(v, k, "unknown section; allowed sections: grid, set, sweep");
    if (!v.is_table()) fail(v, k, "expected a table [" + k + "]");
  }
  sp.scene = "default";
  if (root.contains("sweep")) read_sweep_section(root.at("sweep"), sp);
  read_set_and_grid(root, sp);
  read_base_scene(root, base_dir, scene_text, sp);
  return sp;
}

}  // namespace

SweepSpec parse_sweep(const std::string& text, const std::string& name, const std::string& base_dir) {
  return parse_sweep_impl(text, name, base_dir, nullptr);
}

namespace sweep_detail {
SweepSpec parse_sweep_with_scene(const std::string& text, const std::string& name, const std::string& scene_text) {
  return parse_sweep_impl(text, name, ".", &scene_text);
}
}  // namespace sweep_detail

SweepSpec load_sweep_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the sweep file (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto dir = fs::path(path).parent_path().string();
  return parse_sweep(ss.str(), path, dir.empty() ? "." : dir);
}

std::size_t SweepSpec::points() const {
  std::size_t n = 1;
  for (const auto& a : axes) n *= a.literals.size();
  return n;
}

std::vector<std::size_t> SweepSpec::levels(std::size_t point) const {
  std::vector<std::size_t> lv(axes.size());
  for (std::size_t a = axes.size(); a-- > 0;) {
    lv[a] = point % axes[a].literals.size();
    point /= axes[a].literals.size();
  }
  return lv;
}

std::vector<std::string> SweepSpec::overrides(std::size_t point) const {
  std::vector<std::string> ov;
  for (const auto& [k, v] : set) ov.push_back(k + "=" + v);
  const auto lv = levels(point);
  for (std::size_t a = 0; a < axes.size(); ++a) ov.push_back(axes[a].key + "=" + axes[a].literals[lv[a]]);
  return ov;
}

std::string SweepSpec::definition() const {
  std::ostringstream os;
  os << "[sweep]\nscene = " << string_literal(scene) << "\nsamples = " << samples << "\n";
  os << "\n[set]\n";
  for (const auto& [k, v] : set) os << string_literal(k) << " = " << v << "\n";
  os << "\n[grid]\n";
  for (const auto& a : axes) {
    os << string_literal(a.key) << " = [";
    for (std::size_t i = 0; i < a.literals.size(); ++i) os << (i ? ", " : "") << a.literals[i];
    os << "]\n";
  }
  return os.str();
}

}  // namespace jamdem
