#include "driver/output/trajectory.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/base/build_info.hpp"
#include "driver/base/h5.hpp"
#include "driver/base/sealed_file.hpp"

namespace jamdem {

namespace {

constexpr int kTrajectorySchema = 1;

std::string errno_text() { return std::strerror(errno); }

// A fixed-length string attribute (H5MD asks for these on its metadata): scalar, or with
// several values a 1-D array of them.
void fixed_strings_attr(hid_t loc, const char* name, const std::vector<std::string>& values, bool scalar) {
  std::size_t width = 1;
  for (const auto& v : values) width = std::max(width, v.size() + 1);
  h5::Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "copy a string type");
  H5Tset_size(type, width);
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  const hsize_t dims[1] = {values.size()};
  h5::Handle space(scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, dims, nullptr), H5Sclose, "create a dataspace");
  h5::Handle a(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
               std::string("create attribute ") + name);
  std::vector<char> buf(width * values.size(), '\0');
  for (std::size_t k = 0; k < values.size(); ++k)
    std::memcpy(buf.data() + k * width, values[k].data(), values[k].size());
  if (H5Awrite(a, type, buf.data()) < 0) throw h5::Error(std::string("HDF5: cannot write attribute ") + name);
}

void unit_attr(hid_t loc, const char* unit) { fixed_strings_attr(loc, "unit", {unit}, true); }

// An extendable dataset whose first dimension counts frames (or contacts): rows of the
// shape `row` appended one batch at a time, in chunks of chunk_rows rows.
class Series {
 public:
  Series(hid_t loc, const std::string& name, hid_t type, std::vector<hsize_t> row, hsize_t chunk_rows)
      : ds_(create(loc, name, type, row, chunk_rows), H5Dclose, "create dataset " + name),
        type_(type),
        row_(std::move(row)),
        name_(name) {}

  void append(const void* data, hsize_t rows) {
    if (rows == 0) return;
    std::vector<hsize_t> dims{rows_ + rows};
    dims.insert(dims.end(), row_.begin(), row_.end());
    if (H5Dset_extent(ds_, dims.data()) < 0) throw h5::Error("HDF5: cannot extend " + name_);
    write(rows_, rows, data);
    rows_ += rows;
  }
  // Replaces row `at` (written before).
  void rewrite(hsize_t at, const void* data) { write(at, 1, data); }
  hsize_t rows() const { return rows_; }
  hid_t id() const { return ds_; }

 private:
  static hid_t create(hid_t loc, const std::string& name, hid_t type, const std::vector<hsize_t>& row,
                      hsize_t chunk_rows) {
    std::vector<hsize_t> dims{0}, max{H5S_UNLIMITED}, chunk{chunk_rows};
    for (hsize_t r : row) {
      dims.push_back(r);
      max.push_back(r);
      chunk.push_back(std::max<hsize_t>(r, 1));
    }
    h5::Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), max.data()), H5Sclose,
                     "create a dataspace");
    h5::Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create dataset properties");
    H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
    return h5::check(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                     "create dataset " + name);
  }
  void write(hsize_t at, hsize_t rows, const void* data) {
    std::vector<hsize_t> start{at}, count{rows};
    hsize_t items = rows;
    for (hsize_t r : row_) {
      start.push_back(0);
      count.push_back(r);
      items *= r;
    }
    if (items == 0) return;
    h5::Handle file(H5Dget_space(ds_), H5Sclose, "get the dataspace of " + name_);
    H5Sselect_hyperslab(file, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    h5::Handle mem(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose,
                   "create a dataspace");
    if (H5Dwrite(ds_, type_, mem, file, H5P_DEFAULT, data) < 0) throw h5::Error("HDF5: cannot write " + name_);
  }

  h5::Handle ds_;
  hid_t type_;
  std::vector<hsize_t> row_;
  std::string name_;
  hsize_t rows_ = 0;
};

// x and y of each disk side by side, [N][2].
std::vector<double> pairs(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> v(2 * a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    v[2 * k] = a[k];
    v[2 * k + 1] = b[k];
  }
  return v;
}

std::string xml_escaped(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

// What the XDMF sidecar describes: the frames' times, and of each frame its first row in
// /contacts and its number of disk-disk contacts (the first rows of the frame's contacts:
// contact_network lists the pairs before the walls).
struct XdmfFrames {
  std::size_t n = 0;                        // disks
  std::uint64_t contact_rows = 0;           // rows of /contacts/* and /xdmf/pairs
  std::vector<double> times;                // of each frame
  std::vector<std::uint64_t> start, pairs;  // of each frame
};

// The XDMF 2 sidecar of an H5MD trajectory (h5: the H5MD file's name as the sidecar, beside
// it, refers to it). Version 2.0, for ParaView's "XDMF Reader" (Xdmf2), which reads the
// hyperslabs that select a frame of H5MD's value[F][N][...] datasets; ParaView 5.11's Xdmf3
// readers skip hyperslabs and crash (docs/trajectories.md). Two temporal collections, which
// ParaView shows as the two blocks of one multiblock at every time step, named as they are:
// "particles", a grid a frame (N polyvertices, the points of /xdmf/vertices), and
// "contacts", a grid for each frame with disk-disk contacts (one two-point polyline a
// contact, the point rows of /xdmf/pairs) on the same points. (One spatial collection a
// frame would give the blocks names that change with the time step: ParaView makes every
// grid name unique, "particles[11]".)
std::string xdmf_text(const std::string& h5, const XdmfFrames& fr) {
  const std::string N = std::to_string(fr.n), F = std::to_string(fr.times.size()), M = std::to_string(fr.contact_rows);
  const std::string file = xml_escaped(h5) + ":";
  std::ostringstream x;
  const std::string in = "        ";  // the indent of a grid's children
  auto hdf = [&](const std::string& ind, const std::string& dims, const char* type, int precision,
                 const std::string& path) {
    x << ind << "<DataItem Dimensions=\"" << dims << "\" NumberType=\"" << type << "\" Precision=\"" << precision
      << "\" Format=\"HDF\">" << file << path << "</DataItem>\n";
  };
  // rows [at, at + count) of a dataset of M rows (cols 0) or M rows x cols, all columns
  auto rows = [&](const std::string& ind, std::uint64_t at, std::uint64_t count, int cols, const char* type,
                  int precision, const std::string& path) {
    const std::string c = std::to_string(count), w = cols > 0 ? " " + std::to_string(cols) : "";
    x << ind << "<DataItem ItemType=\"HyperSlab\" Dimensions=\"" << c << w << "\">\n";
    if (cols == 0)
      x << ind << "  <DataItem Dimensions=\"3 1\" Format=\"XML\">" << at << " 1 " << c << "</DataItem>\n";
    else
      x << ind << "  <DataItem Dimensions=\"3 2\" Format=\"XML\">" << at << " 0 1 1 " << c << w << "</DataItem>\n";
    hdf(ind + "  ", M + w, type, precision, path);
    x << ind << "</DataItem>\n";
  };
  // frame k of /particles/all/<element>/value, [F][N] (comps 0) or [F][N][comps]: component
  // comp, or all components with comp < 0
  auto frame = [&](const std::string& ind, std::size_t k, const char* element, int comps, int comp, const char* type,
                   int precision) {
    const bool all = comps > 0 && comp < 0;
    x << ind << "<DataItem ItemType=\"HyperSlab\" Dimensions=\"" << N << (all ? " " + std::to_string(comps) : "")
      << "\">\n";
    if (comps == 0)
      x << ind << "  <DataItem Dimensions=\"3 2\" Format=\"XML\">" << k << " 0 1 1 1 " << N << "</DataItem>\n";
    else
      x << ind << "  <DataItem Dimensions=\"3 3\" Format=\"XML\">" << k << " 0 " << (all ? 0 : comp) << " 1 1 1 1 " << N
        << " " << (all ? comps : 1) << "</DataItem>\n";
    hdf(ind + "  ", F + " " + N + (comps > 0 ? " " + std::to_string(comps) : ""), type, precision,
        std::string("/particles/all/") + element + "/value");
    x << ind << "</DataItem>\n";
  };
  auto attribute = [&](const char* name, const char* center) {
    x << in << "<Attribute Name=\"" << name << "\" AttributeType=\"Scalar\" Center=\"" << center << "\">\n";
  };
  auto fixed = [&](const char* name, const char* type, int precision) {
    attribute(name, "Node");
    hdf(in + "  ", N, type, precision, std::string("/particles/all/") + name);
    x << in << "</Attribute>\n";
  };
  auto point = [&](std::size_t k, const char* name, const char* element, int comps, int comp, const char* type,
                   int precision) {
    attribute(name, "Node");
    frame(in + "  ", k, element, comps, comp, type, precision);
    x << in << "</Attribute>\n";
  };
  auto cell = [&](std::size_t k, const char* name, const char* type, int precision) {
    attribute(name, "Cell");
    rows(in + "  ", fr.start[k], fr.pairs[k], 0, type, precision, std::string("/contacts/") + name);
    x << in << "</Attribute>\n";
  };
  auto geometry = [&](std::size_t k) {
    x << in << "<Geometry GeometryType=\"XY\">\n";
    frame(in + "  ", k, "position", 2, -1, "Float", 8);
    x << in << "</Geometry>\n";
  };
  const std::size_t frames = fr.times.size();
  const bool any_pairs = std::any_of(fr.pairs.begin(), fr.pairs.end(), [](std::uint64_t p) { return p > 0; });
  x << text_marker("xdmf", "trajectory") << "<Xdmf Version=\"2.0\">\n  <Domain>\n";
  auto series = [&](const char* name) {
    x << "    <Grid Name=\"" << name << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  };
  auto grid = [&](const char* name, std::size_t k) {
    x << "      <Grid Name=\"" << name << "_" << k << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << num(fr.times[k]) << "\"/>\n";
  };
  if (frames > 0) series("particles");
  for (std::size_t k = 0; k < frames; ++k) {
    grid("particles", k);
    x << in << "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << N << "\" NodesPerElement=\"1\">\n";
    hdf(in + "  ", N, "Int", 8, "/xdmf/vertices");
    x << in << "</Topology>\n";
    geometry(k);
    fixed("id", "Int", 8);
    fixed("species", "Int", 4);
    fixed("diameter", "Float", 8);
    point(k, "vx", "velocity", 2, 0, "Float", 8);
    point(k, "vy", "velocity", 2, 1, "Float", 8);
    point(k, "fx", "force", 2, 0, "Float", 8);
    point(k, "fy", "force", 2, 1, "Float", 8);
    point(k, "theta", "angle", 0, 0, "Float", 8);
    point(k, "omega", "angular_velocity", 0, 0, "Float", 8);
    point(k, "torque", "torque", 0, 0, "Float", 8);
    point(k, "rattler", "rattler", 0, 0, "UInt", 4);
    x << "      </Grid>\n";
  }
  if (frames > 0) x << "    </Grid>\n";
  if (any_pairs) series("contacts");
  for (std::size_t k = 0; k < frames; ++k) {
    if (fr.pairs[k] == 0) continue;  // no grid: ParaView's contacts block is empty at that time
    const std::string P = std::to_string(fr.pairs[k]);
    grid("contacts", k);
    x << in << "<Topology TopologyType=\"Polyline\" NumberOfElements=\"" << P << "\" NodesPerElement=\"2\">\n";
    rows(in + "  ", fr.start[k], fr.pairs[k], 2, "Int", 8, "/xdmf/pairs");
    x << in << "</Topology>\n";
    geometry(k);
    cell(k, "i", "Int", 8);
    cell(k, "j", "Int", 8);
    cell(k, "fn", "Float", 8);
    cell(k, "ft", "Float", 8);
    cell(k, "ut", "Float", 8);
    cell(k, "sliding", "UInt", 4);
    x << "      </Grid>\n";
  }
  if (any_pairs) x << "    </Grid>\n";
  x << "  </Domain>\n</Xdmf>\n";
  return x.str();
}

}  // namespace

// ---- H5MD ----

class Trajectory::H5md {
 public:
  H5md(const std::string& path, const Scene& scene) : path_(path), file_(path, ".partial") {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
    h5::Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose, "create file properties");
    H5Pset_userblock(fcpl, kSealBytes);  // the seal's header (driver/base/sealed_file.hpp)
    h5::Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "create file access properties");
    H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_V18);  // format version 2, as H5MD recommends
    f_ = H5Fcreate(file_.temp().c_str(), H5F_ACC_TRUNC, fcpl, fapl);
    if (f_ < 0) throw TrajectoryError(path + ": cannot create the trajectory file " + file_.temp());
    try {
      h5::Handle h(h5::create_group(f_, "h5md"), H5Gclose, "create group h5md");
      const int version[2] = {1, 1};
      const hsize_t two[1] = {2};
      h5::Handle vs(H5Screate_simple(1, two, nullptr), H5Sclose, "create a dataspace");
      h5::Handle va(H5Acreate2(h, "version", H5T_NATIVE_INT, vs, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                    "create attribute version");
      H5Awrite(va, H5T_NATIVE_INT, version);
      h5::Handle author(h5::create_group(h, "author"), H5Gclose, "create group author");
      const char* user = std::getenv("USER");
      fixed_strings_attr(author, "name", {user && *user ? user : "unknown"}, true);
      h5::Handle creator(h5::create_group(h, "creator"), H5Gclose, "create group creator");
      fixed_strings_attr(creator, "name", {"jamdem"}, true);
      fixed_strings_attr(creator, "version", {JAMDEM_VERSION}, true);
      h5::Handle par(h5::create_group(f_, "parameters"), H5Gclose, "create group parameters");
      h5::put_string(par, "scene", scene.resolved_toml());
      h5::put_attr(par, "engine", "jamdem " JAMDEM_VERSION);
      h5::put_attr(par, "engine_commit", engine_commit());
      h5::put_attr(par, "command_line", command_line());
      h5::put_attr(par, "units", kUnitSystem);
      h5::put_attr(par, "status", "running");
    } catch (const std::exception& e) {
      H5Fclose(f_);
      f_ = -1;
      throw TrajectoryError(path + ": " + e.what());
    }
  }
  ~H5md() {
    series_.clear();
    if (f_ >= 0) H5Fclose(f_);
  }

  void append(const Snapshot& snap, const std::vector<int>& types, const char* reason, std::uint64_t clock,
              double time) {
    try {
      if (series_.empty()) create(snap, types);
      const std::int64_t step = static_cast<std::int64_t>(clock);
      at("step").append(&step, 1);
      at("time").append(&time, 1);
      at("position").append(pairs(snap.x, snap.y).data(), 1);
      at("velocity").append(pairs(snap.vx, snap.vy).data(), 1);
      at("force").append(pairs(snap.fx, snap.fy).data(), 1);
      at("angle").append(snap.theta.data(), 1);
      at("angular_velocity").append(snap.omega.data(), 1);
      at("torque").append(snap.torque.data(), 1);
      const std::vector<std::uint32_t> rat(snap.rattler.begin(), snap.rattler.end());
      at("rattler").append(rat.data(), 1);
      const double edges[2] = {snap.box[1] - snap.box[0], snap.box[3] - snap.box[2]};
      at("edges").append(edges, 1);
      at("walls").append(snap.box.data(), 1);
      reason_ = reason;
      const char* r = reason_.c_str();
      at("reason").append(&r, 1);
      const char* hash = snap.hash.c_str();
      at("state_hash").append(&hash, 1);
      const std::int64_t own = static_cast<std::int64_t>(snap.step);
      at("state_step").append(&own, 1);
      at("state_time").append(&snap.time, 1);
      const ContactNetwork& c = snap.contacts;
      const std::uint64_t start = at("i").rows(), count = c.size();
      at("start").append(&start, 1);
      at("count").append(&count, 1);
      at("i").append(c.i.data(), count);
      at("j").append(c.j.data(), count);
      at("fn").append(c.fn.data(), count);
      at("ft").append(c.ft.data(), count);
      at("ut").append(c.ut.data(), count);
      const std::vector<std::uint32_t> sl(c.sliding.begin(), c.sliding.end());
      at("sliding").append(sl.data(), count);
      at("pairs").append(point_rows(snap).data(), count);
      xdmf_.times.push_back(time);
      xdmf_.start.push_back(start);
      xdmf_.pairs.push_back(leading_pairs(c));
    } catch (const Error& e) {
      throw TrajectoryError(path_ + ": " + e.what());
    }
  }

  // The frame before is the state of this frame too: its reason gets this one.
  void add_reason(const char* reason) {
    reason_ += std::string(",") + reason;
    const char* r = reason_.c_str();
    Series& s = at("reason");
    try {
      s.rewrite(s.rows() - 1, &r);
    } catch (const Error& e) {
      throw TrajectoryError(path_ + ": " + e.what());
    }
  }

  void close(const std::string& status) {
    try {
      h5::Handle par(H5Gopen2(f_, "parameters", H5P_DEFAULT), H5Gclose, "open group parameters");
      h5::put_attr(par, "status", status);
      h5::put_attr<std::uint64_t>(par, "frames", xdmf_.times.size());
    } catch (const Error& e) {
      throw TrajectoryError(path_ + ": " + e.what());
    }
    xdmf_.n = n_;
    xdmf_.contact_rows = series_.empty() ? 0 : at("i").rows();
    series_.clear();
    const herr_t closed = H5Fclose(f_);
    f_ = -1;
    if (closed < 0) throw TrajectoryError(path_ + ": the trajectory file could not be completed");
    try {
      seal_file(file_.temp(), "trajectory", kTrajectorySchema);
      file_.commit();
      const std::string name = std::filesystem::path(path_).filename().string();
      write_file_atomic(path_ + ".xdmf", xdmf_text(name, xdmf_));
    } catch (const std::exception& e) {
      throw TrajectoryError(path_ + ": " + e.what());
    }
  }

 private:
  Series& at(const std::string& name) { return *series_.at(name); }

  // The groups and extendable datasets, at the first frame (which says N).
  void create(const Snapshot& snap, const std::vector<int>& types) {
    n_ = snap.n();
    const hsize_t n = n_;
    const hid_t f = f_;
    auto group = [](hid_t loc, const char* name) { return h5::Handle(h5::create_group(loc, name), H5Gclose, name); };
    auto add = [&](const std::string& key, hid_t loc, const char* name, hid_t type, std::vector<hsize_t> row,
                   hsize_t chunk) { series_[key] = std::make_unique<Series>(loc, name, type, std::move(row), chunk); };
    // an element: a group holding value, and step and time linked to those of position
    auto linked = [&](hid_t g) {
      for (const char* t : {"step", "time"})
        if (H5Lcreate_hard(f, (std::string("/particles/all/position/") + t).c_str(), g, t, H5P_DEFAULT, H5P_DEFAULT) <
            0)
          throw h5::Error(std::string("HDF5: cannot link ") + t);
    };
    auto element = [&](hid_t parent, const char* name, hid_t type, std::vector<hsize_t> row, const char* unit,
                       const char* meaning) {
      h5::Handle g = group(parent, name);
      linked(g);
      add(name, g, "value", type, std::move(row), 1);
      unit_attr(at(name).id(), unit);
      h5::put_attr(at(name).id(), "description", meaning);
    };
    h5::Handle particles = group(f, "particles");
    h5::Handle all = group(particles, "all");
    {
      h5::Handle pos = group(all, "position");
      add("step", pos, "step", H5T_NATIVE_INT64, {}, 1024);
      add("time", pos, "time", H5T_NATIVE_DOUBLE, {}, 1024);
      unit_attr(at("time").id(), "sqrt(rho d^2 / k_n)");
      h5::put_attr(at("step").id(), "description",
                   "the run's step clock at the frame: every step the run took, on its main path and in forks");
      h5::put_attr(at("time").id(), "description", "the step clock times run.dt");
      add("position", pos, "value", H5T_NATIVE_DOUBLE, {n, 2}, 1);
      unit_attr(at("position").id(), "d");
      h5::put_attr(at("position").id(), "description", "centre position (x, y), the box's walls are not periodic");
    }
    {
      h5::Handle box = group(all, "box");
      h5::put_attr<std::int64_t>(box, "dimension", 2);
      fixed_strings_attr(box, "boundary", {"none", "none"}, false);
      element(box, "edges", H5T_NATIVE_DOUBLE, {2}, "d", "box width and height (xhi - xlo, yhi - ylo)");
    }
    element(all, "velocity", H5T_NATIVE_DOUBLE, {n, 2}, "d / sqrt(rho d^2 / k_n)", "velocity (vx, vy)");
    element(all, "force", H5T_NATIVE_DOUBLE, {n, 2}, "k_n d", "force (fx, fy) of the last evaluation");
    element(all, "angle", H5T_NATIVE_DOUBLE, {n}, "rad", "rotation angle theta");
    element(all, "angular_velocity", H5T_NATIVE_DOUBLE, {n}, "rad / sqrt(rho d^2 / k_n)", "angular velocity omega");
    element(all, "torque", H5T_NATIVE_DOUBLE, {n}, "k_n d^2", "torque of the last evaluation");
    element(all, "rattler", H5T_NATIVE_UINT32, {n}, "1", "1: a rattler by the measurement's rule");
    h5::put(all, "id", std::vector<std::int64_t>(snap.id.begin(), snap.id.end()));
    {
      h5::Handle id(H5Dopen2(all, "id", H5P_DEFAULT), H5Dclose, "open id");
      h5::put_attr(id, "description", "jamdem's particle id (the LAMMPS dumps number them id + 1)");
    }
    {
      const hsize_t dims[1] = {n};
      h5::Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose, "create a dataspace");
      h5::Handle sp(H5Dcreate2(all, "species", H5T_NATIVE_INT, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose,
                    "create dataset species");
      if (n > 0 && H5Dwrite(sp, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, types.data()) < 0)
        throw h5::Error("HDF5: cannot write species");
      h5::put_attr(sp, "description", "1: the largest diameter, 2: the next (the dumps' type)");
    }
    h5::put(all, "diameter", snap.diameter);
    {
      h5::Handle d(H5Dopen2(all, "diameter", H5P_DEFAULT), H5Dclose, "open diameter");
      unit_attr(d, "d");
    }
    {
      h5::Handle obs = group(f, "observables");
      element(obs, "walls", H5T_NATIVE_DOUBLE, {4}, "d", "wall positions (xlo, xhi, ylo, yhi)");
    }
    {
      h5::Handle fr = group(f, "frames");
      linked(fr);
      str_ = std::make_unique<h5::Handle>(h5::string_type());
      add("reason", fr, "reason", *str_, {}, 1024);
      add("state_hash", fr, "state_hash", *str_, {}, 1024);
      add("state_step", fr, "state_step", H5T_NATIVE_INT64, {}, 1024);
      add("state_time", fr, "state_time", H5T_NATIVE_DOUBLE, {}, 1024);
      h5::put_attr(at("reason").id(), "description",
                   "why the frame was taken: start, every, jump, measured, end (several, comma-separated, when one "
                   "state was all of them)");
      h5::put_attr(at("state_step").id(), "description",
                   "the state's own step (differs from the step clock for a fork's packing)");
    }
    {
      h5::Handle ct = group(f, "contacts");
      linked(ct);
      add("start", ct, "start", H5T_NATIVE_UINT64, {}, 1024);
      add("count", ct, "count", H5T_NATIVE_UINT64, {}, 1024);
      h5::put_attr(at("start").id(), "description",
                   "frame k's contacts are rows start[k] .. start[k] + count[k] - 1 of i, j, fn, ft, ut, sliding");
      add("i", ct, "i", H5T_NATIVE_INT64, {}, 4096);
      add("j", ct, "j", H5T_NATIVE_INT64, {}, 4096);
      add("fn", ct, "fn", H5T_NATIVE_DOUBLE, {}, 4096);
      add("ft", ct, "ft", H5T_NATIVE_DOUBLE, {}, 4096);
      add("ut", ct, "ut", H5T_NATIVE_DOUBLE, {}, 4096);
      add("sliding", ct, "sliding", H5T_NATIVE_UINT32, {}, 4096);
      h5::put_attr(at("j").id(), "description", "id of the second disk; a wall: -1 left, -2 right, -3 bottom, -4 top");
      unit_attr(at("fn").id(), "k_n d");
      unit_attr(at("ft").id(), "k_n d");
      unit_attr(at("ut").id(), "d");
    }
    {
      // the connectivity of the XDMF sidecar (ParaView's grids name their cells by point rows)
      h5::Handle xd = group(f, "xdmf");
      std::vector<std::int64_t> rows(n_);
      for (std::size_t k = 0; k < n_; ++k) rows[k] = static_cast<std::int64_t>(k);
      h5::put(xd, "vertices", rows);
      h5::Handle v(H5Dopen2(xd, "vertices", H5P_DEFAULT), H5Dclose, "open vertices");
      unit_attr(v, "1");
      h5::put_attr(v, "description",
                   "0 .. N-1: the point rows of the N disks, the connectivity of FILE.xdmf's particles grid");
      add("pairs", xd, "pairs", H5T_NATIVE_INT64, {2}, 4096);
      unit_attr(at("pairs").id(), "1");
      h5::put_attr(at("pairs").id(), "description",
                   "for each row of /contacts: the point rows of i and j in the frame's id-ordered particle arrays "
                   "(a wall's j: i's row), the connectivity of FILE.xdmf's contacts grid (columns: row_i, row_j)");
    }
    // Every other dataset's unit and description (those the calls above leave without one), so
    // that each dataset of the file says what it is, as in the run file (docs/hdf5.md).
    struct Said {
      const char* path;
      const char* unit;  // null: the call above set it
      const char* description;
    };
    static constexpr Said said[] = {
        {"parameters/scene", "1", "the resolved scene of the run, as TOML"},
        {"particles/all/id", "1", nullptr},
        {"particles/all/species", "1", nullptr},
        {"particles/all/diameter", nullptr, "disk diameter d_i"},
        {"frames/reason", "1", nullptr},
        {"frames/state_hash", "1", "state_hash of the frame's state, 16 hex digits (jamdem run prints it)"},
        {"frames/state_step", "1", nullptr},
        {"frames/state_time", "sqrt(rho d^2 / k_n)", "the state's own time (state_step times run.dt)"},
        {"contacts/step", "1", "the frame's step clock (the same dataset as /frames/step)"},
        {"contacts/start", "1", nullptr},
        {"contacts/count", "1", "number of contacts of the frame (disk pairs first, then walls)"},
        {"contacts/i", "1", "id of the first disk"},
        {"contacts/j", "1", nullptr},
        {"contacts/fn", nullptr, "F^n of equation (1), negative: repulsive (force on i is -F^n n - F^t t)"},
        {"contacts/ft", nullptr, "F^t of equation (2), the tangential force at the contact"},
        {"contacts/ut", nullptr, "u^t, the stored tangential spring stretch"},
        {"contacts/sliding", "1", "1: the contact slides (|F^t| at the Coulomb cap mu |F^n|)"},
    };
    for (const Said& x : said) {
      h5::Handle d(H5Dopen2(f, x.path, H5P_DEFAULT), H5Dclose, "open a dataset to describe it");
      if (x.unit) unit_attr(d, x.unit);
      if (x.description) h5::put_attr(d, "description", x.description);
    }
  }

  // The number of disk-disk contacts of c, which come first (contact_network: the pairs,
  // then the walls), so that the sidecar's contacts grid selects them as one range of rows.
  static std::uint64_t leading_pairs(const ContactNetwork& c) {
    std::size_t p = 0;
    while (p < c.size() && c.j[p] >= 0) ++p;
    for (std::size_t k = p; k < c.size(); ++k)
      if (c.j[k] >= 0) throw h5::Error("a disk-disk contact after a wall contact (the XDMF grid needs them first)");
    return p;
  }

  // The point rows of each contact's i and j in snap's id-ordered arrays (a wall: i's row).
  static std::vector<std::int64_t> point_rows(const Snapshot& snap) {
    const ContactNetwork& c = snap.contacts;
    auto row = [&](std::int64_t id) {
      const auto at = std::lower_bound(snap.id.begin(), snap.id.end(), static_cast<std::uint32_t>(id));
      if (at == snap.id.end() || static_cast<std::int64_t>(*at) != id)
        throw h5::Error("a contact names disk " + std::to_string(id) + ", not in the state");
      return static_cast<std::int64_t>(at - snap.id.begin());
    };
    std::vector<std::int64_t> v(2 * c.size());
    for (std::size_t k = 0; k < c.size(); ++k) {
      v[2 * k] = row(c.i[k]);
      v[2 * k + 1] = c.j[k] >= 0 ? row(c.j[k]) : v[2 * k];
    }
    return v;
  }

  std::string path_;
  AtomicFile file_;
  hid_t f_ = -1;
  std::unique_ptr<h5::Handle> str_;  // the string type of reason and state_hash
  std::map<std::string, std::unique_ptr<Series>> series_;
  std::size_t n_ = 0;
  XdmfFrames xdmf_;     // what the sidecar describes, frame by frame
  std::string reason_;  // of the last frame
};

// ---- LAMMPS dumps ----

class Trajectory::Dump {
 public:
  explicit Dump(const std::string& path) : path_(path), file_(path, ".partial") {
    f_ = std::fopen(file_.temp().c_str(), "w");
    if (!f_) throw TrajectoryError(path + ": cannot create " + file_.temp() + " (" + errno_text() + ")");
  }
  ~Dump() {
    if (f_) std::fclose(f_);
  }
  void write(const std::string& text) {
    if (std::fwrite(text.data(), 1, text.size(), f_) != text.size())
      throw TrajectoryError(path_ + ": cannot write a frame (" + errno_text() + ")");
  }
  void close() {
    const int rc = std::fclose(f_);
    f_ = nullptr;
    if (rc != 0) throw TrajectoryError(path_ + ": cannot complete the dump (" + errno_text() + ")");
    try {
      file_.commit();
    } catch (const AtomicWriteError& e) {
      throw TrajectoryError(path_ + ": " + e.what());
    }
  }

 private:
  std::string path_;
  AtomicFile file_;
  std::FILE* f_ = nullptr;
};

namespace {

// The header of a dump frame: step, count, the box (z as a 2D box in LAMMPS), the columns.
std::string dump_header(std::uint64_t step, const char* count_item, std::size_t count, const Snapshot& snap,
                        const char* columns) {
  char b[512];
  std::snprintf(b, sizeof b,
                "ITEM: TIMESTEP\n%llu\nITEM: %s\n%zu\nITEM: BOX BOUNDS ff ff ff\n%.17g %.17g\n%.17g %.17g\n%s\n%s\n",
                static_cast<unsigned long long>(step), count_item, count, snap.box[0], snap.box[1], snap.box[2],
                snap.box[3], kDumpZBounds, columns);
  return b;
}

}  // namespace

std::vector<int> diameter_types(const std::vector<double>& diameter) {
  std::vector<double> sizes(diameter);
  std::sort(sizes.begin(), sizes.end(), std::greater<>());
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  std::vector<int> t(diameter.size());
  for (std::size_t k = 0; k < diameter.size(); ++k)
    t[k] = 1 + static_cast<int>(std::find(sizes.begin(), sizes.end(), diameter[k]) - sizes.begin());
  return t;
}

std::string dump_atoms_frame(const Snapshot& snap, std::uint64_t step, const std::vector<int>& types) {
  std::string s = dump_header(step, "NUMBER OF ATOMS", snap.n(), snap, kDumpAtomsColumns);
  char b[512];
  for (std::size_t k = 0; k < snap.n(); ++k) {
    const int len =
        std::snprintf(b, sizeof b, "%llu %d %.17g %.17g 0 %.17g %.17g %.17g %.17g %.17g %.17g\n",
                      static_cast<unsigned long long>(snap.id[k]) + 1, types[k], snap.x[k], snap.y[k],
                      0.5 * snap.diameter[k], snap.vx[k], snap.vy[k], snap.omega[k], snap.fx[k], snap.fy[k]);
    s.append(b, static_cast<std::size_t>(len));
  }
  return s;
}

std::string dump_contacts_frame(const Snapshot& snap, std::uint64_t step) {
  const ContactNetwork& c = snap.contacts;
  std::size_t pairs = 0;
  for (std::size_t k = 0; k < c.size(); ++k) pairs += c.j[k] >= 0;
  std::string s = dump_header(step, "NUMBER OF ENTRIES", pairs, snap, kDumpContactsColumns);
  char b[256];
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (c.j[k] < 0) continue;  // a wall: no atom to bond to
    const int len = std::snprintf(b, sizeof b, "%lld %lld %.17g %.17g %.17g %u\n", static_cast<long long>(c.i[k]) + 1,
                                  static_cast<long long>(c.j[k]) + 1, c.fn[k], c.ft[k], c.ut[k],
                                  static_cast<unsigned>(c.sliding[k]));
    s.append(b, static_cast<std::size_t>(len));
  }
  return s;
}

bool jamdem_dump(const std::string& path, const std::string& kind) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::vector<std::string> lines;
  while (lines.size() < 9 && std::getline(in, line)) {
    if (line.size() > 200) return false;
    lines.push_back(line);
  }
  if (lines.size() < 9) return false;
  const bool atoms = kind == "dump";
  auto digits = [](const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  return lines[0] == "ITEM: TIMESTEP" && digits(lines[1]) &&
         lines[2] == (atoms ? "ITEM: NUMBER OF ATOMS" : "ITEM: NUMBER OF ENTRIES") && digits(lines[3]) &&
         lines[4] == "ITEM: BOX BOUNDS ff ff ff" && lines[7] == kDumpZBounds &&
         lines[8] == (atoms ? kDumpAtomsColumns : kDumpContactsColumns);
}

// ---- the trajectory ----

Trajectory::Trajectory(const Scene& scene)
    : every_(scene.trajectory.every),
      jumps_(scene.trajectory.jumps),
      measured_(scene.trajectory.measured),
      rattler_min_contacts_(scene.measure.rattler_min_contacts) {
  const Scene::Trajectory& t = scene.trajectory;
  if (!t.h5md.empty()) h5md_ = std::make_unique<H5md>(t.h5md, scene);
  if (!t.dump.empty()) atoms_ = std::make_unique<Dump>(t.dump);
  if (!t.dump_contacts.empty()) contacts_ = std::make_unique<Dump>(t.dump_contacts);
}

Trajectory::~Trajectory() = default;

bool Trajectory::takes(const char* reason) const {
  if (std::strcmp(reason, "jump") == 0) return jumps_;
  if (std::strcmp(reason, "measured") == 0) return measured_;
  return true;
}

void Trajectory::frame(const System& s, const char* reason, std::uint64_t clock) {
  if (!h5md_ && !atoms_ && !contacts_) return;
  frame(take_snapshot(s, rattler_min_contacts_), reason, clock, s.integ.dt);
}

void Trajectory::frame(const Snapshot& snap, const char* reason, std::uint64_t clock, double dt) {
  if (!h5md_ && !atoms_ && !contacts_) return;
  if (frames_ > 0 && clock == last_clock_ && snap.hash == last_hash_) {
    if (h5md_) h5md_->add_reason(reason);
    return;
  }
  if (frames_ == 0) types_ = diameter_types(snap.diameter);
  if (h5md_) h5md_->append(snap, types_, reason, clock, static_cast<double>(clock) * dt);
  if (atoms_) atoms_->write(dump_atoms_frame(snap, clock, types_));
  if (contacts_) contacts_->write(dump_contacts_frame(snap, clock));
  ++frames_;
  last_clock_ = clock;
  last_hash_ = snap.hash;
}

void Trajectory::start(const System& s, std::uint64_t clock) {
  if (s.nl.builds > 0 || s.p.n == 0) return frame(s, "start", clock);
  System copy = s;  // the run's own system and backend are left as they are
  make_backend("scalar", 1)->rebuild(copy);
  frame(copy, "start", clock);
}

void Trajectory::close(const std::string& status) {
  if (h5md_) h5md_->close(status);
  if (atoms_) atoms_->close();
  if (contacts_) contacts_->close();
  h5md_.reset();
  atoms_.reset();
  contacts_.reset();
}

std::vector<OutputPath> Trajectory::outputs(const Scene::Trajectory& t) {
  std::vector<OutputPath> v;
  if (!t.h5md.empty()) {
    v.push_back({t.h5md, "trajectory", "output.trajectory"});
    v.push_back({t.h5md + ".xdmf", "xdmf", "output.trajectory's XDMF sidecar"});
  }
  if (!t.dump.empty()) v.push_back({t.dump, "dump", "output.dump"});
  if (!t.dump_contacts.empty()) v.push_back({t.dump_contacts, "dump_contacts", "output.dump_contacts"});
  return v;
}

}  // namespace jamdem
