#pragma once
// Reading the HDF5 files the binary writes, for tests: groups, datasets as vectors, string
// attributes and datasets. A missing object is a test failure (ADD_FAILURE), not a crash.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace jamdem::test {

class H5File {
 public:
  explicit H5File(const std::string& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  }
  ~H5File() {
    if (id_ >= 0) H5Fclose(id_);
  }
  bool ok() const { return id_ >= 0; }
  hid_t id() const { return id_; }

  bool is_group(const char* name) const {
    if (H5Lexists(id_, name, H5P_DEFAULT) <= 0) return false;
    const hid_t g = H5Gopen2(id_, name, H5P_DEFAULT);
    if (g < 0) return false;
    H5Gclose(g);
    return true;
  }
  bool is_dataset(const char* name) const {
    if (H5Lexists(id_, name, H5P_DEFAULT) <= 0) return false;
    const hid_t d = H5Dopen2(id_, name, H5P_DEFAULT);
    if (d < 0) return false;
    H5Dclose(d);
    return true;
  }
  template <class T>
  std::vector<T> read(const char* name, hid_t memtype) const {
    std::vector<T> v;
    const hid_t d = H5Dopen2(id_, name, H5P_DEFAULT);
    if (d < 0) {
      ADD_FAILURE() << "no dataset " << name;
      return v;
    }
    const hid_t space = H5Dget_space(d);
    v.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
    if (!v.empty() && H5Dread(d, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      ADD_FAILURE() << "cannot read " << name;
    H5Sclose(space);
    H5Dclose(d);
    return v;
  }
  std::vector<double> doubles(const char* name) const { return read<double>(name, H5T_NATIVE_DOUBLE); }
  std::vector<std::uint32_t> uints(const char* name) const { return read<std::uint32_t>(name, H5T_NATIVE_UINT32); }
  std::vector<std::int64_t> ints(const char* name) const { return read<std::int64_t>(name, H5T_NATIVE_INT64); }

  // A variable-length string attribute `attr` of object `obj` ("/" for the file).
  std::string string_attr(const char* obj, const char* attr) const {
    const hid_t a = H5Aopen_by_name(id_, obj, attr, H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) {
      ADD_FAILURE() << "no attribute " << obj << "@" << attr;
      return "";
    }
    std::string out = read_vlen(a, true);
    H5Aclose(a);
    return out;
  }
  std::string string_dataset(const char* name) const {
    const hid_t d = H5Dopen2(id_, name, H5P_DEFAULT);
    if (d < 0) {
      ADD_FAILURE() << "no dataset " << name;
      return "";
    }
    std::string out = read_vlen(d, false);
    H5Dclose(d);
    return out;
  }

 private:
  static std::string read_vlen(hid_t obj, bool attribute) {
    const hid_t ftype = attribute ? H5Aget_type(obj) : H5Dget_type(obj);
    const bool vlen = H5Tget_class(ftype) == H5T_STRING && H5Tis_variable_str(ftype) > 0;
    const H5T_cset_t cset = H5Tget_cset(ftype);  // HDF5 does not convert between character sets
    H5Tclose(ftype);
    if (!vlen) {
      ADD_FAILURE() << "not a variable-length string";
      return "";
    }
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, cset);
    char* p = nullptr;
    const herr_t e = attribute ? H5Aread(obj, mem, &p) : H5Dread(obj, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
    std::string out = (e >= 0 && p) ? p : "";
    if (p) H5free_memory(p);
    H5Tclose(mem);
    return out;
  }
  hid_t id_ = -1;
};

}  // namespace jamdem::test
