#pragma once
// Checkpoints (docs/checkpoint.md): the complete state of a run in one HDF5 file, written
// atomically, with a checksum, so that `jamdem run --resume` continues with the same bits
// as a run that was never interrupted.
//
// The state is first gathered into a Bag (named, typed arrays; "system/p/x", ...) by io()
// functions that serve both directions: one function per type visits every field, saving
// into or loading from the bag, so what is written and what is read cannot drift apart.
// The bag is then one HDF5 dataset per entry; its checksum (over every path, type and
// byte, in path order) is a root attribute and is checked before anything is used.
#include "driver/base/errors.hpp"
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <filesystem>
#include <string>
#include <type_traits>
#include <vector>

#include "kernels/system.hpp"

namespace jamdem {

struct TimeSeries;  // driver/output/hdf5_out.hpp
struct Scene;       // driver/scene/scene.hpp

inline constexpr int kCheckpointSchema = 6;  // layout version of checkpoint files (6: periodic boxes)
inline constexpr const char* kCheckpointFormat = "jamdem checkpoint";
// The group of a checkpoint written by the Python module (jamdem.Simulation.checkpoint,
// docs/python.md) that holds the state of its phases; `jamdem run --resume` refuses such a
// checkpoint, which only Simulation.resume continues.
inline constexpr const char* kPythonStagesGroup = "python_stages";

// A checkpoint that cannot be read or used: the message says which file and why.
class CheckpointError : public Error {
 public:
  explicit CheckpointError(const std::string& what, Exit status = Exit::BadInput) : Error(what, status) {}
};
// A checkpoint that could not be written (a full disk, a file-size limit, an I/O error):
// the last one written is intact.
class CheckpointWriteError : public CheckpointError {
 public:
  explicit CheckpointWriteError(const std::string& what) : CheckpointError(what, Exit::Failed) {}
};

// Named, typed arrays of raw bytes: the in-memory image of a checkpoint file.
struct Bag {
  enum class Type : std::uint8_t { F64, U64, U32, U8, Text };
  struct Entry {
    Type type = Type::U8;
    std::vector<unsigned char> bytes;
    std::size_t read = 0;  // loading: bytes consumed by scalar reads
  };
  std::map<std::string, Entry> entries;
  std::uint64_t checksum() const;
};

// Visits fields in both directions (saving into a bag or loading from it). Scalars are
// appended to / taken from the entry at their path, so the scalars of records() become
// columns: one entry per field, one value per record.
class Archive {
 public:
  Archive(Bag& bag, bool loading) : bag_(bag), loading_(loading) {}
  bool loading() const { return loading_; }

  void push(const std::string& name) { prefix_.push_back(path(name) + "/"); }
  void pop() { prefix_.pop_back(); }

  void f64(const std::string& name, double& v) { scalar(name, Bag::Type::F64, &v, 8); }
  void u64(const std::string& name, std::uint64_t& v) { scalar(name, Bag::Type::U64, &v, 8); }
  // Integers, bools and enums, stored as uint64 (the bits of a negative int round-trip).
  template <class T>
  void val(const std::string& name, T& v) {
    static_assert(std::is_integral_v<T> || std::is_enum_v<T>);
    std::uint64_t u = static_cast<std::uint64_t>(v);
    u64(name, u);
    if (loading_) v = static_cast<T>(u);
  }
  void text(const std::string& name, std::string& v);
  // A whole array (vector-like of double, uint64, uint32 or uint8).
  template <class V>
  void arr(const std::string& name, V& v) {
    using T = typename V::value_type;
    Bag::Entry& e = entry(name, type_of<T>());
    if (loading_) {
      if (e.bytes.size() % sizeof(T) != 0) bad(name, "its size is not a whole number of elements");
      v.resize(e.bytes.size() / sizeof(T));
      if (!v.empty()) std::memcpy(v.data(), e.bytes.data(), e.bytes.size());
    } else {
      e.bytes.resize(v.size() * sizeof(T));
      if (!v.empty()) std::memcpy(e.bytes.data(), v.data(), e.bytes.size());
    }
  }
  // A sequence of records whose fields are scalars only: one column per field.
  template <class C, class F>
  void records(const std::string& name, C& v, F&& f) {
    std::uint64_t n = v.size();
    u64(name + "_count", n);
    if (loading_) v.resize(n);
    push(name);
    for (auto& x : v) f(x);
    pop();
  }
  // A sequence of items that hold arrays (systems): one group per item, name/0, name/1, ...
  template <class C, class F>
  void groups(const std::string& name, C& v, F&& f) {
    std::uint64_t n = v.size();
    u64(name + "_count", n);
    if (loading_) v.resize(n);
    std::uint64_t k = 0;
    for (auto& x : v) {
      push(name + "/" + std::to_string(k++));
      f(x);
      pop();
    }
  }

 private:
  template <class T>
  static Bag::Type type_of() {
    if constexpr (std::is_same_v<T, double>)
      return Bag::Type::F64;
    else if constexpr (std::is_same_v<T, std::uint64_t>)
      return Bag::Type::U64;
    else if constexpr (std::is_same_v<T, std::uint32_t>)
      return Bag::Type::U32;
    else {
      static_assert(std::is_same_v<T, std::uint8_t>);
      return Bag::Type::U8;
    }
  }
  std::string path(const std::string& name) const { return (prefix_.empty() ? "" : prefix_.back()) + name; }
  Bag::Entry& entry(const std::string& name, Bag::Type t);
  void scalar(const std::string& name, Bag::Type t, void* v, std::size_t size);
  [[noreturn]] void bad(const std::string& name, const std::string& why) const;

  Bag& bag_;
  bool loading_;
  std::vector<std::string> prefix_;
};

// Every field of a System that later arithmetic depends on (docs/checkpoint.md).
void io(Archive& a, System& s);
void io(Archive& a, TimeSeries& ts);
// The main system and the time series, as `jamdem run` and the protocols keep them.
void io_run_state(Archive& a, System& s, TimeSeries& ts);

// Writes the bag to path atomically: path.tmp is written, flushed to disk and renamed to
// path; the checkpoint that was at path becomes path.prev first, so a good one survives
// whatever happens during the write. Throws CheckpointError (the disk's message, e.g. "No
// space left on device") and leaves path and path.prev as they were.
void write_checkpoint_file(const std::string& path, const Bag& bag, std::uint64_t step);
// Removes a checkpoint: path, path.prev and what a write cut short left (path.tmp,
// path.prev.tmp). Nothing that is not there is an error.
void remove_checkpoint(const std::string& path);
// Reads and verifies (format, schema version, checksum) one file. Throws CheckpointError.
Bag read_checkpoint_file(const std::string& path);
// read_checkpoint_file(path), else path.prev, reporting a refused file on stderr; `used`
// is set to the file that was read. Throws CheckpointError when neither is good.
Bag read_checkpoint(const std::string& path, std::string* used = nullptr);
std::string previous_checkpoint(const std::string& path);  // path + ".prev"

// A scene that may resume a checkpoint made with `saved`: equal resolved scenes, apart from
// the keys declared safe (docs/checkpoint.md, "Safe scene changes"): run.steps may grow
// (not below done_steps). Throws CheckpointError naming the first key that differs.
void check_resume_scene(const Scene& saved, const Scene& given, std::uint64_t done_steps);

struct CheckpointOptions {
  std::string path;               // empty: no checkpoints
  std::uint64_t every_steps = 0;  // checkpoint when the step counter is a multiple of this
  double every_seconds = 0;       // or when this much wall time has passed since the last
};

// Sees every checkpoint this process writes, once it is on disk (its path and counter).
// Runs set none; the tests stop a run there with a stop request (driver/run/stop.hpp), as
// if it had been killed right after that checkpoint, and resume it. Set it while no run
// is going on (it is called from the thread that wrote the checkpoint).
using CheckpointListener = std::function<void(const std::string& path, std::uint64_t counter)>;
void set_checkpoint_listener(CheckpointListener listener);

// Paces and writes the checkpoints of one run. The counter is the run's step count (a
// protocol: every step run, forks included), identical in an interrupted and a resumed run.
class Checkpointer {
 public:
  Checkpointer(CheckpointOptions opt, std::string scene_toml, std::string backend);
  bool enabled() const { return !opt_.path.empty(); }
  // Due at this counter value (never twice at the same value; not at the value resumed from).
  bool due(std::uint64_t counter);
  // Gathers the state with body and writes it (scene, engine and counter added, then
  // what set_extra gives). Throws CheckpointWriteError when it cannot be written.
  void save(std::uint64_t counter, const std::function<void(Archive&)>& body);
  // More entries for every checkpoint, written after body (a sweep task's identity,
  // driver/sweep/sweep.cpp); they do not change what a resume loads.
  void set_extra(std::function<void(Archive&)> extra) { extra_ = std::move(extra); }
  void resumed_at(std::uint64_t counter) {
    last_ = counter;
    have_last_ = true;
  }
  // The last checkpoint written (or resumed from) is at this counter value.
  bool saved_at(std::uint64_t counter) const { return have_last_ && last_ == counter; }
  std::size_t written() const { return written_; }
  // Where the run writes its output (--out, --png or the scene's [output]), stored so that
  // a resumed run writes the same files: made absolute here, so that a resume started in
  // another directory writes them where the first run would have.
  void set_outputs(const std::string& out, const std::string& png) {
    out_ = out.empty() ? out : std::filesystem::absolute(out).lexically_normal().string();
    png_ = png.empty() ? png : std::filesystem::absolute(png).lexically_normal().string();
  }
  const CheckpointOptions& options() const { return opt_; }

 private:
  CheckpointOptions opt_;
  std::string scene_, backend_, out_, png_;
  std::function<void(Archive&)> extra_;
  std::uint64_t last_ = 0;
  bool have_last_ = false;
  std::chrono::steady_clock::time_point last_time_;
  std::size_t written_ = 0;
};

// What a checkpoint says about itself (from the bag).
struct CheckpointHeader {
  std::string scene_toml, engine, backend, kind;  // kind: "run" or "protocol"
  std::string out, png;                           // the run's output files ("" none)
  std::uint64_t counter = 0;
  std::uint64_t every_steps = 0;  // the pace it was written at
  double every_seconds = 0;
};
CheckpointHeader checkpoint_header(Bag& bag);

}  // namespace jamdem
