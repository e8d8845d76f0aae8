#include "driver/scene/setup.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <cmath>
#include <fstream>
#include <numeric>
#include <sstream>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "driver/base/rng.hpp"
#include "driver/scene/memory.hpp"
#include "driver/scene/packing_file.hpp"
#include "kernels/contact_history.hpp"

namespace jamdem {

namespace {

std::string num(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(line);
  while (std::getline(is, cur, ',')) out.push_back(trim(cur));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

// Species sizes by largest remainder: deterministic, sums to n.
std::vector<std::size_t> species_counts(std::size_t n, const std::vector<double>& f) {
  std::vector<std::size_t> c(f.size());
  std::vector<std::pair<double, std::size_t>> rem;
  std::size_t total = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const double exact = f[k] * static_cast<double>(n);
    c[k] = static_cast<std::size_t>(std::floor(exact));
    total += c[k];
    rem.emplace_back(exact - std::floor(exact), k);
  }
  std::stable_sort(rem.begin(), rem.end(), [](auto a, auto b) { return a.first > b.first; });
  for (std::size_t r = 0; total < n; ++r, ++total) ++c[rem[r % rem.size()].second];
  return c;
}

// Random sequential addition without contact, largest disks first, using a cell grid.
void place_random(const Scene& sc, const std::vector<double>& d, std::vector<double>& x, std::vector<double>& y,
                  Rng& rng) {
  const std::size_t n = d.size();
  const double W = sc.width, H = sc.height;
  const double dmax = *std::max_element(d.begin(), d.end());
  const int ncx = std::max(1, static_cast<int>(std::floor(W / dmax)));
  const int ncy = std::max(1, static_cast<int>(std::floor(H / dmax)));
  const double csx = W / ncx, csy = H / ncy;
  std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(ncx) * ncy);
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return d[a] > d[b]; });
  const std::uint64_t max_attempts = 200000;
  auto cell_x = [&](double v) { return std::clamp(static_cast<int>(v / csx), 0, ncx - 1); };
  auto cell_y = [&](double v) { return std::clamp(static_cast<int>(v / csy), 0, ncy - 1); };
  // A periodic axis: centres anywhere in [0, L), the neighbour cells wrap around and the
  // overlap test takes the minimum image.
  const bool pxa = sc.periodic_x, pya = sc.periodic_y;
  auto neighbours = [](int c, int nc, bool periodic, int& lo, int& hi) {
    if (!periodic) {
      lo = std::max(0, c - 1);
      hi = std::min(nc - 1, c + 1);
    } else if (nc < 3) {
      lo = 0;
      hi = nc - 1;
    } else {
      lo = c - 1;
      hi = c + 1;
    }
  };
  auto image = [](double dx, bool periodic, double len) { return periodic ? dx - len * std::nearbyint(dx / len) : dx; };
  for (std::size_t placed = 0; placed < n; ++placed) {
    const std::uint32_t i = order[placed];
    const double r = 0.5 * d[i];
    if (2 * r > W || 2 * r > H)
      throw InputError(sc.origin + ": a disk of diameter " + num(d[i]) + " does not fit in the " + num(W) + " x " +
                       num(H) + " box");
    bool ok = false;
    for (std::uint64_t a = 0; a < max_attempts && !ok; ++a) {
      const double px = pxa ? rng.uniform(0.0, W) : rng.uniform(r, W - r);
      const double py = pya ? rng.uniform(0.0, H) : rng.uniform(r, H - r);
      const int cx = cell_x(px), cy = cell_y(py);
      ok = true;
      int gy0, gy1, gx0, gx1;
      neighbours(cy, ncy, pya, gy0, gy1);
      neighbours(cx, ncx, pxa, gx0, gx1);
      for (int gy = gy0; gy <= gy1 && ok; ++gy)
        for (int gx = gx0; gx <= gx1 && ok; ++gx)
          for (auto j : cells[static_cast<std::size_t>((gy + ncy) % ncy) * ncx + (gx + ncx) % ncx]) {
            const double dx = image(px - x[j], pxa, W), dy = image(py - y[j], pya, H), rs = r + 0.5 * d[j];
            if (dx * dx + dy * dy < rs * rs) {
              ok = false;
              break;
            }
          }
      if (ok) {
        x[i] = px;
        y[i] = py;
        cells[static_cast<std::size_t>(cy) * ncx + cx].push_back(i);
      }
    }
    if (!ok)
      throw InputError(sc.origin + ": key 'particles.phi': could not place disk " + std::to_string(placed + 1) +
                       " of " + std::to_string(n) + " without contact after " + std::to_string(max_attempts) +
                       " random tries at phi = " + num(sc.phi) +
                       " (random sequential addition jams near phi = 0.55); use a lower phi "
                       "or particles.placement = \"lattice\"");
  }
}

// Square lattice, sites shuffled; overlaps are allowed (a dense start for benchmarks).
void place_lattice(const Scene& sc, std::size_t n, std::vector<double>& x, std::vector<double>& y, Rng& rng) {
  // nx columns by ny rows, as square as the box allows (a square box: side x side).
  const double aspect = sc.width / sc.height;
  const std::size_t nx =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(n) * aspect))));
  const std::size_t ny = sc.width == sc.height ? nx : std::max<std::size_t>(1, (n + nx - 1) / nx);
  const double ax = sc.width / static_cast<double>(nx), ay = sc.height / static_cast<double>(ny);
  std::vector<std::size_t> sites(nx * ny);
  std::iota(sites.begin(), sites.end(), std::size_t{0});
  for (std::size_t k = sites.size(); k > 1; --k) std::swap(sites[k - 1], sites[rng.below(k)]);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = (static_cast<double>(sites[i] % nx) + 0.5) * ax;
    y[i] = (static_cast<double>(sites[i] / nx) + 0.5) * ay;
  }
}

void generate(const Scene& sc, System& s) {
  const std::size_t n = sc.count;
  Rng rng(sc.seed);
  // Diameters: species sizes by fraction, shuffled over ids.
  const auto counts = species_counts(n, sc.fractions);
  std::vector<double> d;
  for (std::size_t k = 0; k < counts.size(); ++k) d.insert(d.end(), counts[k], sc.diameters[k]);
  for (std::size_t k = d.size(); k > 1; --k) std::swap(d[k - 1], d[rng.below(k)]);
  std::vector<double> x(n), y(n);
  if (n > 0) {
    if (sc.placement == "lattice")
      place_lattice(sc, n, x, y, rng);
    else
      place_random(sc, d, x, y, rng);
  }
  // Velocities: random directions (rejection in the unit disk: sqrt and divide only),
  // then zero total momentum, then rescaled so that sum m v^2 = sum m speed^2.
  std::vector<double> vx(n, 0.0), vy(n, 0.0);
  if (sc.speed > 0.0 && n > 1) {
    for (std::size_t i = 0; i < n; ++i) {
      double u, v, r2;
      do {
        u = rng.uniform(-1.0, 1.0);
        v = rng.uniform(-1.0, 1.0);
        r2 = u * u + v * v;
      } while (!(r2 > 1e-12 && r2 <= 1.0));
      const double r = std::sqrt(r2);
      vx[i] = sc.speed * (u / r);
      vy[i] = sc.speed * (v / r);
    }
    double px = 0, py = 0, mt = 0, m2 = 0, mv2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double m = d[i] * d[i];
      px += m * vx[i];
      py += m * vy[i];
      mt += m;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const double m = d[i] * d[i];
      vx[i] -= px / mt;
      vy[i] -= py / mt;
      mv2 += m * (vx[i] * vx[i] + vy[i] * vy[i]);
      m2 += m * sc.speed * sc.speed;
    }
    const double scale = mv2 > 0 ? std::sqrt(m2 / mv2) : 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      vx[i] *= scale;
      vy[i] *= scale;
    }
  }
  s.p.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.p.id[i] = static_cast<std::uint32_t>(i);
    s.p.x[i] = x[i];
    s.p.y[i] = y[i];
    s.p.vx[i] = vx[i];
    s.p.vy[i] = vy[i];
    s.p.set_disk(i, d[i], sc.density);
  }
}

// A stored packing (driver/scene/packing_file.hpp): the disks as stored; the box and the
// contacts' u^t are put in by build_system (load_packing_history) once the system exists.
void load_packing(const StoredPacking& pk, const Scene& sc, System& s) {
  s.p.resize(pk.id.size());
  for (std::size_t i = 0; i < pk.id.size(); ++i) {
    s.p.id[i] = pk.id[i];
    s.p.x[i] = pk.x[i];
    s.p.y[i] = pk.y[i];
    s.p.vx[i] = pk.vx[i];
    s.p.vy[i] = pk.vy[i];
    s.p.theta[i] = pk.theta[i];
    s.p.omega[i] = pk.omega[i];
    s.p.set_disk(i, pk.diameter[i], sc.density);
  }
}

// The stored contacts' u^t: disk-disk pairs seed the history the first list build takes
// over, wall contacts go into the wall history of their disk.
void load_packing_history(const StoredPacking& pk, const std::string& where, System& s) {
  std::unordered_map<std::uint32_t, std::uint32_t> slot;
  for (std::size_t i = 0; i < s.p.n; ++i) slot[s.p.id[i]] = static_cast<std::uint32_t>(i);
  auto slot_of = [&](std::int64_t id) {
    auto it = id >= 0 ? slot.find(static_cast<std::uint32_t>(id)) : slot.end();
    if (it == slot.end())
      throw InputError(where + ": a contact names particle id " + std::to_string(id) + ", not in the state");
    return it->second;
  };
  std::vector<std::uint32_t> a, b;
  std::vector<double> ut;
  for (std::size_t k = 0; k < pk.ci.size(); ++k) {
    const std::uint32_t i = slot_of(pk.ci[k]);
    if (pk.cj[k] < 0) {
      const std::int64_t w = -1 - pk.cj[k];
      if (w >= kNumWalls) throw InputError(where + ": a contact names wall " + std::to_string(pk.cj[k]));
      if (s.variant.friction && s.wall.ut[w].size() == s.p.n) {
        s.wall.ut[w][i] = pk.ut[k];
        s.wall.active[w][i] = 1;
      }
      continue;
    }
    a.push_back(i);
    b.push_back(slot_of(pk.cj[k]));
    ut.push_back(pk.ut[k]);
  }
  seed_pair_history(s, a, b, ut);
}

void load_file(const Scene& sc, System& s) {
  const auto rows = read_particle_csv(sc.file);
  const double W = sc.width, H = sc.height;
  std::unordered_set<std::uint32_t> seen;
  for (const auto& r : rows) {
    const std::string at = sc.file + ":" + std::to_string(r.line) + ": particle id " + std::to_string(r.id);
    if (!seen.insert(r.id).second) throw InputError(at + ": duplicate id");
    const double h = 0.5 * r.diameter;
    const bool centre_in = r.x >= 0 && r.x <= W && r.y >= 0 && r.y <= H;
    // a periodic axis has no walls to overlap
    const bool disk_in =
        (sc.periodic_x || (r.x - h >= 0 && r.x + h <= W)) && (sc.periodic_y || (r.y - h >= 0 && r.y + h <= H));
    if (!centre_in || (!disk_in && !sc.allow_overlap))
      throw InputError(at + " at (" + num(r.x) + ", " + num(r.y) + ") with diameter " + num(r.diameter) +
                       " lies outside the box [0, " + num(W) + "] x [0, " + num(H) + "]" +
                       (centre_in ? " (it overlaps a wall; particles.allow_overlap = true accepts that)" : ""));
  }
  s.p.resize(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    s.p.id[i] = r.id;
    s.p.x[i] = r.x;
    s.p.y[i] = r.y;
    s.p.vx[i] = r.vx;
    s.p.vy[i] = r.vy;
    s.p.omega[i] = r.omega;
    s.p.set_disk(i, r.diameter, sc.density);
  }
  if (!sc.allow_overlap && !rows.empty()) {
    // Overlap check through the cell grid (O(n)).
    Box box{0, W, 0, H};
    CellGrid g;
    double dmax = 0;
    for (const auto& r : rows) dmax = std::max(dmax, r.diameter);
    // across a periodic axis too, at the nearest image (a box too short for that is refused
    // later, by check_periodic_box)
    box.periodic_x = sc.periodic_x && W / kPeriodicMinCutoffs >= dmax;
    box.periodic_y = sc.periodic_y && H / kPeriodicMinCutoffs >= dmax;
    g.build(s.p, box, dmax);
    std::vector<std::uint32_t> pi, pj;
    std::vector<double> psx, psy;
    if (box.periodic_any())
      enumerate_pairs(s.p, g, box, 0.0, 0, g.ncy(), pi, pj, psx, psy);
    else
      enumerate_pairs(s.p, g, 0.0, 0, g.ncy(), pi, pj);
    for (std::size_t k = 0; k < pi.size(); ++k) {
      const auto& a = rows[pi[k]];
      const auto& b = rows[pj[k]];
      throw InputError(sc.file + ":" + std::to_string(std::min(a.line, b.line)) + ": particles id " +
                       std::to_string(a.id) + " (line " + std::to_string(a.line) + ") and id " + std::to_string(b.id) +
                       " (line " + std::to_string(b.line) +
                       ") overlap; particles.allow_overlap = true accepts overlapping particles");
    }
  }
}

}  // namespace

std::vector<CsvParticle> read_particle_csv(const std::string& path) {
  std::istringstream in(read_input_file(path, "particle file", std::uintmax_t{1} << 30));
  static const std::vector<std::string> kCols = {"id", "x", "y", "vx", "vy", "omega", "diameter"};
  std::string line;
  std::size_t lineno = 0;
  std::vector<int> col_of(kCols.size(), -1);
  bool have_header = false;
  std::vector<CsvParticle> out;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto f = split(t);
    const std::string at = path + ":" + std::to_string(lineno) + ": ";
    if (!have_header) {
      for (std::size_t c = 0; c < f.size(); ++c) {
        auto it = std::find(kCols.begin(), kCols.end(), f[c]);
        if (it == kCols.end())
          throw InputError(at + "unknown column '" + f[c] + "' in the header; expected id,x,y,vx,vy,omega,diameter");
        col_of[it - kCols.begin()] = static_cast<int>(c);
      }
      for (std::size_t k = 0; k < kCols.size(); ++k)
        if (col_of[k] < 0)
          throw InputError(at + "the header lacks column '" + kCols[k] + "'; expected id,x,y,vx,vy,omega,diameter");
      have_header = true;
      continue;
    }
    if (f.size() != kCols.size())
      throw InputError(at + "expected " + std::to_string(kCols.size()) + " fields, found " + std::to_string(f.size()));
    double v[7];
    for (std::size_t k = 0; k < kCols.size(); ++k) {
      const std::string& field = f[col_of[k]];
      const char* b = field.data();
      const char* e = b + field.size();
      auto res = std::from_chars(b, e, v[k]);
      if (field.empty() || res.ec != std::errc() || res.ptr != e)
        throw InputError(at + "column '" + kCols[k] + "': '" + field + "' is not a number");
      if (!std::isfinite(v[k])) throw InputError(at + "column '" + kCols[k] + "': " + field + " is not finite");
    }
    if (v[0] < 0 || v[0] >= kFirstWallId || v[0] != std::floor(v[0]))
      throw InputError(at + "column 'id': " + f[col_of[0]] + " is not an integer in [0, " +
                       std::to_string(kFirstWallId - 1) + "]");
    if (!(v[6] > 0)) throw InputError(at + "column 'diameter': " + f[col_of[6]] + " must be > 0");
    out.push_back({static_cast<std::uint32_t>(v[0]), v[1], v[2], v[3], v[4], v[5], v[6], lineno});
  }
  if (!have_header)
    throw InputError(path + ": empty particle file (expected a header line id,x,y,vx,vy,omega,diameter)");
  return out;
}

namespace {

// A periodic axis at least kPeriodicMinCutoffs list cutoffs long (kernels/box.hpp): the
// cell grid wraps around with three cells or more, and a pair has one image within reach.
void check_periodic_box(const Scene& sc, const System& s) {
  const double cutoff = s.list_cutoff();
  const struct {
    bool periodic;
    double length;
    const char* key;
  } axes[2] = {{s.box.periodic_x, s.box.width(), "box.width"}, {s.box.periodic_y, s.box.height(), "box.height"}};
  for (const auto& a : axes)
    if (a.periodic && !(a.length / kPeriodicMinCutoffs >= cutoff))
      throw InputError(sc.origin + ": key '" + a.key + "': " + num(a.length) +
                       " is too short for a periodic axis (box.boundary): it must be at least " +
                       num(kPeriodicMinCutoffs) + " list cutoffs (largest diameter " + num(s.max_diameter) +
                       " + run.skin " + num(s.nl.skin) + "), that is " + num(kPeriodicMinCutoffs * cutoff) +
                       ", so that a pair has one periodic image within reach");
}

}  // namespace

void build_system(const Scene& sc, System& s) {
  check_memory(sc, false);  // before the first array of sc.count disks is allocated
  std::optional<StoredPacking> pk;
  if (sc.file.empty()) {
    generate(sc, s);
  } else if (is_packing_file(sc.file)) {
    pk = read_stored_packing(sc.file, sc.packing);
    load_packing(*pk, sc, s);
  } else {
    load_file(sc, s);
  }
  s.box = pk ? Box{pk->box[0], pk->box[1], pk->box[2], pk->box[3]} : Box{0.0, sc.width, 0.0, sc.height};
  s.box.periodic_x = sc.periodic_x;
  s.box.periodic_y = sc.periodic_y;
  s.law = sc.law;
  s.integ.kind = sc.integrator;
  s.integ.order = sc.adams_order;
  s.integ.dt = sc.dt;
  s.nl.skin = sc.skin;
  s.reorder_every = sc.reorder_every;
  s.step = 0;
  s.prepare();
  check_periodic_box(sc, s);
  apply_variant(s, choose_variant(s, sc.kernel == "general"));
  if (pk) load_packing_history(*pk, sc.file + ":" + (sc.packing.empty() ? "/" : sc.packing), s);
}

}  // namespace jamdem
