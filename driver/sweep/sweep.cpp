#include "driver/sweep/sweep.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <thread>
#include <toml.hpp>

#include "backends/backend.hpp"
#include "driver/scene/check.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/run/run_guard.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep_internal.hpp"
#include "driver/base/toml_text.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace fs = std::filesystem;
using namespace sweep_detail;

const char* status_name(TaskStatus s) {
  switch (s) {
    case TaskStatus::Ok:
      return "ok";
    case TaskStatus::Failed:
      return "failed";
    default:
      return "pending";
  }
}

std::size_t SweepResult::done() const {
  return static_cast<std::size_t>(
      std::count_if(tasks.begin(), tasks.end(), [](const TaskResult& t) { return t.status != TaskStatus::Pending; }));
}
std::size_t SweepResult::failed() const {
  return static_cast<std::size_t>(
      std::count_if(tasks.begin(), tasks.end(), [](const TaskResult& t) { return t.status == TaskStatus::Failed; }));
}

// ---------------------------------------------------------------------------------------
// SWEEP.toml

namespace {

std::string where(const toml::value& v) {
  const auto loc = v.location();
  std::string s = loc.file_name();
  if (loc.line() > 0) s += ":" + std::to_string(loc.line());
  return s;
}

[[noreturn]] void fail(const toml::value& v, const std::string& key, const std::string& what) {
  throw InputError(where(v) + ": key '" + key + "': " + what);
}

std::string type_name(const toml::value& v) {
  std::ostringstream os;
  os << v.type();
  return os.str();
}

std::string real_literal(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, x);  // shortest form that reads back exactly
  std::string s(b, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string string_literal(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += b;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A TOML value as the literal --set takes (arrays without spaces, so that a task's
// overrides can be listed space-separated).
std::string literal(const toml::value& v, const std::string& key) {
  if (v.is_boolean()) return v.as_boolean() ? "true" : "false";
  if (v.is_integer()) return std::to_string(v.as_integer());
  if (v.is_floating()) return real_literal(v.as_floating());
  if (v.is_string()) return string_literal(v.as_string().str);
  if (v.is_array()) {
    std::string s = "[";
    bool first = true;
    for (const auto& e : v.as_array()) {
      s += (first ? "" : ",") + literal(e, key);
      first = false;
    }
    return s + "]";
  }
  fail(v, key, "a value here must be a number, boolean, string or array, not a " + type_name(v));
}

struct Located {
  std::string key;
  const toml::value* value;
};

// The entries of [set] or [grid] as dotted keys, in file order: "contact.mu" = ... and
// contact.mu = ... (a nested table) alike.
std::vector<Located> dotted_entries(const toml::value& table, const std::string& section) {
  std::vector<Located> out;
  for (const auto& [k, v] : table.as_table()) {
    if (v.is_table()) {
      for (const auto& [k2, v2] : v.as_table()) {
        if (v2.is_table())
          fail(v2, section + "." + k + "." + k2, "too deep: keys here are section.key (e.g. contact.mu)");
        out.push_back({k + "." + k2, &v2});
      }
    } else {
      const auto dot = k.find('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == k.size() || k.find('.', dot + 1) != std::string::npos)
        fail(v, section + "." + k, "expected a scene key section.key, e.g. \"contact.mu\" (docs/scenes.md)");
      out.push_back({k, &v});
    }
  }
  std::sort(out.begin(), out.end(), [](const Located& a, const Located& b) {
    const auto la = a.value->location(), lb = b.value->location();
    if (la.line() != lb.line()) return la.line() < lb.line();
    return la.column() < lb.column();
  });
  return out;
}

void check_scene_key(const Located& e, const std::string& section) {
  const std::string sec = e.key.substr(0, e.key.find('.'));
  if (sec == "output")
    fail(*e.value, section + "." + e.key, "a sweep writes its own result file (--out); [output] keys are not used");
  if (e.key == "protocol.samples")
    fail(*e.value, section + "." + e.key, "each task is one sample: give the number of samples as sweep.samples");
}

SweepSpec parse_sweep_impl(const std::string& text, const std::string& name, const std::string& base_dir,
                           const std::string* scene_text) {
  const toml::value root = parse_toml_text(text, name);
  SweepSpec sp;
  sp.origin = name;
  const std::set<std::string> sections = {"sweep", "set", "grid"};
  for (const auto& [k, v] : root.as_table()) {
    if (!sections.count(k)) fail(v, k, "unknown section; allowed sections: grid, set, sweep");
    if (!v.is_table()) fail(v, k, "expected a table [" + k + "]");
  }
  sp.scene = "default";
  if (root.contains("sweep")) {
    const auto& t = root.at("sweep");
    for (const auto& [k, v] : t.as_table()) {
      if (k == "scene") {
        if (!v.is_string()) fail(v, "sweep.scene", "expected a string: a scene file, or \"default\"");
        sp.scene = v.as_string().str;
        if (sp.scene.empty()) fail(v, "sweep.scene", "empty file name (\"default\" is the embedded default scene)");
      } else if (k == "samples") {
        if (!v.is_integer() || v.as_integer() < 1 || v.as_integer() > 1000000)
          fail(v, "sweep.samples", "expected an integer in [1, 1000000]");
        sp.samples = static_cast<std::uint64_t>(v.as_integer());
      } else {
        fail(v, "sweep." + k, "unknown key; allowed keys in [sweep]: samples, scene");
      }
    }
  }
  std::set<std::string> set_keys;
  if (root.contains("set"))
    for (const auto& e : dotted_entries(root.at("set"), "set")) {
      check_scene_key(e, "set");
      sp.set.emplace_back(e.key, literal(*e.value, "set." + e.key));
      sp.set_lines.push_back(e.value->location().line());
      set_keys.insert(e.key);
    }
  if (root.contains("grid"))
    for (const auto& e : dotted_entries(root.at("grid"), "grid")) {
      const std::string k = "grid." + e.key;
      check_scene_key(e, "grid");
      if (set_keys.count(e.key)) fail(*e.value, k, "also given under [set]: a key is either fixed or on the grid");
      if (!e.value->is_array())
        fail(*e.value, k, "expected an array of the values of the axis, got " + type_name(*e.value));
      const auto& arr = e.value->as_array();
      if (arr.empty()) fail(*e.value, k, "the axis is empty");
      GridAxis ax;
      ax.key = e.key;
      ax.line = e.value->location().line();
      bool all_int = true, all_num = true, all_bool = true, all_str = true;
      for (const auto& v : arr) {
        ax.literals.push_back(literal(v, k));
        all_int = all_int && v.is_integer();
        all_num = all_num && (v.is_integer() || v.is_floating());
        all_bool = all_bool && v.is_boolean();
        all_str = all_str && v.is_string();
      }
      std::set<std::string> seen;
      for (std::size_t i = 0; i < ax.literals.size(); ++i)
        if (!seen.insert(ax.literals[i]).second) fail(arr[i], k, "value " + ax.literals[i] + " is given twice");
      if (all_int) {
        ax.type = GridAxis::Type::Integer;
        for (const auto& v : arr) ax.integers.push_back(v.as_integer());
      } else if (all_num) {
        ax.type = GridAxis::Type::Real;
        for (const auto& v : arr)
          ax.reals.push_back(v.is_integer() ? static_cast<double>(v.as_integer()) : v.as_floating());
      } else if (all_bool) {
        ax.type = GridAxis::Type::Boolean;
        for (const auto& v : arr) ax.integers.push_back(v.as_boolean() ? 1 : 0);
      } else if (all_str) {
        ax.type = GridAxis::Type::String;
        for (const auto& v : arr) ax.strings.push_back(v.as_string().str);
      } else {
        ax.type = GridAxis::Type::Other;
        ax.strings = ax.literals;
      }
      sp.axes.push_back(std::move(ax));
    }

  if (scene_text) {
    sp.scene_text = *scene_text;
    sp.scene_name = sp.scene == "default" ? "<default scene>" : sp.scene;
    sp.scene_dir = ".";
  } else if (sp.scene == "default") {
    sp.scene_text = kDefaultScene;
    sp.scene_name = "<default scene>";
    sp.scene_dir = fs::absolute(".").lexically_normal().string();
  } else {
    fs::path p(sp.scene);
    if (p.is_relative()) p = fs::path(base_dir) / p;
    std::ifstream in(p, std::ios::binary);
    if (!in) {
      const std::string why = std::strerror(errno);
      fail(root.at("sweep").at("scene"), "sweep.scene",
           "cannot read the scene file " + p.string() + " (" + why + "); the path is relative to the sweep file");
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    sp.scene_text = ss.str();
    sp.scene_name = p.lexically_normal().string();
    sp.scene_dir = fs::absolute(p).parent_path().lexically_normal().string();
  }
  return sp;
}

}  // namespace

SweepSpec parse_sweep(const std::string& text, const std::string& name, const std::string& base_dir) {
  return parse_sweep_impl(text, name, base_dir, nullptr);
}

namespace sweep_detail {
SweepSpec parse_sweep_with_scene(const std::string& text, const std::string& name, const std::string& scene_text) {
  return parse_sweep_impl(text, name, ".", &scene_text);
}
}  // namespace sweep_detail

SweepSpec load_sweep_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the sweep file (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto dir = fs::path(path).parent_path().string();
  return parse_sweep(ss.str(), path, dir.empty() ? "." : dir);
}

std::size_t SweepSpec::points() const {
  std::size_t n = 1;
  for (const auto& a : axes) n *= a.literals.size();
  return n;
}

std::vector<std::size_t> SweepSpec::levels(std::size_t point) const {
  std::vector<std::size_t> lv(axes.size());
  for (std::size_t a = axes.size(); a-- > 0;) {
    lv[a] = point % axes[a].literals.size();
    point /= axes[a].literals.size();
  }
  return lv;
}

std::vector<std::string> SweepSpec::overrides(std::size_t point) const {
  std::vector<std::string> ov;
  for (const auto& [k, v] : set) ov.push_back(k + "=" + v);
  const auto lv = levels(point);
  for (std::size_t a = 0; a < axes.size(); ++a) ov.push_back(axes[a].key + "=" + axes[a].literals[lv[a]]);
  return ov;
}

std::string SweepSpec::definition() const {
  std::ostringstream os;
  os << "[sweep]\nscene = " << string_literal(scene) << "\nsamples = " << samples << "\n";
  os << "\n[set]\n";
  for (const auto& [k, v] : set) os << string_literal(k) << " = " << v << "\n";
  os << "\n[grid]\n";
  for (const auto& a : axes) {
    os << string_literal(a.key) << " = [";
    for (std::size_t i = 0; i < a.literals.size(); ++i) os << (i ? ", " : "") << a.literals[i];
    os << "]\n";
  }
  return os.str();
}

// ---------------------------------------------------------------------------------------
// Plan: every task's scene, checked

namespace {

std::uint64_t fnv1a(std::uint64_t h, const std::string& s) {
  for (const unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string without_comment_lines(const std::string& toml) {
  std::istringstream is(toml);
  std::string line, out;
  while (std::getline(is, line))
    if (line.empty() || line[0] != '#') out += line + "\n";
  return out;
}

std::string point_text(const SweepSpec& sp, std::size_t point) {
  const auto lv = sp.levels(point);
  std::string s;
  for (std::size_t a = 0; a < sp.axes.size(); ++a)
    s += (a ? ", " : "") + sp.axes[a].key + " = " + sp.axes[a].literals[lv[a]];
  return s.empty() ? "the base scene" : s;
}

// A scene's error for a grid point, located in the sweep file where it can be: the
// override that failed ("--set KEY=..." starts the scene's message).
[[noreturn]] void point_error(const SweepSpec& sp, std::size_t point, const std::string& msg) {
  std::ostringstream loc;
  loc << sp.origin;
  for (std::size_t k = 0; k < sp.set.size(); ++k)
    if (msg.rfind("--set " + sp.set[k].first + "=", 0) == 0)
      loc << ":" << sp.set_lines[k] << ": [set] " << sp.set[k].first;
  for (const auto& a : sp.axes)
    if (msg.rfind("--set " + a.key + "=", 0) == 0) loc << ":" << a.line << ": [grid] " << a.key;
  throw InputError(loc.str() + ": grid point " + std::to_string(point) + " (" + point_text(sp, point) + "), scene " +
                   sp.scene_name + ": " + msg);
}

// Estimated particle-steps of a task: only orders the tasks (slowest first).
double estimate_cost(const Scene& sc, std::size_t particles) {
  const auto& pr = sc.protocol;
  const double n = static_cast<double>(std::max<std::size_t>(particles, 1));
  double steps = 0;
  const double relax = static_cast<double>(pr.max_relax_steps) / 4.0;
  if (pr.kind == Scene::Kind::Run) return n * static_cast<double>(sc.steps);
  if (pr.kind == Scene::Kind::Compact || pr.kind == Scene::Kind::PressureCurve) {
    double goal = 0.84;
    if (pr.kind == Scene::Kind::Compact && pr.phi_target > 0) goal = pr.phi_target;
    if (pr.kind == Scene::Kind::PressureCurve) goal = pr.phi_targets.back();
    const double phi0 = sc.phi > 0 ? sc.phi : 0.5;
    const double w_goal = sc.width * std::sqrt(std::min(1.0, phi0 / goal));
    const double jumps = std::max(0.0, (sc.width - w_goal) / pr.delta_w);
    steps += jumps * pr.delta_tau / sc.dt;
    if (pr.kind == Scene::Kind::PressureCurve)
      steps += relax * static_cast<double>(pr.phi_targets.size());
    else
      steps += relax * (pr.pressure_target > 0 ? 8.0 : 1.0);
  } else {
    steps += relax;
  }
  if (sc.biaxial.enabled) steps += relax * sc.biaxial.increments;
  return n * steps;
}

}  // namespace

SweepPlan plan_sweep(const SweepSpec& spec, bool force) {
  SweepPlan plan;
  plan.spec = spec;
  std::uint64_t h = fnv1a(14695981039346656037ull, spec.definition());
  for (std::size_t p = 0; p < spec.points(); ++p) {
    const auto ov = spec.overrides(p);
    Scene sc;
    try {
      sc = parse_scene(spec.scene_text, spec.scene_name, ov, spec.scene_dir);
    } catch (const InputError& e) {
      point_error(spec, p, e.what());
    }
    if (sc.protocol.samples > 1)
      point_error(spec, p,
                  "protocol.samples = " + std::to_string(sc.protocol.samples) +
                      ": each task of a sweep is one sample; give the number as sweep.samples instead");
    if (spec.samples > 1 && !sc.file.empty())
      point_error(spec, p,
                  "sweep.samples = " + std::to_string(spec.samples) +
                      " needs generated particles (particles.seed + sample), not particles.file");
    System sys;  // of sample 0: a particle file or placement that fails, fails here
    try {
      build_system(sc, sys);
    } catch (const InputError& e) {
      point_error(spec, p, e.what());
    }
    if (!force) {
      const SceneStability st = scene_stability(sc, sys, true);
      if (auto msg = dt_refusal(sc, st)) point_error(spec, p, *msg + " (--force runs anyway)");
    }
    std::string set_text;
    for (const auto& o : ov) set_text += (set_text.empty() ? "" : " ") + o;
    for (std::uint64_t s = 0; s < spec.samples; ++s) {
      TaskInfo t;
      t.index = plan.tasks.size();
      t.point = p;
      t.sample = s;
      t.scene = sc;
      if (sc.file.empty()) {
        t.scene.seed = sc.seed + s;
        t.seed = static_cast<std::int64_t>(t.scene.seed);
        t.set = set_text + (set_text.empty() ? "" : " ") + "particles.seed=" + std::to_string(t.scene.seed);
      } else {
        t.set = set_text;
      }
      t.cost = estimate_cost(t.scene, sys.p.n);
      h = fnv1a(h, without_comment_lines(t.scene.resolved_toml()));
      plan.max_particles = std::max(plan.max_particles, sys.p.n);
      plan.tasks.push_back(std::move(t));
    }
  }
  plan.identity = hash_hex(h);
  return plan;
}

// ---------------------------------------------------------------------------------------
// One task

namespace {

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

std::string task_checkpoint_dir(const std::string& out) { return out + ".tasks"; }

std::string TaskCheckpoints::path(std::size_t task) const {
  char name[32];
  std::snprintf(name, sizeof name, "%06zu.h5", task);
  return (fs::path(dir) / name).string();
}

namespace {

// What a task checkpoint carries besides the state of its run (Checkpointer::set_extra):
// whose it is, and what the runs that led to it did and took (/timing).
struct TaskMark {
  std::string identity;
  std::uint64_t task = 0, resumes = 0, checkpoints = 0;
  std::int64_t resumed_from = -1;
  double wall_seconds = 0, cpu_seconds = 0;
};

void io(Archive& a, TaskMark& m) {
  a.push("sweep_task");
  a.text("identity", m.identity);
  a.u64("task", m.task);
  a.u64("resumes", m.resumes);
  a.val("resumed_from", m.resumed_from);
  a.u64("checkpoints", m.checkpoints);
  a.f64("wall_seconds", m.wall_seconds);
  a.f64("cpu_seconds", m.cpu_seconds);
  a.pop();
}

void task_note(const TaskInfo& task, const std::string& what) {
  std::fprintf(stderr, "jamdem sweep: task %zu: %s\n", task.index, what.c_str());
}

// Loads the task's checkpoint (its .prev when it is refused) into sys, ts and bag (which a
// protocol resumes from) when there is one that belongs to this task: this sweep's
// identity, the task's index and resolved scene, this engine. False, with the reason on
// stderr when there was a checkpoint, to start the task over.
bool load_task_checkpoint(const TaskInfo& task, const TaskCheckpoints& ck, System& sys, TimeSeries& ts, Bag& bag,
                          TaskMark& mark, std::uint64_t& counter) {
  const std::string path = ck.path(task.index);
  if (!fs::exists(path) && !fs::exists(previous_checkpoint(path))) return false;
  std::string used = path;
  try {
    bag = read_checkpoint(path, &used);
    const CheckpointHeader h = checkpoint_header(bag);
    TaskMark m;
    Archive a(bag, true);
    io(a, m);  // absent: not the checkpoint of a sweep task
    if (m.identity != ck.identity)
      throw CheckpointError(used + " belongs to another sweep (identity " + m.identity + ", this one " + ck.identity +
                            ")");
    if (m.task != task.index) throw CheckpointError(used + " belongs to task " + std::to_string(m.task));
    if (h.engine != "jamdem " JAMDEM_VERSION)
      throw CheckpointError(used + " was written by " + h.engine + ", this is jamdem " JAMDEM_VERSION);
    if (without_comment_lines(h.scene_toml) != without_comment_lines(task.scene.resolved_toml()))
      throw CheckpointError(used + " holds another scene than the task's");
    io_run_state(a, sys, ts);
    mark = m;
    counter = h.counter;
  } catch (const CheckpointError& e) {
    task_note(task, std::string("checkpoint not used: ") + e.what() + "; the task starts over");
    sys = System();
    ts = TimeSeries();
    return false;
  }
  ++mark.resumes;
  mark.resumed_from = static_cast<std::int64_t>(counter);
  if (!ck.quiet)
    task_note(task, "resumes from its checkpoint " + used + " at step counter " + std::to_string(counter) +
                        " (resume " + std::to_string(mark.resumes) + ")");
  return true;
}

// One run of a task: from its checkpoint when resume finds one, else from the start.
// Throws CheckpointError (a checkpoint not written, or one that cannot be loaded).
TaskResult run_task_once(const TaskInfo& task, const std::string& backend_name, int threads, const GuardLimits& guards,
                         const TaskCheckpoints& ck, bool resume) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = thread_cpu_seconds();
  const Scene& sc = task.scene;
  TaskResult r;
  r.threads = threads;
  System sys;
  TaskMark mark;
  mark.identity = ck.identity;
  mark.task = task.index;
  std::unique_ptr<Checkpointer> cp;
  auto written = [&] { return mark.checkpoints + (cp ? cp->written() : 0); };
  auto wall = [&] {
    return mark.wall_seconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto cpu = [&] { return mark.cpu_seconds + (thread_cpu_seconds() - c0); };
  try {
    auto backend = make_backend(backend_name, threads);
    TimeSeries ts;
    Bag bag;
    std::uint64_t counter = 0;
    const bool resumed = resume && load_task_checkpoint(task, ck, sys, ts, bag, mark, counter);
    if (!resumed) build_system(sc, sys);
    r.n_particles = static_cast<std::int64_t>(sys.p.n);
    if (ck.writes()) {
      CheckpointOptions co;
      co.path = ck.path(task.index);
      co.every_steps = ck.every_steps;
      co.every_seconds = ck.every_seconds;
      co.halt_after = ck.halt_after;
      cp = std::make_unique<Checkpointer>(co, sc.resolved_toml(), backend->name());
      if (resumed) cp->resumed_at(counter);
      cp->set_extra([&](Archive& a) {
        TaskMark m = mark;
        m.checkpoints = written() + 1;
        m.wall_seconds = wall();
        m.cpu_seconds = cpu();
        io(a, m);
      });
    }
    RunGuard guard(guards, sc.sample_interval(), sc.steps);
    ProtocolResult pres;
    if (sc.protocol.kind == Scene::Kind::Run) {
      if (!resumed) {
        backend->rebuild(sys);
        if (auto f = guard.check(sys)) throw GuardStop(*f);
      }
      while (sys.step < sc.steps) {
        backend->step(sys);
        if (auto f = guard.check(sys)) throw GuardStop(*f);
        if (cp && cp->due(sys.step)) cp->save(sys.step, [&](Archive& a) { io_run_state(a, sys, ts); });
      }
      pres.steps_total = sc.steps;
      pres.relaxations = pres.relax_guard_hits = pres.relax_steps_total = 0;
    } else {
      pres =
          run_protocol(sc, sys, *backend, ts, sc.sample_interval(), false, &guard, cp.get(), resumed ? &bag : nullptr);
    }
    if (auto f = check_guards(sys, guards)) throw GuardStop(*f);
    fill_result(sc, pres, r);
    r.steps = static_cast<std::int64_t>(sys.step);
    r.steps_total = static_cast<std::int64_t>(pres.steps_total);
    r.state_hash = hash_hex(state_hash(sys));
    r.status = TaskStatus::Ok;
  } catch (const CheckpointHalt&) {  // the test hook: an interruption, the checkpoints kept
    r = TaskResult{};
    r.status = TaskStatus::Pending;
    r.message = "halted after " + std::to_string(ck.halt_after) + " checkpoints (test hook)";
    r.threads = threads;
  } catch (const CheckpointError&) {
    throw;
  } catch (const GuardStop& g) {
    r.status = TaskStatus::Failed;
    r.message = "guard (" + g.failure.kind + "): " + g.what();
  } catch (const std::exception& e) {
    r.status = TaskStatus::Failed;
    r.message = e.what();
  }
  if (r.status == TaskStatus::Failed) {  // keep only what says where it stopped
    TaskResult f;
    f.status = r.status;
    f.message = r.message;
    f.threads = r.threads;
    f.n_particles = r.n_particles;
    f.steps = static_cast<std::int64_t>(sys.step);
    r = std::move(f);
  }
  r.resumes = static_cast<std::int64_t>(mark.resumes);
  r.resumed_from = mark.resumed_from;
  r.checkpoints = static_cast<std::int64_t>(written());
  r.wall_seconds = wall();
  r.thread_cpu_seconds = cpu();
  return r;
}

}  // namespace

TaskResult run_task(const TaskInfo& task, const std::string& backend_name, int threads, const GuardLimits& guards,
                    const TaskCheckpoints& ck_in) {
  TaskCheckpoints ck = ck_in;
  bool resume = !ck.dir.empty();
  // Each retry turns off what failed, so this ends: writes after a write failure, the
  // resume after a checkpoint that passed its checks but could not be loaded.
  for (;;) {
    try {
      return run_task_once(task, backend_name, threads, guards, ck, resume);
    } catch (const CheckpointWriteError& e) {
      task_note(task, std::string(e.what()) +
                          "; the task goes on without writing checkpoints, from its last one if "
                          "there is one");
      ck.every_steps = 0;
      ck.every_seconds = 0;
    } catch (const CheckpointError& e) {
      task_note(task, std::string("checkpoint not used: ") + e.what() + "; the task starts over");
      resume = false;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Coordinator, workers

namespace sweep_detail {

Coordinator::Coordinator(SweepPlan plan, SweepResult res, const SweepOptions& opt, TaskCheckpoints ck)
    : plan_(std::move(plan)), res_(std::move(res)), opt_(opt), ck_(std::move(ck)) {
  remove_stale_checkpoints();
  for (std::size_t t = 0; t < res_.tasks.size(); ++t)
    if (res_.tasks[t].status == TaskStatus::Pending) {
      order_.push_back(t);
      cost_total_ += plan_.tasks[t].cost;
    }
  std::stable_sort(order_.begin(), order_.end(),
                   [&](std::size_t a, std::size_t b) { return plan_.tasks[a].cost > plan_.tasks[b].cost; });
  t0_ = last_report_ = std::chrono::steady_clock::now();
}

std::optional<std::size_t> Coordinator::next() {
  std::lock_guard<std::mutex> lk(mu_);
  if (stopped_ || handed_ == order_.size()) return std::nullopt;
  ++running_;
  return order_[handed_++];
}

bool Coordinator::stopped() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stopped_;
}

void Coordinator::complete(std::size_t task, TaskResult r) {
  std::lock_guard<std::mutex> lk(mu_);
  --running_;
  if (stopped_) return;                   // interrupted: a task in flight is lost, as it would be
  if (r.status == TaskStatus::Pending) {  // halted (halt_after_checkpoints): an interruption
    stopped_ = true;
    return;
  }
  cost_done_ += plan_.tasks[task].cost;
  if (r.steps_total > 0 && r.n_particles > 0)
    particle_steps_ += static_cast<double>(r.steps_total) * static_cast<double>(r.n_particles);
  res_.tasks[task] = std::move(r);
  ++recorded_;
  write_locked();
  if (!ck_.dir.empty()) remove_checkpoint(ck_.path(task));  // the result is on disk: no longer needed
  if (opt_.stop_after > 0 && recorded_ >= opt_.stop_after) stopped_ = true;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_report_ >= std::chrono::seconds(5)) progress_locked(false);
}

void Coordinator::tick() {
  std::lock_guard<std::mutex> lk(mu_);
  if (std::chrono::steady_clock::now() - last_report_ >= std::chrono::seconds(5)) progress_locked(false);
}

void Coordinator::finish() {
  std::lock_guard<std::mutex> lk(mu_);
  if (!written_) write_locked();
  std::error_code ec;
  if (!ck_.dir.empty() && fs::is_empty(ck_.dir, ec) && !ec) fs::remove(ck_.dir, ec);
  progress_locked(true);
}

// Checkpoints left beside tasks that are done (a kill between the result's write and the
// removal) and files of this naming beyond the sweep's tasks.
void Coordinator::remove_stale_checkpoints() {
  std::error_code ec;
  if (ck_.dir.empty() || !fs::is_directory(ck_.dir, ec)) return;
  std::vector<std::size_t> stale;
  for (const auto& e : fs::directory_iterator(ck_.dir, ec)) {
    const std::string name = e.path().filename().string();
    std::size_t task = 0;
    const auto [end, err] = std::from_chars(name.data(), name.data() + name.size(), task);
    if (err != std::errc() || end - name.data() < 6 || std::string(end).rfind(".h5", 0) != 0) continue;
    if (task >= res_.tasks.size() || res_.tasks[task].status != TaskStatus::Pending) stale.push_back(task);
  }
  for (const std::size_t t : stale) remove_checkpoint(ck_.path(t));
}

void Coordinator::write_locked() {
  if (opt_.out.empty()) return;
  write_sweep_h5(opt_.out, res_);
  written_ = true;
}

void Coordinator::progress_locked(bool final) {
  last_report_ = std::chrono::steady_clock::now();
  if (opt_.quiet) return;
  const double el = std::chrono::duration<double>(last_report_ - t0_).count();
  const std::size_t done = res_.done(), failed = res_.failed();
  std::string line = "jamdem sweep: " + std::to_string(done) + "/" + std::to_string(res_.tasks.size()) + " tasks";
  if (failed) line += " (" + std::to_string(failed) + " failed)";
  if (!final) line += ", " + std::to_string(running_) + " running";
  char b[96];
  std::snprintf(b, sizeof b, ", %.2f M particle-steps/s", el > 0 ? particle_steps_ / el / 1e6 : 0.0);
  line += b;
  if (final) {
    line += ", " + fmt_seconds(el);
    if (stopped_) line += " (stopped after " + std::to_string(recorded_) + " tasks)";
  } else {
    const double left = cost_total_ - cost_done_;
    line += ", ETA " + (cost_done_ > 0 ? fmt_seconds(el * left / cost_done_) : std::string("unknown"));
  }
  std::fprintf(stderr, "%s\n", line.c_str());
}

WorkerPool::WorkerPool(Coordinator& coord, int workers, int threads, const SweepOptions& opt,
                       const std::string& prefix) {
  for (int w = 0; w < workers; ++w)
    pool_.emplace_back([&coord, &opt, this, w, threads, prefix] {
      try {
        while (auto t = coord.next()) {
          TaskResult r = run_task(coord.plan().tasks[*t], opt.backend, threads, opt.guards, coord.checkpoints());
          r.worker = prefix + " " + std::to_string(w);
          coord.complete(*t, std::move(r));
        }
      } catch (...) {
        std::lock_guard<std::mutex> lk(error_mu_);
        if (!error_) error_ = std::current_exception();
      }
      ++finished_;
    });
}

WorkerPool::~WorkerPool() {
  for (auto& t : pool_)
    if (t.joinable()) t.join();
}

void WorkerPool::join() {
  for (auto& t : pool_)
    if (t.joinable()) t.join();
  if (error_) std::rethrow_exception(error_);
}

OutLock::OutLock(const std::string& out) {
  if (out.empty()) return;
  const std::string lock = out + ".lock";
  fd_ = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw InputError("cannot write next to the result file " + out + " (" + lock + ": " + std::strerror(errno) + ")");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(out + " is being written by another jamdem sweep (it holds " + lock +
                     "); wait for it or give another --out");
  }
}

OutLock::~OutLock() {
  if (fd_ < 0) return;
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

SweepResult initial_result(const SweepPlan& plan, const SweepOptions& opt) {
  SweepResult res;
  res.spec = plan.spec;
  res.identity = plan.identity;
  res.tasks.resize(plan.tasks.size());
  for (const TaskInfo& t : plan.tasks) {
    res.seeds.push_back(t.seed);
    res.sets.push_back(t.set);
  }
  if (opt.out.empty()) return res;
  std::error_code ec;
  fs::remove(opt.out + ".tmp", ec);  // a write cut short; the file itself is whole
  if (!fs::exists(opt.out)) return res;
  SweepResult old = read_sweep_h5(opt.out);
  if (old.identity != plan.identity) {
    const std::string a = old.spec.definition(), b = plan.spec.definition();
    std::string what;
    if (a == b) {
      what = "the definitions are the same, but the resolved scenes differ (the base scene " + plan.spec.scene_name +
             " or the engine's defaults changed since the file was written)";
    } else {
      std::istringstream ia(a), ib(b);
      std::string la, lb;
      for (int line = 1;; ++line) {
        const bool ga = static_cast<bool>(std::getline(ia, la)), gb = static_cast<bool>(std::getline(ib, lb));
        if (!ga) la = "(end)";
        if (!gb) lb = "(end)";
        if (la != lb || (!ga && !gb)) {
          what =
              "line " + std::to_string(line) + " of the definition: the file has `" + la + "`, this sweep `" + lb + "`";
          break;
        }
      }
    }
    throw InputError(opt.out + " holds a different sweep (identity " + old.identity + ", this one " + plan.identity +
                     "): " + what + "; give another --out or remove the file to start again");
  }
  for (std::size_t t = 0; t < res.tasks.size(); ++t) res.tasks[t] = std::move(old.tasks[t]);
  return res;
}

TaskCheckpoints checkpoint_pace(const SweepPlan& plan, const SweepOptions& opt) {
  TaskCheckpoints ck;
  ck.identity = plan.identity;
  ck.every_steps = opt.checkpoint_every_steps;
  ck.every_seconds = opt.checkpoint_every_seconds > 0 ? opt.checkpoint_every_seconds : 0;
  ck.halt_after = opt.halt_after_checkpoints;
  ck.quiet = opt.quiet;
  return ck;
}

TaskCheckpoints task_checkpoints(const SweepPlan& plan, const SweepOptions& opt) {
  TaskCheckpoints ck = checkpoint_pace(plan, opt);
  if (opt.out.empty()) return ck;
  ck.dir = fs::absolute(task_checkpoint_dir(opt.out)).lexically_normal().string();
  if (!ck.writes()) return ck;
  std::error_code ec;
  fs::create_directories(ck.dir, ec);
  if (ec || ::access(ck.dir.c_str(), W_OK | X_OK) != 0) {
    std::fprintf(stderr, "jamdem sweep: warning: cannot write task checkpoints in %s (%s): tasks run without them\n",
                 ck.dir.c_str(), ec ? ec.message().c_str() : std::strerror(errno));
    ck.every_steps = 0;
    ck.every_seconds = 0;
  }
  return ck;
}

void choose_workers(const SweepPlan& plan, std::size_t pending, const SweepOptions& opt, int& workers, int& threads) {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const bool large = plan.max_particles >= 50000;
  if (opt.workers > 0)
    workers = opt.workers;
  else if (large)
    workers = 1;
  else
    workers = std::max(1, std::min(cores, static_cast<int>(std::max<std::size_t>(pending, 1))));
  if (opt.threads > 0)
    threads = opt.threads;
  else if (large && opt.workers <= 0)
    threads = cores;
  else
    threads = std::max(1, cores / workers);
}

}  // namespace sweep_detail

SweepResult run_sweep(const SweepSpec& spec, const SweepOptions& opt) {
  SweepPlan plan = plan_sweep(spec, opt.force);
  const OutLock lock(opt.out);
  SweepResult res = initial_result(plan, opt);
  int workers = 1, threads = 1;
  const std::size_t pending = res.tasks.size() - res.done();
  choose_workers(plan, pending, opt, workers, threads);
  make_backend(opt.backend, threads);  // a bad backend or thread count: an error now, not per task
  TaskCheckpoints ck = task_checkpoints(plan, opt);
  Coordinator coord(std::move(plan), std::move(res), opt, std::move(ck));
  WorkerPool pool(coord, workers, threads, opt, "thread");
  while (pool.running()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    coord.tick();
  }
  pool.join();
  coord.finish();
  return coord.take();
}

// ---------------------------------------------------------------------------------------
// `jamdem sweep`

namespace {

int mpi_world_size_from_env() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"})
    if (const char* e = std::getenv(v)) return std::atoi(e);
  return 0;
}

}  // namespace

int sweep_command(const std::string& path, const SweepOptions& opt_in) {
  SweepOptions opt = opt_in;
  SweepResult res;
  try {
    const SweepSpec spec = load_sweep_file(path);
    if (opt.out.empty()) opt.out = fs::path(path).stem().string() + ".h5";
    if (mpi_world_size_from_env() > 0) {
#ifdef JAMDEM_HAVE_MPI
      return sweep_mpi_command(spec, opt);
#else
      if (mpi_world_size_from_env() > 1)
        throw InputError(
            "jamdem was built without MPI (install libopenmpi-dev and rebuild): under mpirun every "
            "rank would run the whole sweep; run `jamdem sweep` without mpirun");
#endif
    }
    res = run_sweep(spec, opt);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    // bad input (the sweep, a scene, a backend name) is 2; a failure while running is 3
    const bool input = dynamic_cast<const InputError*>(&e) || dynamic_cast<const std::invalid_argument*>(&e);
    return input ? 2 : 3;
  }
  return sweep_exit_status(res, opt);
}

namespace sweep_detail {
int sweep_exit_status(const SweepResult& res, const SweepOptions& opt) {
  const std::size_t done = res.done(), failed = res.failed();
  if (!opt.quiet) {
    std::printf("jamdem sweep: %s: %zu of %zu tasks done (%zu ok, %zu failed), identity %s\n", opt.out.c_str(), done,
                res.tasks.size(), done - failed, failed, res.identity.c_str());
    for (std::size_t t = 0; t < res.tasks.size(); ++t)
      if (res.tasks[t].status == TaskStatus::Failed)
        std::printf("  task %zu failed: %s\n", t, res.tasks[t].message.c_str());
  }
  if (done < res.tasks.size()) return code(Exit::Incomplete);
  return failed > 0 ? code(Exit::Failed) : code(Exit::Done);
}

}  // namespace sweep_detail

std::vector<std::size_t> pending_tasks(const SweepPlan& plan, const std::string& out) {
  SweepOptions so;
  so.out = out;
  const SweepResult r = sweep_detail::initial_result(plan, so);
  std::vector<std::size_t> todo;
  for (std::size_t t = 0; t < r.tasks.size(); ++t)
    if (r.tasks[t].status == TaskStatus::Pending) todo.push_back(t);
  return todo;
}

}  // namespace jamdem
