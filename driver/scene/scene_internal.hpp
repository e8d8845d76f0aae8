#pragma once
// What the files of a scene's parser share (scene.cpp, scene_reader.cpp, scene_sections.cpp,
// scene_protocol.cpp): the key schema, the checked reading of one key (`Reader`, with the
// file, line, key and allowed range in every error) and the parsers of the sections.
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <toml.hpp>
#include <vector>

#include "driver/scene/scene.hpp"

namespace jamdem::scene_toml {

// "file:line" of a value, for messages.
std::string where(const toml::value& v);

// x with `digits` significant digits (17: as read back exactly; 3 for derived numbers in messages).
std::string fmt_num(double x, int digits = 17);

[[noreturn]] void fail(const toml::value& v, const std::string& key, const std::string& what);

// Allowed keys per section; anything else is an error.
const std::map<std::string, std::set<std::string>>& schema();

std::string join(const std::set<std::string>& s);

// An interval of allowed values, each end open or closed.
struct Range {
  double lo, hi;
  bool lo_open, hi_open;
  std::string text() const;
  bool contains(double x) const;
};
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr Range kPositive{0.0, kInf, true, true};
inline constexpr Range kNonNegative{0.0, kInf, false, true};

// Reads the keys of a parsed scene, each checked for type and range. Every reader returns
// false and leaves `out` alone when the key is absent, so a default stays as it is.
class Reader {
 public:
  explicit Reader(const toml::value& root) : root_(root) {}

  const toml::value* get(const std::string& section, const std::string& key) const;

  double real(const toml::value& v, const std::string& key, const Range& r) const;
  bool real(const std::string& sec, const std::string& key, const Range& r, double& out) const;
  bool integer(const std::string& sec, const std::string& key, std::int64_t lo, std::int64_t hi,
               std::int64_t& out) const;
  bool boolean(const std::string& sec, const std::string& key, bool& out) const;
  bool choice(const std::string& sec, const std::string& key, const std::set<std::string>& allowed,
              std::string& out) const;
  bool text(const std::string& sec, const std::string& key, std::string& out) const;
  bool reals(const std::string& sec, const std::string& key, const Range& r, std::vector<double>& out) const;

  static std::string type_name(const toml::value& v);

 private:
  const toml::value& root_;
};

// The sections, in the order parse_scene reads them: a later section's checks may use what
// an earlier one resolved (the protocol's jump schedule needs box.width and run.dt).

// [particles]; a relative particles.file is resolved against base_dir. True when the
// particles come from particles.file.
bool parse_particles(const Reader& r, Scene& s, const std::string& base_dir);
// [box] with particles.count and particles.phi, any two of which determine the third.
void parse_box(const Reader& r, Scene& s, bool from_file);
void parse_contact(const Reader& r, Scene& s);  // [contact]
void parse_run(const Reader& r, Scene& s);      // [run]
// [protocol], [biaxial], [measure], [output]
void parse_protocol(const Reader& r, Scene& s);

}  // namespace jamdem::scene_toml
