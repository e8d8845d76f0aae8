#include "driver/output/quantities.hpp"

#include <cmath>

namespace jamdem {

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", x);
  return b;
}

void describe_dataset(hid_t loc, const std::string& name, const char* unit, const char* meaning,
                      const std::vector<std::string>& columns) {
  h5::Handle ds(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose, "open dataset " + name);
  h5::put_attr(ds, "unit", unit);
  h5::put_attr(ds, "description", meaning);
  if (columns.empty()) return;
  const hsize_t dims[1] = {columns.size()};
  h5::Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose, "create a dataspace");
  h5::Handle type = h5::string_type();
  h5::Handle a(H5Acreate2(ds, "columns", type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
               "create attribute columns of " + name);
  std::vector<const char*> p;
  for (const auto& c : columns) p.push_back(c.c_str());
  if (H5Awrite(a, type, p.data()) < 0) throw h5::Error("HDF5: cannot write attribute columns of " + name);
}

void put_matrix(hid_t loc, const std::string& name, std::size_t rows, std::size_t cols, const std::vector<double>& v,
                hid_t dcpl) {
  const hsize_t dims[2] = {rows, cols};
  h5::Handle space(H5Screate_simple(2, dims, nullptr), H5Sclose, "create a dataspace");
  h5::Handle ds(H5Dcreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose,
                "create dataset " + name);
  if (!v.empty() && H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw h5::Error("HDF5: cannot write " + name);
}

}  // namespace jamdem
