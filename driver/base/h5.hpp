#pragma once
// The small HDF5 vocabulary the driver's files share (run output, aborted output, sweep
// results, checkpoints): a closing handle, native types, the UTF-8 string type, 1-D
// datasets, scalar attributes, and the directory sync that makes a rename durable.
#include "driver/base/errors.hpp"
#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace jamdem::h5 {

struct Error : jamdem::Error {
  explicit Error(const std::string& what) : jamdem::Error(what, Exit::Failed) {}
};

// id, or Error("HDF5: cannot <what>") when it is negative.
inline hid_t check(hid_t id, const std::string& what) {
  if (id < 0) throw Error("HDF5: cannot " + what);
  return id;
}

// A new group name in loc (its handle; the caller closes it with H5Gclose).
inline hid_t create_group(hid_t loc, const char* name) {
  return check(H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "create a group");
}

// An HDF5 handle closed on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t), const std::string& what) : id_(check(id, what)), close_(close) {}
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  operator hid_t() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

template <class T>
hid_t native();
template <>
inline hid_t native<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
inline hid_t native<std::int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
inline hid_t native<std::uint64_t>() {
  return H5T_NATIVE_UINT64;
}
template <>
inline hid_t native<std::uint32_t>() {
  return H5T_NATIVE_UINT32;
}

// Variable-length UTF-8 strings (what h5py reads as str).
inline Handle string_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose, "copy a string type");
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

// A 1-D dataset of v (dcpl: dataset creation properties).
template <class T>
void put(hid_t loc, const std::string& name, const std::vector<T>& v, hid_t dcpl = H5P_DEFAULT) {
  const hsize_t dims[1] = {v.size()};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose, "create a dataspace");
  Handle ds(H5Dcreate2(loc, name.c_str(), native<T>(), space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose,
            "create dataset " + name);
  if (!v.empty() && H5Dwrite(ds, native<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw Error("HDF5: cannot write " + name);
}

// A 1-D string dataset, or with scalar a scalar one holding v[0].
inline void put_strings(hid_t loc, const std::string& name, const std::vector<std::string>& v, bool scalar = false,
                        hid_t dcpl = H5P_DEFAULT) {
  const hsize_t dims[1] = {v.size()};
  Handle space(scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, dims, nullptr), H5Sclose, "create a dataspace");
  Handle type = string_type();
  Handle ds(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose,
            "create dataset " + name);
  std::vector<const char*> p;
  for (const auto& s : v) p.push_back(s.c_str());
  if (!p.empty() && H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0)
    throw Error("HDF5: cannot write " + name);
}

inline void put_string(hid_t loc, const std::string& name, const std::string& value, hid_t dcpl = H5P_DEFAULT) {
  put_strings(loc, name, {value}, true, dcpl);
}

// A scalar string attribute; an attribute of that name already there is replaced.
inline void put_attr(hid_t loc, const char* name, const std::string& value) {
  if (H5Aexists(loc, name) > 0) H5Adelete(loc, name);
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "create a dataspace");
  Handle a(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           std::string("create attribute ") + name);
  const char* p = value.c_str();
  if (H5Awrite(a, type, &p) < 0) throw Error(std::string("HDF5: cannot write attribute ") + name);
}

inline void put_attr(hid_t loc, const char* name, const char* value) { put_attr(loc, name, std::string(value)); }

// A scalar numeric attribute.
template <class T>
void put_attr(hid_t loc, const char* name, T value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "create a dataspace");
  Handle a(H5Acreate2(loc, name, native<T>(), space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           std::string("create attribute ") + name);
  if (H5Awrite(a, native<T>(), &value) < 0) throw Error(std::string("HDF5: cannot write attribute ") + name);
}

}  // namespace jamdem::h5
