// The checked reading of one scene key: its type, its range and a message with the file,
// line, key and allowed range when it is wrong (docs/scenes.md promises all four).
#include <cmath>
#include <limits>
#include <sstream>

#include "driver/scene/scene_internal.hpp"

namespace jamdem::scene_toml {

std::string where(const toml::value& v) {
  const auto loc = v.location();
  std::ostringstream os;
  os << loc.file_name();
  if (loc.line() > 0) os << ":" << loc.line();
  return os.str();
}

std::string fmt_num(double x, int digits) {
  std::ostringstream os;
  os.precision(digits);
  os << x;
  return os.str();
}

[[noreturn]] void fail(const toml::value& v, const std::string& key, const std::string& what) {
  throw InputError(where(v) + ": key '" + key + "': " + what);
}

std::string join(const std::set<std::string>& s) {
  std::string out;
  for (const auto& k : s) out += (out.empty() ? "" : ", ") + k;
  return out;
}

std::string Range::text() const {
  std::string lo_s = std::isinf(lo) ? "-inf" : fmt_num(lo);
  std::string hi_s = std::isinf(hi) ? "inf" : fmt_num(hi);
  return std::string(lo_open ? "(" : "[") + lo_s + ", " + hi_s + (hi_open ? ")" : "]");
}

bool Range::contains(double x) const {
  if (lo_open ? !(x > lo) : !(x >= lo)) return false;
  if (hi_open ? !(x < hi) : !(x <= hi)) return false;
  return true;
}

const toml::value* Reader::get(const std::string& section, const std::string& key) const {
  if (!root_.contains(section)) return nullptr;
  const auto& t = root_.at(section);
  if (!t.contains(key)) return nullptr;
  return &t.at(key);
}

double Reader::real(const toml::value& v, const std::string& key, const Range& r) const {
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

bool Reader::real(const std::string& sec, const std::string& key, const Range& r, double& out) const {
  const auto* v = get(sec, key);
  if (!v) return false;
  out = real(*v, sec + "." + key, r);
  return true;
}

bool Reader::integer(const std::string& sec, const std::string& key, std::int64_t lo, std::int64_t hi,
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

bool Reader::boolean(const std::string& sec, const std::string& key, bool& out) const {
  const auto* v = get(sec, key);
  if (!v) return false;
  if (!v->is_boolean()) fail(*v, sec + "." + key, "expected true or false, got " + type_name(*v));
  out = v->as_boolean();
  return true;
}

bool Reader::choice(const std::string& sec, const std::string& key, const std::set<std::string>& allowed,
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

bool Reader::text(const std::string& sec, const std::string& key, std::string& out) const {
  const auto* v = get(sec, key);
  if (!v) return false;
  if (!v->is_string()) fail(*v, sec + "." + key, "expected a string, got " + type_name(*v));
  out = v->as_string().str;
  return true;
}

bool Reader::reals(const std::string& sec, const std::string& key, const Range& r, std::vector<double>& out) const {
  const auto* v = get(sec, key);
  if (!v) return false;
  const std::string k = sec + "." + key;
  if (!v->is_array()) fail(*v, k, "expected an array of numbers, each in " + r.text() + ", got " + type_name(*v));
  out.clear();
  for (const auto& e : v->as_array()) out.push_back(real(e, k, r));
  if (out.empty()) fail(*v, k, "the array is empty");
  return true;
}

std::string Reader::type_name(const toml::value& v) {
  std::ostringstream os;
  os << v.type();
  return os.str();
}

}  // namespace jamdem::scene_toml
