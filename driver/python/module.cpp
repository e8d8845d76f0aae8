// The Python module `jamdem` (docs/python.md): scenes, a simulation with its phases, the
// state as numpy arrays. Everything runs through the same library calls as `jamdem run`
// (scene parsing, build_system, the backends, run_protocol and its phases in
// driver/protocol/stages.hpp), so a script and the command line give the same bits.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "backends/backend.hpp"
#include "driver/base/build_info.hpp"
#include "driver/cli/run_report.hpp"
#include "driver/output/checkpoint.hpp"
#include "driver/output/hdf5_out.hpp"
#include "driver/output/snapshot.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/protocol/protocol_h5.hpp"
#include "driver/protocol/relaxed_quantities.hpp"
#include "driver/protocol/stages.hpp"
#include "driver/run/stop.hpp"
#include "driver/run/step_loop.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "kernels/measure.hpp"
#include "kernels/state_hash.hpp"

namespace py = pybind11;
using namespace jamdem;

namespace {

py::object g_scene_error, g_checkpoint_error, g_run_error;

// "ORIGIN:LINE: key 'K': REASON" (every scene error names its key so): where, key, reason.
void raise_scene_error(const std::string& what) {
  std::string where, key, reason = what;
  const std::size_t k = what.find("key '");
  if (k != std::string::npos) {
    const std::size_t e = what.find("': ", k + 5);
    if (e != std::string::npos) {
      key = what.substr(k + 5, e - k - 5);
      reason = what.substr(e + 3);
      where = k >= 2 ? what.substr(0, k - 2) : "";
    }
  }
  py::object err = g_scene_error(what);
  err.attr("where") = where;
  err.attr("key") = key;
  err.attr("reason") = reason;
  PyErr_SetObject(g_scene_error.ptr(), err.ptr());
}

// A long call on one simulation: the GIL released, and SIGINT asks the step loop to stop at
// its next step (driver/run/stop.hpp) instead of waiting for the call to end; Interrupted
// becomes KeyboardInterrupt. The Python handlers are put back afterwards. A simulation runs
// one call at a time: another thread's call on it meanwhile is refused.
template <class F>
auto long_call(std::atomic<bool>& busy, F&& f) {
  if (busy.exchange(true))
    throw std::runtime_error(
        "this simulation is running a call in another thread; use one thread per simulation "
        "(sim.copy() gives another)");
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, nullptr, &old_int);
  sigaction(SIGTERM, nullptr, &old_term);
  install_stop_handlers();
  struct Restore {
    std::atomic<bool>& busy;
    struct sigaction a, b;
    ~Restore() {
      sigaction(SIGINT, &a, nullptr);
      sigaction(SIGTERM, &b, nullptr);
      request_stop(0);
      busy = false;
    }
  } restore{busy, old_int, old_term};
  py::gil_scoped_release nogil;
  return f();
}

// The record of a Relaxed as a dict, under the names of the run's HDF5 datasets (every
// declared quantity of driver/protocol/relaxed_quantities.cpp). measurement_only: the
// quantities of the Measurement alone (a state that was not relaxed).
py::dict record(const Relaxed& r, bool measurement_only = false) {
  py::dict d;
  const auto* lo = reinterpret_cast<const char*>(&r.m);
  const auto* hi = lo + sizeof(Measurement);
  for (const auto& q : relaxed_quantities()) {
    if (!q.held_by(r) || std::strcmp(q.name, "hash") == 0) continue;  // state_hash below, in hex
    const FieldRef f = q.ref(r);
    const char* at = std::visit([](auto* p) { return reinterpret_cast<const char*>(p); }, f);
    if (measurement_only && (at < lo || at >= hi)) continue;
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double>)
            d[q.name] = *p;
          else if constexpr (std::is_same_v<T, bool>)
            d[q.name] = *p;
          else
            d[q.name] = static_cast<std::uint64_t>(*p);
        },
        f);
  }
  d["state_hash"] = hash_hex(r.hash);
  return d;
}

py::dict sample_dict(const CompactionSample& c) {
  py::dict d;
  d["jump"] = c.jump;
  d["step"] = c.step;
  d["time"] = c.time;
  d["width"] = c.width;
  d["height"] = c.height;
  d["phi"] = c.phi;
  d["pressure_wall"] = c.pressure_wall;
  return d;
}

py::dict biaxial_dict(const BiaxialPoint& b) {
  py::dict d = record(b.r);
  d["eps_yy"] = b.eps_yy;
  d["sigma_xx"] = b.sigma_xx;
  d["sigma_yy"] = b.sigma_yy;
  d["eps_xx_interior"] = b.eps_xx_interior;
  d["eps_yy_interior"] = b.eps_yy_interior;
  return d;
}

template <class T>
py::array_t<T> copy_of(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(T));
  return a;
}

// Copies of named float columns into d.
void put_columns(py::dict& d, std::initializer_list<std::pair<const char*, const std::vector<double>*>> columns) {
  for (const auto& [name, v] : columns) d[name] = copy_of(*v);
}

py::dict network_dict(const ContactNetwork& c) {
  py::dict d;
  d["i"] = copy_of(c.i);
  d["j"] = copy_of(c.j);
  put_columns(d, {{"fn", &c.fn}, {"ft", &c.ft}, {"ut", &c.ut}});
  std::vector<std::uint8_t> sl(c.sliding.begin(), c.sliding.end());
  d["sliding"] = copy_of(sl).attr("astype")("bool");
  return d;
}

// A simulation: the scene, its system, the backend and the phases (driver/protocol/stages.hpp).
struct Simulation {
  Scene scene;
  System sys;
  TimeSeries ts;
  std::string backend_name;
  int threads = 1;
  std::unique_ptr<Backend> backend;
  std::unique_ptr<Stages> stages;
  std::atomic<std::uint64_t> generation{0};  // grows at every call that steps or rebuilds (views go stale)
  std::atomic<bool> busy{false};             // a long call is running (long_call)

  Simulation(Scene sc, const std::string& b, int t, std::size_t parallel_min, bool build = true)
      : scene(std::move(sc)), backend_name(b), threads(t) {
    BackendOptions bo;
    bo.parallel_min = parallel_min;
    backend = make_backend(b, t, bo);
    scene.packings = Scene::Packings::None;  // the state is there to look at; run(out) keeps them
    if (build) {
      build_system(scene, sys);
      ts.add(sys.step, sys.time(), backend->observe(sys));
    }
    stages = std::make_unique<Stages>(scene, *backend, &ts);
  }

  // Before a call that steps: a write through a view may have changed the state, so the
  // prediction the last step made ahead is not taken over (the predictor pass gives the same
  // bits when nothing was written).
  void before_steps() {
    sys.integ.drop_prediction();
    ++generation;
  }
};

// Refuses to look at or change a simulation while another thread's long call steps it.
void check_idle(const Simulation& s) {
  if (s.busy) throw std::runtime_error("this simulation is running a call in another thread");
}

// Views of the engine's arrays in storage order (slot k; p.id[k] is its particle), valid
// until the next call that steps the simulation: the engine exchanges its buffers then.
py::array view_of(Simulation& sim, AlignedVector<double>& a, bool writable, py::handle owner) {
  py::array_t<double> v({static_cast<py::ssize_t>(sim.sys.p.n)}, {static_cast<py::ssize_t>(sizeof(double))}, a.data(),
                        owner);
  if (!writable) v.attr("flags").attr("writeable") = false;
  return v;
}

py::dict views(py::object self) {
  Simulation& sim = self.cast<Simulation&>();
  check_idle(sim);
  Particles& p = sim.sys.p;
  py::dict d;
  d["x"] = view_of(sim, p.x, true, self);
  d["y"] = view_of(sim, p.y, true, self);
  d["vx"] = view_of(sim, p.vx, true, self);
  d["vy"] = view_of(sim, p.vy, true, self);
  d["theta"] = view_of(sim, p.theta, true, self);
  d["omega"] = view_of(sim, p.omega, true, self);
  d["fx"] = view_of(sim, p.fx, false, self);
  d["fy"] = view_of(sim, p.fy, false, self);
  d["diameter"] = view_of(sim, p.diameter, false, self);
  if (p.tq.size() >= p.n) d["torque"] = view_of(sim, p.tq, false, self);
  py::array_t<std::uint32_t> id({static_cast<py::ssize_t>(p.n)}, {static_cast<py::ssize_t>(sizeof(std::uint32_t))},
                                p.id.data(), self);
  id.attr("flags").attr("writeable") = false;
  d["id"] = id;
  d["generation"] = sim.generation.load();
  return d;
}

py::dict state_copy(Simulation& sim) {
  check_idle(sim);
  const Snapshot s = take_snapshot(sim.sys, sim.scene.measure.rattler_min_contacts);
  py::dict d;
  d["id"] = copy_of(s.id);
  put_columns(d, {{"x", &s.x},
                  {"y", &s.y},
                  {"vx", &s.vx},
                  {"vy", &s.vy},
                  {"theta", &s.theta},
                  {"omega", &s.omega},
                  {"diameter", &s.diameter},
                  {"fx", &s.fx},
                  {"fy", &s.fy},
                  {"torque", &s.torque}});
  std::vector<std::uint8_t> rat(s.rattler.begin(), s.rattler.end());
  d["rattler"] = copy_of(rat).attr("astype")("bool");
  d["box"] = py::make_tuple(s.box[0], s.box[1], s.box[2], s.box[3]);
  d["step"] = s.step;
  d["time"] = s.time;
  d["state_hash"] = s.hash;
  return d;
}

py::dict results_dict(const Simulation& sim) {
  const ProtocolResult& r = sim.stages->results();
  py::dict d;
  py::list comp, bx;
  for (const auto& c : r.compaction) comp.append(sample_dict(c));
  for (const auto& b : r.biaxial) bx.append(biaxial_dict(b));
  d["compaction"] = comp;
  d["biaxial"] = bx;
  if (r.has_final) d["final"] = record(r.final);
  d["E"] = r.E;
  d["nu"] = r.nu;
  d["relaxations"] = r.relaxations;
  d["relax_guard_hits"] = r.relax_guard_hits;
  d["steps_total"] = r.steps_total;
  return d;
}

py::dict series_dict(const TimeSeries& ts) {
  py::dict d;
  d["step"] = copy_of(ts.step);
  put_columns(d, {{"time", &ts.time},
                  {"kinetic_energy", &ts.kinetic_energy},
                  {"potential_energy", &ts.potential_energy},
                  {"pressure_wall", &ts.pressure_wall}});
  d["n_contacts"] = copy_of(ts.n_contacts);
  return d;
}

py::dict observe_dict(Simulation& sim) {
  check_idle(sim);
  const Observables o = sim.backend->observe(sim.sys);
  py::dict d;
  d["kinetic_energy"] = o.kinetic_energy;
  d["ke_translational"] = o.ke_translational;
  d["ke_rotational"] = o.ke_rotational;
  d["potential_energy"] = o.potential_energy;
  d["n_pair_contacts"] = o.n_pair_contacts;
  d["n_wall_contacts"] = o.n_wall_contacts;
  d["wall_pressure"] = py::make_tuple(o.wall_pressure[0], o.wall_pressure[1], o.wall_pressure[2], o.wall_pressure[3]);
  d["pressure_wall"] = o.pressure_wall;
  return d;
}

// The scene's whole protocol (what `jamdem run` does with it) from the current state; the
// summary as `jamdem run --json` prints it. out: the run's HDF5 file as `jamdem run --out`
// writes it (every measured packing kept, as there).
std::string run_whole(Simulation& sim, const std::string& out, bool progress) {
  sim.before_steps();
  Scene& sc = sim.scene;
  System& s = sim.sys;
  Backend& b = *sim.backend;
  sc.packings = out.empty() ? Scene::Packings::None : Scene::Packings::All;
  const Observables first = b.observe(s);
  const auto t0 = std::chrono::steady_clock::now();
  ProtocolResult pres;
  const bool is_run = sc.protocol.kind == Scene::Kind::Run;
  std::uint64_t steps_all = 0;
  if (is_run) {
    b.rebuild(s);  // as a plain `jamdem run` (same bits)
    StepHooks h;
    h.series = &sim.ts;
    h.sample_every = sc.sample_interval();
    h.last_step = sc.steps;
    h.dt = sc.dt;
    h.progress = progress;
    StepLoop loop(b, std::move(h), s.step);
    if (progress) loop.set_reporter(run_progress(loop, s.step, sc.steps));
    const std::uint64_t from = s.step;
    loop.run_until(s, sc.steps);
    steps_all = s.step - from;
  } else {
    pres = run_protocol(sc, s, b, sim.ts, sc.sample_interval(), progress);
    steps_all = pres.steps_total;
  }
  sc.packings = Scene::Packings::None;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Observables obs = b.observe(s);
  if (sim.ts.step.empty() || sim.ts.step.back() != s.step) sim.ts.add(s.step, s.time(), obs);
  const double psps = wall > 0 ? static_cast<double>(steps_all) * static_cast<double>(s.p.n) / wall : 0.0;
  const std::string hash = hash_hex(state_hash(s));
  const RunReport report{
      sc, s, b, obs, pres, is_run, is_run ? steps_all : s.step, steps_all, first.kinetic_energy, wall, psps, hash};
  const std::string json = run_summary_json(report);
  if (!out.empty())
    write_run_h5(
        out, sc, s, sim.ts, json, is_run ? ExtraGroups{} : [&](hid_t f) { write_protocol_h5(f, sc, pres); });
  return json;
}

// Checkpoints of a simulation: the run's state (system, time series) and the phases' state,
// in the checkpoint format of docs/checkpoint.md (kind "run"; resumed from Python).
void save_checkpoint(Simulation& sim, const std::string& path) {
  check_idle(sim);
  Checkpointer cp(CheckpointOptions{path, 0, 0}, sim.scene.resolved_toml(), sim.backend->name());
  cp.save(sim.stages->steps_run(), [&](Archive& a) {
    io_run_state(a, sim.sys, sim.ts);
    a.push(kPythonStagesGroup);
    sim.stages->io(a);
    a.pop();
  });
}

std::unique_ptr<Simulation> load_checkpoint(const std::string& path, const std::string& backend, int threads,
                                            std::size_t parallel_min) {
  Bag bag = read_checkpoint(path);
  const CheckpointHeader h = checkpoint_header(bag);
  Scene sc = parse_scene(h.scene_toml, "the scene of checkpoint " + path, {});
  auto sim = std::make_unique<Simulation>(sc, backend, threads, parallel_min, false);
  Archive a(bag, true);
  io_run_state(a, sim->sys, sim->ts);
  sim->stages = std::make_unique<Stages>(sim->scene, *sim->backend, &sim->ts, h.counter);
  if (bag.entries.count("python_stages/stage")) {
    a.push(kPythonStagesGroup);
    sim->stages->io(a);
    a.pop();
  }
  return sim;
}

std::unique_ptr<Simulation> copy_sim(const Simulation& o, const std::string& backend, int threads,
                                     std::size_t parallel_min) {
  check_idle(o);
  auto sim = std::make_unique<Simulation>(o.scene, backend.empty() ? o.backend_name : backend,
                                          threads > 0 ? threads : o.threads, parallel_min, false);
  sim->sys = o.sys;
  sim->ts = o.ts;
  sim->stages = std::make_unique<Stages>(sim->scene, *sim->backend, &sim->ts, o.stages->steps_run());
  sim->stages->copy_from(*o.stages);
  return sim;
}

}  // namespace

PYBIND11_MODULE(_jamdem, m) {
  m.doc() = "jamdem: a discrete-element engine for 2D frictional disk packings (docs/python.md)";
  m.attr("__version__") = JAMDEM_VERSION;
  m.attr("engine_commit") = engine_commit();
  m.attr("default_scene_toml") = std::string(kDefaultScene);

  g_scene_error = py::reinterpret_borrow<py::object>(PyErr_NewExceptionWithDoc(
      "jamdem.SceneError", "A scene that cannot be used: .where (file and line), .key (section.key) and .reason",
      PyExc_ValueError, nullptr));
  g_checkpoint_error = py::reinterpret_borrow<py::object>(PyErr_NewExceptionWithDoc(
      "jamdem.CheckpointError", "A checkpoint that cannot be read, resumed or written", PyExc_RuntimeError, nullptr));
  g_run_error = py::reinterpret_borrow<py::object>(PyErr_NewExceptionWithDoc(
      "jamdem.RunError", "The work began and failed (a guard, a non-finite state, phi_max passed)", PyExc_RuntimeError,
      nullptr));
  m.attr("SceneError") = g_scene_error;
  m.attr("CheckpointError") = g_checkpoint_error;
  m.attr("RunError") = g_run_error;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      raise_scene_error(e.what());
    } catch (const CheckpointError& e) {
      PyErr_SetString(g_checkpoint_error.ptr(), e.what());
    } catch (const Interrupted& e) {
      PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
    } catch (const Error& e) {
      PyErr_SetString(g_run_error.ptr(), e.what());
    }
  });

  m.def("backends", [] {
    py::list l;
    for (const auto& b : list_backends()) {
      py::dict d;
      d["name"] = b.name;
      d["compiled"] = b.compiled;
      d["runs"] = b.runs;
      d["note"] = b.note;
      l.append(d);
    }
    return l;
  });

  py::class_<Scene>(m, "Scene", "A validated scene (docs/scenes.md lists every key)")
      .def_static(
          "from_file",
          [](const std::string& path, const std::vector<std::string>& set) { return load_scene_file(path, set); },
          py::arg("path"), py::arg("set") = std::vector<std::string>{},
          "A scene file; set: overrides as `jamdem run --set` takes them (\"section.key=value\")")
      .def_static(
          "from_toml",
          [](const std::string& text, const std::vector<std::string>& set, const std::string& name,
             const std::string& base_dir) { return parse_scene(text, name, set, base_dir); },
          py::arg("text"), py::arg("set") = std::vector<std::string>{}, py::arg("name") = "<string>",
          py::arg("base_dir") = ".", "A scene from TOML text; name is what errors call it")
      .def_static(
          "default", [](const std::vector<std::string>& set) { return load_scene_or_default("", set); },
          py::arg("set") = std::vector<std::string>{}, "The embedded default scene of `jamdem run`")
      .def_property_readonly("toml", &Scene::resolved_toml, "The scene with every default filled in, as TOML")
      .def_property_readonly("origin", [](const Scene& s) { return s.origin; })
      .def_property_readonly("count", [](const Scene& s) { return s.count; })
      .def_property_readonly("width", [](const Scene& s) { return s.width; })
      .def_property_readonly("height", [](const Scene& s) { return s.height; })
      .def_property_readonly("dt", [](const Scene& s) { return s.dt; })
      .def_property_readonly("kind", [](const Scene& s) { return kind_name(s.protocol.kind); })
      .def("__repr__", [](const Scene& s) {
        return "<jamdem.Scene " + s.origin + ": " + kind_name(s.protocol.kind) + ", " + std::to_string(s.count) +
               " disks>";
      });

  py::class_<Simulation>(m, "_Simulation")
      .def(py::init([](const Scene& sc, const std::string& backend, int threads, std::size_t parallel_min) {
             return std::make_unique<Simulation>(sc, backend, threads, parallel_min);
           }),
           py::arg("scene"), py::arg("backend") = "auto", py::arg("threads") = 1,
           py::arg("parallel_min") = BackendOptions{}.parallel_min)
      .def(
          "step",
          [](Simulation& s, std::uint64_t n) {
            long_call(s.busy, [&] {
              s.before_steps();
              s.stages->steps(s.sys, n);
            });
          },
          py::arg("n") = 1)
      .def("jump",
           [](Simulation& s) {
             return sample_dict(long_call(s.busy, [&] {
               s.before_steps();
               return s.stages->jump(s.sys);
             }));
           })
      .def("relax",
           [](Simulation& s) {
             return record(long_call(s.busy, [&] {
               s.before_steps();
               return s.stages->relax(s.sys);
             }));
           })
      .def("biaxial_increment",
           [](Simulation& s) {
             return biaxial_dict(long_call(s.busy, [&] {
               s.before_steps();
               return s.stages->biaxial_increment(s.sys);
             }));
           })
      .def("deform",
           [](Simulation& s, double sx, double sy) {
             check_idle(s);
             if (!(sx > 0) || !(sy > 0)) throw py::value_error("deform: the factors must be positive");
             ++s.generation;
             affine_jump(s.sys, sx, sy);
           })
      .def("measure",
           [](Simulation& s) {
             check_idle(s);
             Relaxed r;
             r.m = measure(s.sys, s.scene.measure);
             r.hash = state_hash(s.sys);
             return record(r, true);
           })
      .def("observe", &observe_dict)
      .def(
          "run",
          [](Simulation& s, const std::string& out, bool progress) {
            const std::string json = long_call(s.busy, [&] { return run_whole(s, out, progress); });
            return json;
          },
          py::arg("out") = "", py::arg("progress") = false)
      .def("restart_integrator",
           [](Simulation& s) {
             check_idle(s);
             s.sys.integ.restart();
           })
      .def(
          "copy",
          [](const Simulation& s, const std::string& backend, int threads, std::size_t parallel_min) {
            return copy_sim(s, backend, threads, parallel_min);
          },
          py::arg("backend") = "", py::arg("threads") = 0, py::arg("parallel_min") = BackendOptions{}.parallel_min)
      .def("checkpoint", &save_checkpoint, py::arg("path"))
      .def_static("resume", &load_checkpoint, py::arg("path"), py::arg("backend") = "auto", py::arg("threads") = 1,
                  py::arg("parallel_min") = BackendOptions{}.parallel_min)
      .def("views", &views)
      .def("state", &state_copy)
      .def("contacts",
           [](Simulation& s) {
             check_idle(s);
             return network_dict(contact_network(s.sys));
           })
      .def("results", &results_dict)
      .def("time_series", [](const Simulation& s) { return series_dict(s.ts); })
      .def_property_readonly("state_hash",
                             [](const Simulation& s) {
                               check_idle(s);
                               return hash_hex(state_hash(s.sys));
                             })
      .def_property_readonly("scene", [](const Simulation& s) { return s.scene; })
      .def_property_readonly("n", [](const Simulation& s) { return s.sys.p.n; })
      .def_property_readonly("step_count", [](const Simulation& s) { return s.sys.step; })
      .def_property_readonly("time", [](const Simulation& s) { return s.sys.time(); })
      .def_property_readonly("steps_run", [](const Simulation& s) { return s.stages->steps_run(); })
      .def_property_readonly("generation", [](const Simulation& s) { return s.generation.load(); })
      .def_property_readonly("backend", [](const Simulation& s) { return s.backend->name(); })
      .def_property_readonly("threads", [](const Simulation& s) { return s.backend->threads(); })
      .def_property_readonly("box", [](const Simulation& s) {
        return py::make_tuple(s.sys.box.xlo, s.sys.box.xhi, s.sys.box.ylo, s.sys.box.yhi);
      });
}
