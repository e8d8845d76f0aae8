// The sweep result file (docs/sweep.md, "Schema of the result file") and the byte form of
// a task result for MPI messages. Both go through the column tables of sweep_internal.hpp.
#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <stdexcept>

#include "driver/base/atomic_file.hpp"
#include "driver/base/build_info.hpp"
#include "driver/base/h5.hpp"
#include "driver/base/h5_image.hpp"
#include "driver/base/sealed_file.hpp"
#include "driver/output/quantities.hpp"
#include "driver/sweep/sweep.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem {

namespace fs = std::filesystem;
using namespace sweep_detail;

namespace {

constexpr std::int64_t kSweepSchema = 1;
constexpr const char* kFormat = "jamdem-sweep";

using h5::Handle;
using h5::native;
using h5::put_attr;
using h5::string_type;
using H5Fail = h5::Error;

// Object creation without modification times, so that equal results make equal files
// (the *_untracked writers).
Handle dataset_props() {
  Handle p(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create dataset properties");
  H5Pset_obj_track_times(p, 0);
  return p;
}

hid_t make_group(hid_t loc, const std::string& name) {
  Handle p(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, "create group properties");
  H5Pset_obj_track_times(p, 0);
  return H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, p, H5P_DEFAULT);
}

template <class T>
void put_untracked(hid_t loc, const std::string& name, const std::vector<T>& v) {
  h5::put(loc, name, v, dataset_props());
}

void put_strings_untracked(hid_t loc, const std::string& name, const std::vector<std::string>& v, bool scalar = false) {
  h5::put_strings(loc, name, v, scalar, dataset_props());
}

bool has(hid_t loc, const std::string& name) { return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0; }

std::size_t length(hid_t ds) {
  Handle space(H5Dget_space(ds), H5Sclose, "read a dataspace");
  return static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
}

template <class T>
std::vector<T> get(hid_t loc, const std::string& name) {
  Handle ds(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose, "open dataset " + name);
  std::vector<T> v(length(ds));
  if (!v.empty() && H5Dread(ds, native<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw H5Fail("HDF5: cannot read " + name);
  return v;
}

std::vector<std::string> read_vlen_strings(hid_t ds) {
  Handle type = string_type();
  std::vector<char*> p(length(ds), nullptr);
  if (!p.empty() && H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0)
    throw H5Fail("HDF5: cannot read a string dataset");
  std::vector<std::string> out;
  for (char* c : p) out.emplace_back(c ? c : "");
  if (!p.empty()) {
    Handle space(H5Dget_space(ds), H5Sclose, "read a dataspace");
    H5Dvlen_reclaim(type, space, H5P_DEFAULT, p.data());
  }
  return out;
}

std::vector<std::string> get_strings(hid_t loc, const std::string& name) {
  Handle ds(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose, "open dataset " + name);
  return read_vlen_strings(ds);
}

std::string get_attr_string(hid_t loc, const char* name) {
  if (H5Aexists(loc, name) <= 0) return "";
  Handle a(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, std::string("open attribute ") + name);
  Handle type = string_type();
  char* p = nullptr;
  if (H5Aread(a, type, &p) < 0) throw H5Fail(std::string("HDF5: cannot read attribute ") + name);
  std::string s = p ? p : "";
  Handle space(H5Aget_space(a), H5Sclose, "read a dataspace");
  H5Dvlen_reclaim(type, space, H5P_DEFAULT, &p);
  return s;
}

std::int64_t get_attr_int(hid_t loc, const char* name) {
  Handle a(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, std::string("open attribute ") + name);
  std::int64_t v = 0;
  if (H5Aread(a, H5T_NATIVE_INT64, &v) < 0) throw H5Fail(std::string("HDF5: cannot read attribute ") + name);
  return v;
}

// Rows of a struct as one dataset per column (columns<Row>()), each with its unit and
// description.
template <class Row>
void put_rows(hid_t g, const std::vector<Row>& rows) {
  for (const auto& c : columns<Row>()) {
    if (c.integral) {
      std::vector<std::int64_t> v;
      for (const Row& r : rows) v.push_back(c.integer(r));
      put_untracked(g, c.name, v);
    } else {
      std::vector<double> v;
      for (const Row& r : rows) v.push_back(c.real(r));
      put_untracked(g, c.name, v);
    }
    describe_dataset(g, c.name, c.unit, c.meaning);
  }
}

template <class Row>
std::vector<Row> get_rows(hid_t g) {
  std::vector<Row> rows;
  bool sized = false;
  auto size = [&](std::size_t n, const char* name) {
    if (!sized)
      rows.resize(n);
    else if (rows.size() != n)
      throw H5Fail(std::string("column ") + name + " has another length than the others");
    sized = true;
  };
  for (const auto& c : columns<Row>()) {
    if (c.integral) {
      const auto v = get<std::int64_t>(g, c.name);
      size(v.size(), c.name);
      for (std::size_t k = 0; k < v.size(); ++k) c.integer(rows[k]) = v[k];
    } else {
      const auto v = get<double>(g, c.name);
      size(v.size(), c.name);
      for (std::size_t k = 0; k < v.size(); ++k) c.real(rows[k]) = v[k];
    }
  }
  return rows;
}

// The `unit` and `description` of datasets that are not declared quantities (the
// bookkeeping of a sweep file: its definition, the tasks' identity, their timing).
struct Described {
  const char* name;
  const char* unit;
  const char* meaning;
};
void describe_all(hid_t g, std::initializer_list<Described> ds) {
  for (const Described& d : ds) describe_dataset(g, d.name, d.unit, d.meaning);
}

// A grid key's column: its values carry the unit of that scene key (docs/scenes.md).
void describe_axis(hid_t g, const std::string& key, const char* what) {
  describe_dataset(g, key, "as the scene key (docs/scenes.md)", (std::string(what) + key).c_str());
}

std::string task_group(std::size_t t) {
  char b[32];
  std::snprintf(b, sizeof b, "%06zu", t);
  return b;
}

// /sweep: the definition, the base scene and the grid's axes.
void write_sweep_group(hid_t f, const SweepSpec& sp) {
  Handle g(make_group(f, "sweep"), H5Gclose, "create group /sweep");
  put_strings_untracked(g, "definition", {sp.definition()}, true);
  put_strings_untracked(g, "scene", {sp.scene_text}, true);
  std::vector<std::string> keys;
  for (const auto& a : sp.axes) keys.push_back(a.key);
  put_strings_untracked(g, "keys", keys);
  put_attr(g, "samples", static_cast<std::int64_t>(sp.samples));
  put_attr(g, "points", static_cast<std::int64_t>(sp.points()));
  Handle ax(make_group(g, "axes"), H5Gclose, "create group /sweep/axes");
  for (const auto& a : sp.axes) {
    if (a.type == GridAxis::Type::Real)
      put_untracked(ax, a.key, a.reals);
    else if (a.type == GridAxis::Type::Integer || a.type == GridAxis::Type::Boolean)
      put_untracked(ax, a.key, a.integers);
    else
      put_strings_untracked(ax, a.key, a.strings);
    describe_axis(ax, a.key, "the levels of the grid axis ");
  }
  describe_all(g, {{"definition", "text", "the canonical sweep ([sweep], [set], [grid]) a resume compares"},
                   {"scene", "text", "the base scene's TOML text"},
                   {"keys", "text", "the grid's axes, in order (the last varies fastest)"}});
}

// One /summary column per grid axis: each task's value on it.
void put_axis_columns(hid_t s, const SweepSpec& sp, const std::vector<std::vector<std::size_t>>& levels) {
  const std::size_t n = levels.size();
  for (std::size_t a = 0; a < sp.axes.size(); ++a) {
    const GridAxis& ax = sp.axes[a];
    if (ax.type == GridAxis::Type::Real) {
      std::vector<double> v;
      for (std::size_t t = 0; t < n; ++t) v.push_back(ax.reals[levels[t][a]]);
      put_untracked(s, ax.key, v);
    } else if (ax.type == GridAxis::Type::Integer || ax.type == GridAxis::Type::Boolean) {
      std::vector<std::int64_t> v;
      for (std::size_t t = 0; t < n; ++t) v.push_back(ax.integers[levels[t][a]]);
      put_untracked(s, ax.key, v);
    } else {
      std::vector<std::string> v;
      for (std::size_t t = 0; t < n; ++t) v.push_back(ax.strings[levels[t][a]]);
      put_strings_untracked(s, ax.key, v);
    }
    describe_axis(s, ax.key, "each task's value of ");
  }
}

// /summary: a row per task (its point, sample, seed, grid values, status and results).
void write_summary(hid_t f, const SweepResult& r) {
  const SweepSpec& sp = r.spec;
  const std::size_t n = r.tasks.size();
  Handle s(make_group(f, "summary"), H5Gclose, "create group /summary");
  std::vector<std::int64_t> task(n), point(n), sample(n), seed(n);
  std::vector<std::string> set(n), status(n), message(n), hash(n);
  std::vector<std::vector<std::size_t>> levels(n);
  // The task -> (point, sample) map is the spec's alone (sweep.hpp, TaskInfo).
  for (std::size_t t = 0; t < n; ++t) {
    task[t] = static_cast<std::int64_t>(t);
    point[t] = static_cast<std::int64_t>(t / sp.samples);
    sample[t] = static_cast<std::int64_t>(t % sp.samples);
    levels[t] = sp.levels(t / sp.samples);
    status[t] = status_name(r.tasks[t].status);
    message[t] = r.tasks[t].message;
    hash[t] = r.tasks[t].state_hash;
  }
  for (std::size_t t = 0; t < n; ++t) {
    seed[t] = r.seeds.empty() ? -1 : r.seeds[t];
    set[t] = r.sets.empty() ? "" : r.sets[t];
  }
  put_untracked(s, "task", task);
  put_untracked(s, "point", point);
  put_untracked(s, "sample", sample);
  put_untracked(s, "seed", seed);
  put_axis_columns(s, sp, levels);
  put_strings_untracked(s, "set", set);
  put_strings_untracked(s, "status", status);
  put_strings_untracked(s, "message", message);
  put_rows(s, r.tasks);
  put_strings_untracked(s, "state_hash", hash);
  describe_all(s, {{"task", "1", "task index (point * samples + sample)"},
                   {"point", "1", "grid point of the task"},
                   {"sample", "1", "sample of the task at its point"},
                   {"seed", "1", "particles.seed of the task (-1: particles.file)"},
                   {"set", "text", "the task's overrides, key=value ..."},
                   {"status", "text", "pending, ok or failed"},
                   {"message", "text", "why a failed task failed"},
                   {"state_hash", "text", "state_hash of the task's last state"}});
}

// /tasks/<t>: the p(phi) points and biaxial increments of each finished task.
void write_task_groups(hid_t f, const SweepResult& r) {
  const std::size_t n = r.tasks.size();
  Handle tg(make_group(f, "tasks"), H5Gclose, "create group /tasks");
  for (std::size_t t = 0; t < n; ++t) {
    const TaskResult& tr = r.tasks[t];
    if (tr.status != TaskStatus::Ok) continue;
    Handle g(make_group(tg, task_group(t)), H5Gclose, "create a task group");
    if (!tr.curve.empty()) {
      Handle c(make_group(g, "curve"), H5Gclose, "create a curve group");
      put_rows(c, tr.curve);
    }
    if (!tr.biaxial.empty()) {
      Handle b(make_group(g, "biaxial"), H5Gclose, "create a biaxial group");
      put_rows(b, tr.biaxial);
    }
  }
}

// /timing: what the runs took (not part of the result: equal results differ here).
void write_timing(hid_t f, const SweepResult& r) {
  const std::size_t n = r.tasks.size();
  Handle tm(make_group(f, "timing"), H5Gclose, "create group /timing");
  std::vector<double> wall(n), cpu(n), tcpu(n);
  std::vector<std::int64_t> threads(n), resumes(n), resumed_from(n), checkpoints(n);
  std::vector<std::string> worker(n);
  for (std::size_t t = 0; t < n; ++t) {
    const TaskResult& tr = r.tasks[t];
    wall[t] = tr.wall_seconds;
    threads[t] = tr.threads;
    resumes[t] = tr.resumes;
    resumed_from[t] = tr.resumed_from;
    checkpoints[t] = tr.checkpoints;
    cpu[t] = tr.threads > 0 ? tr.wall_seconds * static_cast<double>(tr.threads) : kNaN;
    tcpu[t] = tr.thread_cpu_seconds;
    worker[t] = tr.worker;
  }
  put_untracked(tm, "wall_seconds", wall);
  put_untracked(tm, "cpu_seconds", cpu);
  put_untracked(tm, "thread_cpu_seconds", tcpu);
  put_untracked(tm, "threads", threads);
  put_strings_untracked(tm, "worker", worker);
  put_untracked(tm, "resumes", resumes);
  put_untracked(tm, "resumed_from", resumed_from);
  put_untracked(tm, "checkpoints", checkpoints);
  describe_all(tm, {{"wall_seconds", "s", "wall time of the task (of every run that led to it when resumed)"},
                    {"cpu_seconds", "s", "wall_seconds x threads"},
                    {"thread_cpu_seconds", "s", "CPU time of the task's threads"},
                    {"threads", "1", "threads the task ran on"},
                    {"worker", "text", "the worker (host, rank or thread) that ran it"},
                    {"resumes", "1", "times the task continued from its checkpoint"},
                    {"resumed_from", "1", "the step counter the last resume continued from (-1: none)"},
                    {"checkpoints", "1", "checkpoints written on the way"}});
}

void write_contents(hid_t f, const SweepResult& r) {
  const std::size_t n = r.tasks.size();
  put_attr(f, "format", std::string(kFormat));
  put_attr(f, "schema_version", kSweepSchema);
  put_attr(f, "engine", std::string("jamdem " JAMDEM_VERSION));
  put_attr(f, "engine_commit", std::string(engine_commit()));
  put_attr(f, "identity", r.identity);
  put_attr(f, "tasks_total", static_cast<std::int64_t>(n));
  put_attr(f, "tasks_done", static_cast<std::int64_t>(r.done()));
  put_attr(f, "status", std::string(r.done() == n ? "complete" : "partial"));
  write_sweep_group(f, r.spec);
  write_summary(f, r);
  write_task_groups(f, r);
  write_timing(f, r);
}

}  // namespace

// Built in memory and sealed (driver/base/sealed_file.hpp: a reader verifies the bytes
// before libhdf5 parses them), then put in place with POSIX calls, so a full disk is a
// failed write with its errno.
void write_sweep_h5(const std::string& path, const SweepResult& r) {
  try {
    std::vector<unsigned char> image = h5_image([&](hid_t f) { write_contents(f, r); }, "the sweep result");
    seal_image(image, "sweep", kSweepSchema);
    AtomicFile out(path);
    out.write(std::string_view(reinterpret_cast<const char*>(image.data()), image.size()));
    out.commit();
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("cannot write the sweep result ") + path + ": " + e.what());
  }
}

namespace {

// The file's raw bytes before libhdf5 reads any: a sealed jamdem sweep result, whole. Any
// other file is not replaced (the message says so).
void verify_sweep_bytes(const std::string& path) {
  try {
    verify_sealed(path, "sweep");
  } catch (const SealError& e) {
    throw InputError(std::string(e.what()) +
                     "; not a jamdem sweep result (or not a whole one), refusing to overwrite it; give another --out "
                     "(or remove the file to start the sweep over)");
  }
}

}  // namespace

SweepResult read_sweep_h5(const std::string& path) {
  SweepResult r;
  try {
    verify_sweep_bytes(path);
    H5E_BEGIN_TRY {
      const hid_t probe = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      if (probe < 0)
        throw InputError(path +
                         ": not an HDF5 file (or unreadable); it is not a jamdem sweep result, refusing to overwrite "
                         "it; give another --out");
      H5Fclose(probe);
    }
    H5E_END_TRY;
    Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open " + path);
    if (get_attr_string(f, "format") != kFormat)
      throw InputError(path +
                       ": an HDF5 file but not a jamdem sweep result (no format = \"jamdem-sweep\"); refusing to "
                       "overwrite it; give another --out");
    const std::int64_t version = get_attr_int(f, "schema_version");
    if (version != kSweepSchema)
      throw InputError(path + ": sweep schema_version " + std::to_string(version) + ", this jamdem reads " +
                       std::to_string(kSweepSchema));
    r.identity = get_attr_string(f, "identity");
    const std::size_t n = static_cast<std::size_t>(get_attr_int(f, "tasks_total"));
    {
      Handle g(H5Gopen2(f, "sweep", H5P_DEFAULT), H5Gclose, "open /sweep");
      const std::string def = get_strings(g, "definition").at(0);
      const std::string scene = get_strings(g, "scene").at(0);
      r.spec = parse_sweep_with_scene(def, path + ":/sweep/definition", scene);
    }
    if (r.spec.tasks() != n) throw InputError(path + ": tasks_total does not match /sweep/definition");
    Handle s(H5Gopen2(f, "summary", H5P_DEFAULT), H5Gclose, "open /summary");
    r.tasks = get_rows<TaskResult>(s);
    if (r.tasks.size() != n) throw InputError(path + ": /summary does not have tasks_total rows");
    const auto status = get_strings(s, "status"), message = get_strings(s, "message"),
               hash = get_strings(s, "state_hash"), set = get_strings(s, "set");
    const auto seed = get<std::int64_t>(s, "seed");
    r.seeds = seed;
    r.sets = set;
    Handle tm(H5Gopen2(f, "timing", H5P_DEFAULT), H5Gclose, "open /timing");
    const auto wall = get<double>(tm, "wall_seconds"), tcpu = get<double>(tm, "thread_cpu_seconds");
    const auto threads = get<std::int64_t>(tm, "threads");
    const auto worker = get_strings(tm, "worker");
    // written since task checkpoints (absent from older files: -1)
    const auto optional = [&](const char* name) {
      return has(tm, name) ? get<std::int64_t>(tm, name) : std::vector<std::int64_t>(n, -1);
    };
    const auto resumes = optional("resumes"), resumed_from = optional("resumed_from"),
               checkpoints = optional("checkpoints");
    Handle tg(H5Gopen2(f, "tasks", H5P_DEFAULT), H5Gclose, "open /tasks");
    for (std::size_t t = 0; t < n; ++t) {
      TaskResult& tr = r.tasks[t];
      tr.status = status[t] == "ok" ? TaskStatus::Ok : status[t] == "failed" ? TaskStatus::Failed : TaskStatus::Pending;
      tr.message = message[t];
      tr.state_hash = hash[t];
      tr.wall_seconds = wall[t];
      tr.thread_cpu_seconds = tcpu[t];
      tr.threads = threads[t];
      tr.worker = worker[t];
      tr.resumes = resumes.at(t);
      tr.resumed_from = resumed_from.at(t);
      tr.checkpoints = checkpoints.at(t);
      if (tr.status != TaskStatus::Ok || !has(tg, task_group(t))) continue;
      Handle g(H5Gopen2(tg, task_group(t).c_str(), H5P_DEFAULT), H5Gclose, "open a task group");
      if (has(g, "curve")) {
        Handle c(H5Gopen2(g, "curve", H5P_DEFAULT), H5Gclose, "open a curve group");
        tr.curve = get_rows<CurveRow>(c);
      }
      if (has(g, "biaxial")) {
        Handle b(H5Gopen2(g, "biaxial", H5P_DEFAULT), H5Gclose, "open a biaxial group");
        tr.biaxial = get_rows<BiaxialRow>(b);
      }
    }
  } catch (const H5Fail& e) {
    throw InputError(path + ": a damaged sweep result file: " + e.what());
  } catch (const std::out_of_range& e) {
    throw InputError(path + ": a damaged sweep result file: an empty string dataset");
  }
  return r;
}

namespace {

struct Visit {
  std::string skip;
  std::map<std::string, std::string> out;
  std::string error;
};

herr_t visit_link(hid_t g, const char* name, const H5L_info_t*, void* data) {
  auto& v = *static_cast<Visit*>(data);
  const std::string path = std::string("/") + name;
  if (!v.skip.empty() && path.rfind(v.skip, 0) == 0) return 0;
  try {
    Handle obj(H5Oopen(g, name, H5P_DEFAULT), H5Oclose, "open " + path);
    if (H5Iget_type(obj) != H5I_DATASET) return 0;
    Handle ft(H5Dget_type(obj), H5Tclose, "read the type of " + path);
    std::string bytes;
    if (H5Tis_variable_str(ft) > 0) {
      for (const auto& s : read_vlen_strings(obj)) {
        const std::uint64_t len = s.size();
        bytes.append(reinterpret_cast<const char*>(&len), sizeof len);
        bytes += s;
      }
    } else {
      Handle nt(H5Tget_native_type(ft, H5T_DIR_ASCEND), H5Tclose, "a native type for " + path);
      bytes.resize(length(obj) * H5Tget_size(nt));
      if (!bytes.empty() && H5Dread(obj, nt, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()) < 0)
        throw H5Fail("HDF5: cannot read " + path);
    }
    v.out[path] = std::move(bytes);
  } catch (const std::exception& e) {
    v.error = e.what();
    return -1;
  }
  return 0;
}

}  // namespace

std::map<std::string, std::string> h5_dataset_contents(const std::string& path, const std::string& skip_prefix) {
  Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open " + path);
  Visit v;
  v.skip = skip_prefix;
  if (H5Lvisit(f, H5_INDEX_NAME, H5_ITER_INC, visit_link, &v) < 0)
    throw std::runtime_error(path + ": " + (v.error.empty() ? "cannot visit its objects" : v.error));
  return v.out;
}

}  // namespace jamdem
