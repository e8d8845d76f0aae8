#include "driver/scene/packing_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <type_traits>

#include "driver/base/errors.hpp"
#include "driver/base/h5.hpp"

namespace jamdem {

namespace {

// A 1-D dataset of the group read whole, or InputError.
template <class T>
std::vector<T> read_array(hid_t g, const std::string& name, const std::string& where) {
  if (H5Lexists(g, name.c_str(), H5P_DEFAULT) <= 0) throw InputError(where + ": no dataset '" + name + "'");
  h5::Handle ds(H5Dopen2(g, name.c_str(), H5P_DEFAULT), H5Dclose, "open dataset " + name);
  h5::Handle space(H5Dget_space(ds), H5Sclose, "read the dataspace of " + name);
  if (H5Sget_simple_extent_ndims(space) != 1) throw InputError(where + ": dataset '" + name + "' is not 1-D");
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space, &n, nullptr);
  std::vector<T> v(n);
  if (n > 0 && H5Dread(ds, h5::native<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw InputError(where + ": dataset '" + name + "' cannot be read as " +
                     (std::is_same_v<T, double> ? "float64" : "integers"));
  return v;
}

}  // namespace

bool is_packing_file(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  return ext == ".h5" || ext == ".hdf5";
}

StoredPacking read_stored_packing(const std::string& path, const std::string& group) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path + ": particles.file: no such file (a run's HDF5 file holding the packing)");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(path + ": particles.file: not an HDF5 file");
  const hid_t fid = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (fid < 0) throw InputError(path + ": particles.file: cannot be opened as HDF5");
  h5::Handle f(fid, H5Fclose, "open " + path);
  const std::string base = group.empty() || group == "/" ? std::string("/") : group;
  const std::string where = path + ":" + base;
  const std::string state = (base == "/" ? "" : base) + "/state";
  const std::string contacts = (base == "/" ? "" : base) + "/contacts";
  auto open_group = [&](const std::string& g) {
    // each component in turn: H5Lexists needs the parents to exist
    std::string at;
    std::size_t pos = 1;
    while (pos <= g.size()) {
      const std::size_t next = g.find('/', pos);
      at = g.substr(0, next);
      if (H5Lexists(f, at.c_str(), H5P_DEFAULT) <= 0)
        throw InputError(where + ": particles.packing: no group '" + at +
                         "' (a stored packing is a group with state/ and contacts/, e.g. /biaxial/packings/0; "
                         "\"\" for the file's final state)");
      if (next == std::string::npos) break;
      pos = next + 1;
    }
    return h5::Handle(H5Gopen2(f, g.c_str(), H5P_DEFAULT), H5Gclose, "open group " + g);
  };
  StoredPacking pk;
  {
    h5::Handle g = open_group(state);
    const std::string at = path + ":" + state;
    pk.id = read_array<std::uint32_t>(g, "id", at);
    pk.x = read_array<double>(g, "x", at);
    pk.y = read_array<double>(g, "y", at);
    pk.vx = read_array<double>(g, "vx", at);
    pk.vy = read_array<double>(g, "vy", at);
    pk.theta = read_array<double>(g, "theta", at);
    pk.omega = read_array<double>(g, "omega", at);
    pk.diameter = read_array<double>(g, "diameter", at);
    const auto box = read_array<double>(g, "box", at);
    if (box.size() != 4) throw InputError(at + ": dataset 'box' has " + std::to_string(box.size()) + " values, not 4");
    std::copy(box.begin(), box.end(), pk.box.begin());
    if (!(pk.box[1] > pk.box[0]) || !(pk.box[3] > pk.box[2]))
      throw InputError(at + ": dataset 'box' is not xlo < xhi, ylo < yhi");
    const std::size_t n = pk.id.size();
    for (const auto* v : {&pk.x, &pk.y, &pk.vx, &pk.vy, &pk.theta, &pk.omega, &pk.diameter}) {
      if (v->size() != n)
        throw InputError(at + ": the state's arrays differ in length (" + std::to_string(v->size()) + " against " +
                         std::to_string(n) + " ids)");
      for (double d : *v)
        if (!std::isfinite(d)) throw InputError(at + ": the state holds a value that is not finite");
    }
    for (double d : pk.diameter)
      if (!(d > 0)) throw InputError(at + ": a diameter is not > 0");
  }
  {
    h5::Handle g = open_group(contacts);
    const std::string at = path + ":" + contacts;
    pk.ci = read_array<std::int64_t>(g, "i", at);
    pk.cj = read_array<std::int64_t>(g, "j", at);
    pk.ut = read_array<double>(g, "ut", at);
    if (pk.cj.size() != pk.ci.size() || pk.ut.size() != pk.ci.size())
      throw InputError(at + ": the contacts' arrays i, j, ut differ in length");
  }
  return pk;
}

}  // namespace jamdem
