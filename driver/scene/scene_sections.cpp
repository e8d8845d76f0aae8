// The sections of a scene that describe the system itself: [particles], [box] (with the
// count and packing fraction it implies), [contact] and [run].
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>

#include "driver/scene/packing_file.hpp"
#include "driver/scene/scene_internal.hpp"
#include "kernels/contact_history.hpp"

namespace jamdem {

double mean_disk_area(const std::vector<double>& d, const std::vector<double>& f) {
  double a = 0.0;
  for (std::size_t k = 0; k < d.size(); ++k) a += f[k] * std::numbers::pi * d[k] * d[k] / 4.0;
  return a;
}

}  // namespace jamdem

namespace jamdem::scene_toml {

bool parse_particles(const Reader& r, Scene& s, const std::string& base_dir) {
  std::int64_t iv = 0;
  const bool from_file = r.text("particles", "file", s.file);
  if (from_file) {
    for (const char* k : {"count", "phi", "diameters", "fractions", "seed", "speed", "placement"})
      if (const auto* v = r.get("particles", k))
        fail(*v, std::string("particles.") + k, "not used when particles.file is given (the file has every particle)");
    if (s.file.empty()) fail(*r.get("particles", "file"), "particles.file", "empty file name");
    if (!std::filesystem::path(s.file).is_absolute())
      s.file = (std::filesystem::path(base_dir) / s.file).lexically_normal().string();
  }
  if (r.text("particles", "packing", s.packing) && !is_packing_file(s.file))
    fail(*r.get("particles", "packing"), "particles.packing",
         "names a stored packing of a run's HDF5 file: give particles.file = \"RUN.h5\" too");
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
  return from_file;
}

// [box], count and phi: any two of width, count and phi determine the third (the box is
// square unless box.height is given, which needs box.width). From a file, box.width is
// required and the count is the file's.
void parse_box(const Reader& r, Scene& s, bool from_file) {
  std::int64_t iv = 0;
  // box.boundary: one word for both axes, or [x, y]
  if (const auto* v = r.get("box", "boundary")) {
    const std::set<std::string> allowed{"walls", "periodic"};
    auto side = [&](const toml::value& e) {
      if (!e.is_string())
        fail(e, "box.boundary", "expected a string or an array of two strings (x, y), each one of: " + join(allowed));
      const std::string w = e.as_string().str;
      if (!allowed.count(w)) fail(e, "box.boundary", "'" + w + "' is not allowed; one of: " + join(allowed));
      return w == "periodic";
    };
    if (v->is_array()) {
      const auto& a = v->as_array();
      if (a.size() != 2)
        fail(*v, "box.boundary",
             "an array gives the boundary along x and y: two entries, not " + std::to_string(a.size()));
      s.periodic_x = side(a[0]);
      s.periodic_y = side(a[1]);
    } else {
      s.periodic_x = s.periodic_y = side(*v);
    }
  }
  const bool has_width = r.real("box", "width", kPositive, s.width);
  const bool has_height = r.real("box", "height", kPositive, s.height);
  if (has_height && !has_width)
    fail(*r.get("box", "height"), "box.height", "needs box.width (a rectangular box is given by both sides)");
  const bool has_count = r.integer("particles", "count", 0, kFirstWallId - 1, iv);
  if (has_count) s.count = static_cast<std::size_t>(iv);
  const bool has_phi = r.real("particles", "phi", Range{0.0, 1.0, true, true}, s.phi);
  if (from_file && is_packing_file(s.file)) {
    // the box and the count are the stored packing's; a box given must be that one
    const StoredPacking pk = read_stored_packing(s.file, s.packing);
    const double w = pk.box[1] - pk.box[0], h = pk.box[3] - pk.box[2];
    if ((has_width && s.width != w) || (has_height && s.height != h))
      fail(*r.get("box", has_width && s.width != w ? "width" : "height"),
           has_width && s.width != w ? "box.width" : "box.height",
           "the box of a stored packing is its own (" + fmt_num(w, 10) + " x " + fmt_num(h, 10) + "): leave [box] out");
    s.width = w;
    s.height = h;
    s.count = pk.id.size();
  } else if (from_file) {
    if (!has_width) throw InputError(s.origin + ": key 'box.width': required when particles.file is given");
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
}

void parse_contact(const Reader& r, Scene& s) {
  std::string sv;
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
}

void parse_run(const Reader& r, Scene& s) {
  std::int64_t iv = 0;
  std::string sv;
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
}

}  // namespace jamdem::scene_toml
