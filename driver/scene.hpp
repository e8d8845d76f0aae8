#pragma once
// A scene: the complete, validated input of a run (docs/scenes.md lists every key).
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/contact_law.hpp"
#include "kernels/integrators.hpp"

namespace jamdem {

// Bad input: the message names the file, line, key and the allowed range.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Scene {
  std::string origin = "<default scene>";  // where it was read from

  // [box]
  double width = 0.0;  // resolved: walls at 0 and width

  // [particles]
  std::string file;              // CSV to read (empty: generate)
  std::size_t count = 0;         // resolved
  double phi = 0.0;              // resolved (generated) or computed (file)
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
  int adams_order = 3;
  std::uint64_t steps = 10000;
  double skin = 0.3;
  int reorder_every = 1;
  std::uint64_t output_every = 0;  // 0: steps / 100 (at least 1)

  // The scene with every default filled in, as TOML (stored in output files).
  std::string resolved_toml() const;
  std::uint64_t sample_interval() const;
};

// Parses TOML text (name is used in messages) and applies `--set section.key=value`
// overrides. `base_dir` resolves a relative particles.file. Throws InputError.
Scene parse_scene(const std::string& text, const std::string& name,
                  const std::vector<std::string>& overrides, const std::string& base_dir = ".");
Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides);
// load_scene_file, or the embedded default scene when path is empty.
Scene load_scene_or_default(const std::string& path, const std::vector<std::string>& overrides);

// The scene `jamdem run` uses when none is given.
extern const char* const kDefaultScene;

}  // namespace jamdem
