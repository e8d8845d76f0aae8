// Checkpoint files: a Bag written as one HDF5 file with a checksum over its contents,
// atomically (FILE.tmp, fsync, rename; the one before kept as FILE.prev), and read back
// with its format, schema version and checksum verified; a refused file falls back to
// FILE.prev.
#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "driver/base/atomic_file.hpp"
#include "driver/base/h5.hpp"
#include "driver/base/h5_image.hpp"
#include "driver/base/sealed_file.hpp"
#include "driver/base/build_info.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/output/hdf5_out.hpp"

namespace jamdem {

namespace {
constexpr const char* kSealKind = "checkpoint";
}  // namespace

namespace {

// HDF5 prints its error stack on stderr by default; here every failure becomes a message.
struct QuietHdf5 {
  H5E_auto2_t fn = nullptr;
  void* data = nullptr;
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &fn, &data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, fn, data); }
};

hid_t native(Bag::Type t) {
  switch (t) {
    case Bag::Type::F64:
      return H5T_NATIVE_DOUBLE;
    case Bag::Type::U64:
      return H5T_NATIVE_UINT64;
    case Bag::Type::U32:
      return H5T_NATIVE_UINT32;
    default:
      return H5T_NATIVE_UINT8;
  }
}
std::size_t width(Bag::Type t) {
  switch (t) {
    case Bag::Type::F64:
    case Bag::Type::U64:
      return 8;
    case Bag::Type::U32:
      return 4;
    default:
      return 1;
  }
}

hid_t string_type() {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  return type;
}

std::string errno_text(int e) { return e ? std::string(": ") + std::strerror(e) : std::string(); }

struct WriteFailure {
  std::string what;
  int err;
};

void put_attr(hid_t loc, const char* name, hid_t type, const void* v) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t at = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const bool ok = at >= 0 && H5Awrite(at, type, v) >= 0;
  const int e = errno;
  if (at >= 0) H5Aclose(at);
  H5Sclose(space);
  if (!ok) throw WriteFailure{std::string("attribute ") + name, e};
}
void put_string_attr(hid_t loc, const char* name, const std::string& v) {
  const hid_t type = string_type();
  const char* p = v.c_str();
  try {
    put_attr(loc, name, type, &p);
  } catch (...) {
    H5Tclose(type);
    throw;
  }
  H5Tclose(type);
}

void write_entries(hid_t f, const Bag& bag) {
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  for (const auto& [path, e] : bag.entries) {
    hid_t space, type, ds;
    bool ok;
    errno = 0;
    if (e.type == Bag::Type::Text) {
      type = string_type();
      space = H5Screate(H5S_SCALAR);
      ds = H5Dcreate2(f, path.c_str(), type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
      std::string s(e.bytes.begin(), e.bytes.end());
      const char* p = s.c_str();
      ok = ds >= 0 && H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p) >= 0;
    } else {
      type = H5Tcopy(native(e.type));
      const hsize_t dims[1] = {e.bytes.size() / width(e.type)};
      space = H5Screate_simple(1, dims, nullptr);
      ds = H5Dcreate2(f, path.c_str(), type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
      ok = ds >= 0 && (e.bytes.empty() || H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, e.bytes.data()) >= 0);
    }
    const int err = errno;
    if (ds >= 0) H5Dclose(ds);
    H5Sclose(space);
    H5Tclose(type);
    if (!ok) {
      H5Pclose(lcpl);
      throw WriteFailure{"dataset " + path, err};
    }
  }
  H5Pclose(lcpl);
}

// The file is built in memory (h5_image) and sealed (its header names the kind, the
// length and the checksum of the bytes, so a reader verifies them before libhdf5 parses any).
std::vector<unsigned char> checkpoint_image(const Bag& bag, std::uint64_t step) {
  const std::uint64_t sum = bag.checksum();
  const std::int64_t schema = kCheckpointSchema;
  std::vector<unsigned char> image = h5_image(
      [&](hid_t f) {
        put_string_attr(f, "format", kCheckpointFormat);
        put_attr(f, "schema_version", H5T_NATIVE_INT64, &schema);
        put_string_attr(f, "engine", "jamdem " JAMDEM_VERSION);
        put_string_attr(f, "engine_commit", engine_commit());
        put_attr(f, "step", H5T_NATIVE_UINT64, &step);
        write_entries(f, bag);
        put_attr(f, "checksum", H5T_NATIVE_UINT64, &sum);  // last: a file without it is refused
      },
      "the checkpoint");
  seal_image(image, kSealKind, schema);
  return image;
}

}  // namespace

std::string previous_checkpoint(const std::string& path) { return path + ".prev"; }

void remove_checkpoint(const std::string& path) {
  const std::string prev = previous_checkpoint(path);
  std::error_code ec;
  for (const std::string& p : {path, prev, path + ".tmp", prev + ".tmp"}) std::filesystem::remove(p, ec);
}

void write_checkpoint_file(const std::string& path, const Bag& bag, std::uint64_t step) {
  namespace fs = std::filesystem;
  QuietHdf5 quiet;
  AtomicFile out(path, ".tmp");
  std::error_code ec;
  const std::string kept =
      fs::exists(path) ? "the last checkpoint " + path + " is intact" : std::string("no earlier checkpoint at ") + path;
  try {
    const std::vector<unsigned char> image = checkpoint_image(bag, step);
    out.write(std::string_view(reinterpret_cast<const char*>(image.data()), image.size()));
  } catch (const WriteFailure& w) {
    throw CheckpointWriteError("checkpoint not written: cannot " + w.what + errno_text(w.err) + "; " + kept);
  } catch (const AtomicWriteError& e) {
    throw CheckpointWriteError(std::string("checkpoint not written: ") + e.what() + "; " + kept);
  } catch (const std::runtime_error& e) {  // the image could not be built
    throw CheckpointWriteError(std::string("checkpoint not written: ") + e.what() + "; " + kept);
  }
  // The whole new file is on disk: the current one becomes .prev, the new one takes its
  // name. .prev is made as a hard link to the current file and renamed over the old .prev,
  // so FILE itself never goes missing; where hard links are not supported FILE is renamed
  // to .prev, and for the moment until the next rename only .prev exists.
  const std::string prev = previous_checkpoint(path);
  if (fs::exists(path)) {
    const std::string prev_tmp = prev + ".tmp";
    fs::remove(prev_tmp, ec);
    if (::link(path.c_str(), prev_tmp.c_str()) == 0) {
      fs::rename(prev_tmp, prev, ec);
    } else {
      fs::rename(path, prev, ec);
    }
    if (ec) {
      fs::remove(prev_tmp, ec);
      throw CheckpointWriteError("checkpoint not written: cannot keep " + path + " as " + prev + ": " + ec.message() +
                                 "; the last checkpoint " + path + " is intact");
    }
  }
  try {
    out.commit();
  } catch (const AtomicWriteError& e) {
    throw CheckpointWriteError(std::string("checkpoint not written: ") + e.what() + "; the last checkpoint is " + prev);
  }
}

namespace {

struct ReadCtx {
  Bag* bag;
  std::string error;
};

herr_t read_one(hid_t g, const char* name, const H5L_info_t*, void* data) {
  auto* ctx = static_cast<ReadCtx*>(data);
  H5O_info_t info;
  if (H5Oget_info_by_name2(g, name, &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) {
    ctx->error = std::string("cannot read object ") + name;
    return -1;
  }
  if (info.type != H5O_TYPE_DATASET) return 0;
  const hid_t ds = H5Dopen2(g, name, H5P_DEFAULT);
  if (ds < 0) {
    ctx->error = std::string("cannot open dataset ") + name;
    return -1;
  }
  const hid_t type = H5Dget_type(ds);
  const hid_t space = H5Dget_space(ds);
  Bag::Entry e;
  bool ok = type >= 0 && space >= 0;
  if (ok && H5Tget_class(type) == H5T_STRING) {
    e.type = Bag::Type::Text;
    const hid_t st = string_type();
    char* p = nullptr;
    ok = H5Dread(ds, st, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p) >= 0;
    if (ok && p) e.bytes.assign(p, p + std::strlen(p));  // an empty string may come back as null
    if (p) H5free_memory(p);
    H5Tclose(st);
  } else if (ok) {
    const H5T_class_t cls = H5Tget_class(type);
    const std::size_t size = H5Tget_size(type);
    if (cls == H5T_FLOAT && size == 8)
      e.type = Bag::Type::F64;
    else if (cls == H5T_INTEGER && size == 8)
      e.type = Bag::Type::U64;
    else if (cls == H5T_INTEGER && size == 4)
      e.type = Bag::Type::U32;
    else if (cls == H5T_INTEGER && size == 1)
      e.type = Bag::Type::U8;
    else
      ok = false;
    const hssize_t n = ok ? H5Sget_simple_extent_npoints(space) : -1;
    ok = ok && n >= 0;
    if (ok) {
      e.bytes.resize(static_cast<std::size_t>(n) * width(e.type));
      ok = n == 0 || H5Dread(ds, native(e.type), H5S_ALL, H5S_ALL, H5P_DEFAULT, e.bytes.data()) >= 0;
    }
  }
  if (space >= 0) H5Sclose(space);
  if (type >= 0) H5Tclose(type);
  H5Dclose(ds);
  if (!ok) {
    ctx->error = std::string("cannot read dataset ") + name;
    return -1;
  }
  ctx->bag->entries[name] = std::move(e);
  return 0;
}

bool read_string_attr(hid_t f, const char* name, std::string& out) {
  if (H5Aexists(f, name) <= 0) return false;
  const hid_t at = H5Aopen(f, name, H5P_DEFAULT);
  if (at < 0) return false;
  const hid_t st = string_type();
  char* p = nullptr;
  const bool ok = H5Aread(at, st, &p) >= 0 && p;
  if (ok) out = p;
  if (p) H5free_memory(p);
  H5Tclose(st);
  H5Aclose(at);
  return ok;
}
template <class T>
bool read_attr(hid_t f, const char* name, hid_t type, T& out) {
  if (H5Aexists(f, name) <= 0) return false;
  const hid_t at = H5Aopen(f, name, H5P_DEFAULT);
  if (at < 0) return false;
  const bool ok = H5Aread(at, type, &out) >= 0;
  H5Aclose(at);
  return ok;
}

// The file's raw bytes before libhdf5 reads any: its jamdem header of a checkpoint, its
// length and its checksum. An output file of a run is named as one.
void verify_checkpoint_bytes(const std::string& path) {
  try {
    const SealHeader h = read_seal_header(path);
    if (h.kind == "run")
      throw CheckpointError(path + ": a jamdem output file (schema_version " + std::to_string(h.schema) +
                            "), not a checkpoint; checkpoints are written by `jamdem run --checkpoint FILE`");
    verify_sealed(path, kSealKind);
  } catch (const SealError& e) {
    throw CheckpointError(e.what());
  }
}

}  // namespace

Bag read_checkpoint_file(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) throw CheckpointError(path + ": no such file");
  verify_checkpoint_bytes(path);
  QuietHdf5 quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw CheckpointError(path + ": not an HDF5 file, or truncated or corrupted (its header is unreadable)");
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw CheckpointError(path + ": cannot open it as HDF5 (truncated or corrupted)");
  Bag bag;
  std::string why;
  try {
    std::string format;
    std::int64_t schema = -1;
    std::uint64_t sum = 0;
    if (!read_string_attr(f, "format", format) || format != kCheckpointFormat) {
      if (read_attr(f, "schema_version", H5T_NATIVE_INT64, schema))
        throw CheckpointError(path + ": a jamdem output file (schema_version " + std::to_string(schema) +
                              "), not a checkpoint; checkpoints are written by `jamdem run --checkpoint FILE`");
      throw CheckpointError(path + ": not a jamdem checkpoint (no root attribute format = \"" +
                            std::string(kCheckpointFormat) + "\")");
    }
    if (!read_attr(f, "schema_version", H5T_NATIVE_INT64, schema))
      throw CheckpointError(path + ": no schema_version attribute");
    if (schema != kCheckpointSchema) {
      std::string engine = "an unknown engine";
      read_string_attr(f, "engine", engine);
      throw CheckpointError(path + ": checkpoint schema version " + std::to_string(schema) + " (written by " + engine +
                            "); this jamdem (" JAMDEM_VERSION ") reads schema version " +
                            std::to_string(kCheckpointSchema) + " only");
    }
    if (!read_attr(f, "checksum", H5T_NATIVE_UINT64, sum))
      throw CheckpointError(path + ": no checksum attribute (the write did not finish)");
    ReadCtx ctx{&bag, ""};
    if (H5Lvisit(f, H5_INDEX_NAME, H5_ITER_INC, read_one, &ctx) < 0)
      throw CheckpointError(
          path + ": truncated or corrupted: " + (ctx.error.empty() ? "cannot list its contents" : ctx.error));
    if (bag.checksum() != sum)
      throw CheckpointError(path + ": checksum mismatch (stored " + std::to_string(sum) + ", contents give " +
                            std::to_string(bag.checksum()) + "): the file is corrupted");
  } catch (...) {
    H5Fclose(f);
    throw;
  }
  H5Fclose(f);
  return bag;
}

Bag read_checkpoint(const std::string& path, std::string* used) {
  std::string first;
  try {
    Bag b = read_checkpoint_file(path);
    if (used) *used = path;
    return b;
  } catch (const CheckpointError& e) {
    first = e.what();
  }
  const std::string prev = previous_checkpoint(path);
  if (!std::filesystem::exists(prev))
    throw CheckpointError("checkpoint refused: " + first + "; no previous checkpoint " + prev + " to fall back to");
  std::cerr << "jamdem: checkpoint refused: " << first << "\njamdem: falling back to the previous checkpoint " << prev
            << "\n";
  try {
    Bag b = read_checkpoint_file(prev);
    if (used) *used = prev;
    return b;
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint refused: " + first + "; the previous one is refused too: " + e.what());
  }
}

CheckpointHeader checkpoint_header(Bag& bag) {
  CheckpointHeader h;
  Archive a(bag, true);
  a.push("meta");
  a.text("scene", h.scene_toml);
  a.text("engine", h.engine);
  a.text("backend", h.backend);
  a.text("kind", h.kind);
  a.text("out", h.out);
  a.text("png", h.png);
  a.u64("counter", h.counter);
  a.u64("every_steps", h.every_steps);
  a.f64("every_seconds", h.every_seconds);
  a.pop();
  return h;
}

}  // namespace jamdem
