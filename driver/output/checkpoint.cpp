#include "driver/output/checkpoint.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "driver/base/atomic_file.hpp"
#include "driver/base/h5.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/scene/scene.hpp"

namespace jamdem {

// ---- Bag and Archive ----

std::uint64_t Bag::checksum() const {
  // 64-bit FNV-1a over 8-byte words (then the tail), per entry: path, type, size, bytes.
  std::uint64_t h = 0xcbf29ce484222325ull;
  auto word = [&](std::uint64_t w) {
    h ^= w;
    h *= 0x100000001b3ull;
    h ^= h >> 31;
  };
  auto bytes = [&](const unsigned char* p, std::size_t n) {
    std::size_t k = 0;
    for (; k + 8 <= n; k += 8) {
      std::uint64_t w;
      std::memcpy(&w, p + k, 8);
      word(w);
    }
    std::uint64_t tail = 0;
    for (std::size_t b = 0; k + b < n; ++b) tail |= std::uint64_t{p[k + b]} << (8 * b);
    word(tail);
  };
  for (const auto& [path, e] : entries) {
    bytes(reinterpret_cast<const unsigned char*>(path.data()), path.size());
    word(static_cast<std::uint64_t>(e.type));
    word(e.bytes.size());
    bytes(e.bytes.data(), e.bytes.size());
  }
  return h;
}

void Archive::bad(const std::string& name, const std::string& why) const {
  throw CheckpointError("checkpoint entry '" + path(name) + "': " + why);
}

Bag::Entry& Archive::entry(const std::string& name, Bag::Type t) {
  const std::string p = path(name);
  if (loading_) {
    auto it = bag_.entries.find(p);
    if (it == bag_.entries.end()) bad(name, "missing (the file is not a complete checkpoint of this engine)");
    if (it->second.type != t) bad(name, "has another type than expected");
    return it->second;
  }
  Bag::Entry& e = bag_.entries[p];
  e.type = t;
  return e;
}

void Archive::scalar(const std::string& name, Bag::Type t, void* v, std::size_t size) {
  Bag::Entry& e = entry(name, t);
  if (loading_) {
    if (e.read + size > e.bytes.size()) bad(name, "has fewer values than the records need");
    std::memcpy(v, e.bytes.data() + e.read, size);
    e.read += size;
  } else {
    const auto* p = static_cast<const unsigned char*>(v);
    e.bytes.insert(e.bytes.end(), p, p + size);
  }
}

void Archive::text(const std::string& name, std::string& v) {
  Bag::Entry& e = entry(name, Bag::Type::Text);
  if (loading_)
    v.assign(e.bytes.begin(), e.bytes.end());
  else
    e.bytes.assign(v.begin(), v.end());
}

// ---- what a System and a time series hold ----

#if defined(__x86_64__) && defined(__GLIBCXX__)
// A member added to the state must be added to io() below too, or a resumed run silently
// loses it; these sizes (x86-64, libstdc++) make such a change fail to compile here.
#define JAMDEM_STATE_SIZE(T, n)                                         \
  static_assert(sizeof(T) == (n), #T                                    \
                " changed: add the new state to io(Archive&, System&) " \
                "in driver/output/checkpoint.cpp, then update this size")
JAMDEM_STATE_SIZE(System, 1840);
JAMDEM_STATE_SIZE(Particles, 320);
JAMDEM_STATE_SIZE(Box, 32);
JAMDEM_STATE_SIZE(ContactParams, 48);
JAMDEM_STATE_SIZE(IntegratorState, 896);
JAMDEM_STATE_SIZE(NeighborList, 160);
JAMDEM_STATE_SIZE(WallHistory, 192);
JAMDEM_STATE_SIZE(KernelVariant, 16);
#undef JAMDEM_STATE_SIZE
#endif

void io(Archive& a, System& s) {
  Particles& p = s.p;
  a.val("n", p.n);
  a.push("p");
  a.arr("x", p.x);
  a.arr("y", p.y);
  a.arr("vx", p.vx);
  a.arr("vy", p.vy);
  a.arr("theta", p.theta);
  a.arr("omega", p.omega);
  a.arr("fx", p.fx);  // Verlet's first kick uses the forces of the last evaluation
  a.arr("fy", p.fy);
  a.arr("tq", p.tq);
  a.arr("diameter", p.diameter);
  a.arr("inv_mass", p.inv_mass);
  a.arr("inv_inertia", p.inv_inertia);
  a.arr("id", p.id);
  a.pop();
  a.push("box");
  a.f64("xlo", s.box.xlo);
  a.f64("xhi", s.box.xhi);
  a.f64("ylo", s.box.ylo);
  a.f64("yhi", s.box.yhi);
  a.pop();
  a.push("law");
  a.f64("kn", s.law.kn);
  a.f64("kt", s.law.kt);
  a.f64("eta_n", s.law.eta_n);
  a.f64("eta_t", s.law.eta_t);
  a.f64("mu", s.law.mu);
  a.val("slip", s.law.slip);
  a.val("normal_clamp", s.law.normal_clamp);
  a.val("torque_arm", s.law.torque_arm);
  a.pop();
  IntegratorState& in = s.integ;
  a.push("integrator");
  a.val("kind", in.kind);
  a.val("order", in.order);
  a.f64("dt", in.dt);
  a.val("count", in.count);
  a.val("head", in.head);
  a.val("needs_start", in.needs_start);
  for (int q = 0; q < kNumQuantities; ++q) {
    a.arr("y0_" + std::to_string(q), in.y0[q]);
    for (int k = 0; k < kMaxAdamsOrder; ++k)
      a.arr("hist_" + std::to_string(q) + "_" + std::to_string(k), in.hist[q][k]);
  }
  a.pop();
  // The list as it is (its order is the force summation order) and its reference positions:
  // the resumed run rebuilds it at the same step as the uninterrupted one.
  a.push("neighbor_list");
  a.f64("skin", s.nl.skin);
  a.arr("i", s.nl.i);
  a.arr("j", s.nl.j);
  a.arr("ut", s.nl.ut);
  a.arr("active", s.nl.active);
  a.arr("x_ref", s.nl.x_ref);
  a.arr("y_ref", s.nl.y_ref);
  a.u64("builds", s.nl.builds);
  a.pop();
  a.push("wall_history");
  for (int w = 0; w < kNumWalls; ++w) {
    a.arr("ut_" + std::to_string(w), s.wall.ut[w]);
    a.arr("active_" + std::to_string(w), s.wall.active[w]);
  }
  a.pop();
  // The hash: its capacity (the history guard measures it) and its entries sorted by key.
  // Finds give the same answers whatever the slot layout, and the next list build clears it
  // before inserting (ContactHistory::reserve), so the layout never reaches the arithmetic.
  a.push("contact_history");
  std::uint64_t cap = s.history.capacity();
  a.u64("capacity", cap);
  std::vector<std::uint64_t> keys;
  std::vector<double> values;
  if (!a.loading()) {
    auto e = s.history.entries();
    std::sort(e.begin(), e.end());
    for (const auto& [k, u] : e) {
      keys.push_back(k);
      values.push_back(u);
    }
  }
  a.arr("keys", keys);
  a.arr("ut", values);
  if (a.loading()) {
    if (keys.size() != values.size()) throw CheckpointError("checkpoint: contact_history keys and ut differ in length");
    if (cap == 0) {
      s.history.release();
    } else {
      s.history = ContactHistory(cap);
      if (s.history.capacity() != cap)
        throw CheckpointError("checkpoint: contact_history capacity is not a power of two");
      for (std::size_t k = 0; k < keys.size(); ++k)
        if (s.history.insert(keys[k], values[k]) != ContactHistory::Insert::Inserted)
          throw CheckpointError("checkpoint: contact_history holds a duplicate key or more entries than its capacity");
    }
  }
  a.pop();
  a.push("variant");  // the kernel variant chosen at the start holds for the whole run
  a.val("friction", s.variant.friction);
  a.val("rotation", s.variant.rotation);
  a.val("damping", s.variant.damping);
  a.val("polydisperse", s.variant.polydisperse);
  a.f64("diameter", s.variant.diameter);
  a.pop();
  a.val("reorder_every", s.reorder_every);
  a.f64("max_diameter", s.max_diameter);
  a.u64("step", s.step);
  if (a.loading()) {
    const std::size_t cap8 = padded_size(p.n);
    for (auto* v : p.double_arrays())
      if (v->size() != cap8) throw CheckpointError("checkpoint: a particle array does not have n (padded) elements");
    if (p.id.size() != cap8 || s.nl.j.size() != s.nl.i.size() || s.nl.active.size() != s.nl.i.size() ||
        s.nl.x_ref.size() != cap8)
      throw CheckpointError("checkpoint: the neighbour list does not fit the particles");
    for (std::size_t k = 0; k < s.nl.i.size(); ++k)
      if (s.nl.i[k] >= p.n || s.nl.j[k] >= p.n)
        throw CheckpointError("checkpoint: a neighbour-list slot is out of range");
    if (in.order < 1 || in.order > kMaxAdamsOrder) throw CheckpointError("checkpoint: integrator order out of range");
  }
}

void io(Archive& a, TimeSeries& ts) {
  a.arr("step", ts.step);
  a.arr("time", ts.time);
  a.arr("kinetic_energy", ts.kinetic_energy);
  a.arr("potential_energy", ts.potential_energy);
  a.arr("pressure_wall", ts.pressure_wall);
  a.arr("n_contacts", ts.n_contacts);
}

void io_run_state(Archive& a, System& s, TimeSeries& ts) {
  a.push("system");
  io(a, s);
  a.pop();
  a.push("timeseries");
  io(a, ts);
  a.pop();
}

// ---- files ----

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

// The file is built in memory (HDF5's core driver, no backing store) and written with
// plain POSIX calls, so a full disk is one failed write() with its errno: HDF5 never sees
// an I/O error (a file it cannot flush stays open in the library and breaks its exit).
std::vector<unsigned char> checkpoint_image(const Bag& bag, std::uint64_t step) {
  const std::uint64_t sum = bag.checksum();
  const std::int64_t schema = kCheckpointSchema;
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_core(fapl, 1 << 20, 0);
  // A name of its own: HDF5 (thread-safe in Debian's build) refuses a second in-memory
  // file of one name, and the tasks of a sweep checkpoint from several threads at once.
  static std::atomic<std::uint64_t> images{0};
  const std::string name = "jamdem-checkpoint-image-" + std::to_string(images++);
  const hid_t f = H5Fcreate(name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  if (f < 0) throw WriteFailure{"create the checkpoint in memory", 0};
  std::vector<unsigned char> image;
  try {
    put_string_attr(f, "format", kCheckpointFormat);
    put_attr(f, "schema_version", H5T_NATIVE_INT64, &schema);
    put_string_attr(f, "engine", "jamdem " JAMDEM_VERSION);
    put_attr(f, "step", H5T_NATIVE_UINT64, &step);
    write_entries(f, bag);
    put_attr(f, "checksum", H5T_NATIVE_UINT64, &sum);  // last: a file without it is refused
    if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) throw WriteFailure{"build the checkpoint in memory", 0};
    const ssize_t size = H5Fget_file_image(f, nullptr, 0);
    if (size <= 0) throw WriteFailure{"build the checkpoint in memory", 0};
    image.resize(static_cast<std::size_t>(size));
    if (H5Fget_file_image(f, image.data(), image.size()) != size) throw WriteFailure{"copy the checkpoint image", 0};
  } catch (...) {
    H5Fclose(f);
    throw;
  }
  H5Fclose(f);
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

}  // namespace

Bag read_checkpoint_file(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) throw CheckpointError(path + ": no such file");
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

// ---- scenes ----

void check_resume_scene(const Scene& saved, const Scene& given, std::uint64_t done_steps) {
  // The safe keys are taken from the saved scene; everything else must match line by line.
  Scene g = given;
  if (g.protocol.kind == Scene::Kind::Run && g.steps < done_steps)
    throw CheckpointError("run.steps = " + std::to_string(g.steps) + " is below the " + std::to_string(done_steps) +
                          " steps the checkpoint has already run");
  g.steps = saved.steps;
  if (g.output_every == 0) g.output_every = saved.sample_interval();  // the default follows steps
  auto lines = [](const std::string& t) {
    std::vector<std::string> out;
    std::istringstream is(t);
    std::string l;
    while (std::getline(is, l))
      if (!l.empty() && l[0] != '#') out.push_back(l);  // comments: the origin, derived values
    return out;
  };
  const auto a = lines(saved.resolved_toml()), b = lines(g.resolved_toml());
  std::string section;
  for (std::size_t k = 0; k < std::max(a.size(), b.size()); ++k) {
    const std::string la = k < a.size() ? a[k] : "(nothing)", lb = k < b.size() ? b[k] : "(nothing)";
    if (!la.empty() && la[0] == '[') section = la;
    if (la != lb)
      throw CheckpointError("the scene differs from the checkpoint's in " + section + ": checkpoint has `" + la +
                            "`, this scene `" + lb +
                            "`; only run.steps (more steps) may change on resume (docs/checkpoint.md)");
  }
}

// ---- pacing ----

Checkpointer::Checkpointer(CheckpointOptions opt, std::string scene_toml, std::string backend)
    : opt_(std::move(opt)),
      scene_(std::move(scene_toml)),
      backend_(std::move(backend)),
      last_time_(std::chrono::steady_clock::now()) {}

bool Checkpointer::due(std::uint64_t counter) {
  if (!enabled() || (have_last_ && counter == last_)) return false;
  if (opt_.every_steps > 0 && counter % opt_.every_steps == 0) return true;
  if (opt_.every_seconds > 0 &&
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_time_).count() >= opt_.every_seconds)
    return true;
  return false;
}

void Checkpointer::save(std::uint64_t counter, const std::function<void(Archive&)>& body) {
  Bag bag;
  Archive a(bag, false);
  std::string engine = "jamdem " JAMDEM_VERSION;
  std::string kind = "run";
  a.push("meta");
  a.text("scene", scene_);
  a.text("engine", engine);
  a.text("backend", backend_);
  a.text("out", out_);
  a.text("png", png_);
  a.u64("counter", counter);
  a.u64("every_steps", opt_.every_steps);
  a.f64("every_seconds", opt_.every_seconds);
  a.pop();
  body(a);
  if (extra_) extra_(a);
  if (bag.entries.count("protocol/stage")) kind = "protocol";
  a.push("meta");
  a.text("kind", kind);
  a.pop();
  write_checkpoint_file(opt_.path, bag, counter);
  last_ = counter;
  have_last_ = true;
  last_time_ = std::chrono::steady_clock::now();
  ++written_;
  if (opt_.halt_after > 0 && written_ >= static_cast<std::size_t>(opt_.halt_after)) throw CheckpointHalt();
}

}  // namespace jamdem
