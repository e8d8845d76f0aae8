#include "driver/hdf5_out.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <stdexcept>

#include "driver/protocol.hpp"
#include "kernels/state_hash.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

namespace {

constexpr int kSchemaVersion = 2;

struct H5Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

hid_t check(hid_t id, const char* what) {
  if (id < 0) throw H5Error(std::string("HDF5: cannot ") + what);
  return id;
}

template <class T>
hid_t h5type();
template <>
hid_t h5type<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t h5type<std::uint32_t>() { return H5T_NATIVE_UINT32; }
template <>
hid_t h5type<std::uint64_t>() { return H5T_NATIVE_UINT64; }
template <>
hid_t h5type<std::int64_t>() { return H5T_NATIVE_INT64; }

template <class T>
void write_vec(hid_t loc, const char* name, const std::vector<T>& v) {
  const hsize_t dims[1] = {v.size()};
  const hid_t space = check(H5Screate_simple(1, dims, nullptr), "create a dataspace");
  const hid_t ds = check(H5Dcreate2(loc, name, h5type<T>(), space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                         "create a dataset");
  if (!v.empty() && H5Dwrite(ds, h5type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw H5Error(std::string("HDF5: cannot write ") + name);
  H5Dclose(ds);
  H5Sclose(space);
}

void write_string_attr(hid_t loc, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = check(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT), "create an attribute");
  const char* p = value.c_str();
  H5Awrite(a, type, &p);
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
}

template <class T>
void write_scalar_attr(hid_t loc, const char* name, T value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = check(H5Acreate2(loc, name, h5type<T>(), space, H5P_DEFAULT, H5P_DEFAULT), "create an attribute");
  H5Awrite(a, h5type<T>(), &value);
  H5Aclose(a);
  H5Sclose(space);
}

void write_string_dataset(hid_t loc, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t ds = check(H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "create a dataset");
  const char* p = value.c_str();
  H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
  H5Dclose(ds);
  H5Sclose(space);
  H5Tclose(type);
}

hid_t group(hid_t f, const char* name) {
  return check(H5Gcreate2(f, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "create a group");
}

// rows x cols, row-major.
void write_mat(hid_t loc, const char* name, std::size_t rows, std::size_t cols, const std::vector<double>& v) {
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = check(H5Screate_simple(2, dims, nullptr), "create a dataspace");
  const hid_t ds = check(H5Dcreate2(loc, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                         "create a dataset");
  if (!v.empty() && H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw H5Error(std::string("HDF5: cannot write ") + name);
  H5Dclose(ds);
  H5Sclose(space);
}

// One entry per relaxed, measured state: the arrays of docs/hdf5.md ("measurement arrays").
void write_relaxed(hid_t g, const std::vector<const Relaxed*>& rs) {
  const std::size_t n = rs.size();
  auto col = [&](auto get) {
    std::vector<double> v;
    for (const Relaxed* r : rs) v.push_back(get(*r));
    return v;
  };
  auto ucol = [&](auto get) {
    std::vector<std::uint64_t> v;
    for (const Relaxed* r : rs) v.push_back(get(*r));
    return v;
  };
  write_vec(g, "phi", col([](const Relaxed& r) { return r.m.phi; }));
  write_vec(g, "pressure", col([](const Relaxed& r) { return r.pressure; }));
  write_vec(g, "pressure_wall", col([](const Relaxed& r) { return r.m.pressure_wall; }));
  std::vector<double> wp, sig, win;
  for (const Relaxed* r : rs) {
    wp.insert(wp.end(), r->m.wall_pressure.begin(), r->m.wall_pressure.end());
    sig.insert(sig.end(), {r->m.sigma_xx, r->m.sigma_xy, r->m.sigma_yx, r->m.sigma_yy});
    win.insert(win.end(), {r->m.window.xlo, r->m.window.xhi, r->m.window.ylo, r->m.window.yhi});
  }
  write_mat(g, "wall_pressure", n, kNumWalls, wp);
  write_mat(g, "stress_virial", n, 4, sig);
  write_mat(g, "window", n, 4, win);
  write_vec(g, "pressure_virial", col([](const Relaxed& r) { return r.m.pressure_virial; }));
  write_vec(g, "z", col([](const Relaxed& r) { return r.m.z; }));
  write_vec(g, "z_no_rattlers", col([](const Relaxed& r) { return r.m.z_no_rattlers; }));
  write_vec(g, "rattler_fraction", col([](const Relaxed& r) { return r.m.rattler_fraction; }));
  write_vec(g, "psi6", col([](const Relaxed& r) { return r.m.psi6; }));
  write_vec(g, "n_contacts", ucol([](const Relaxed& r) { return r.m.n_contacts; }));
  write_vec(g, "n_wall_contacts", ucol([](const Relaxed& r) { return r.m.n_wall_contacts; }));
  write_vec(g, "kinetic_energy", col([](const Relaxed& r) { return r.m.kinetic_energy; }));
  write_vec(g, "time", col([](const Relaxed& r) { return r.m.time; }));
  write_vec(g, "step", ucol([](const Relaxed& r) { return r.m.step; }));
  write_vec(g, "relax_steps", ucol([](const Relaxed& r) { return r.relax.steps; }));
  write_vec(g, "static", ucol([](const Relaxed& r) -> std::uint64_t { return r.relax.reached ? 1 : 0; }));
  write_vec(g, "pressure_drift", col([](const Relaxed& r) { return r.relax.pressure_drift; }));
}

void write_protocol(hid_t f, const Scene& scene, const ProtocolResult& r) {
  write_string_attr(f, "protocol", kind_name(scene.protocol.kind));
  if (r.has_final) {
    const hid_t g = group(f, "measurements");
    write_relaxed(g, {&r.final});
    H5Gclose(g);
  }
  if (!r.compaction.empty()) {
    const hid_t g = group(f, "compaction");
    std::vector<std::uint64_t> jump, step;
    std::vector<double> time, width, height, phi, p;
    for (const auto& c : r.compaction) {
      jump.push_back(c.jump);
      step.push_back(c.step);
      time.push_back(c.time);
      width.push_back(c.width);
      height.push_back(c.height);
      phi.push_back(c.phi);
      p.push_back(c.pressure_wall);
    }
    write_vec(g, "jump", jump);
    write_vec(g, "step", step);
    write_vec(g, "time", time);
    write_vec(g, "width", width);
    write_vec(g, "height", height);
    write_vec(g, "phi", phi);
    write_vec(g, "pressure_wall_dynamic", p);
    write_scalar_attr<double>(g, "strain_rate", scene.protocol.strain_rate);
    write_scalar_attr<double>(g, "delta_tau", scene.protocol.delta_tau);
    write_scalar_attr<double>(g, "delta_w", scene.protocol.delta_w);
    H5Gclose(g);
  }
  // A group of relaxed states with the jump each was forked at: `jump` and the
  // measurement arrays; returns the open group for the caller's own datasets.
  auto forks = [&](const char* name, const auto& items) {
    const hid_t g = group(f, name);
    std::vector<std::uint64_t> jump;
    std::vector<const Relaxed*> rs;
    for (const auto& it : items) {
      jump.push_back(it.jump);
      rs.push_back(&it.r);
    }
    write_vec(g, "jump", jump);
    write_relaxed(g, rs);
    return g;
  };
  if (!r.probes.empty()) {
    const hid_t g = forks("probes", r.probes);
    write_scalar_attr<double>(g, "pressure_target", scene.protocol.pressure_target);
    write_scalar_attr<std::int64_t>(g, "bracketed", r.pressure_bracketed ? 1 : 0);
    H5Gclose(g);
  }
  if (!r.curve.empty()) {
    const hid_t g = forks("pressure_curve", r.curve);
    std::vector<double> target;
    std::vector<std::uint64_t> sample;
    for (const auto& c : r.curve) {
      target.push_back(c.phi_target);
      sample.push_back(c.sample);
    }
    write_vec(g, "phi_target", target);
    write_vec(g, "sample", sample);
    std::vector<double> fit, fit_err, thr, thr_err;
    for (const auto& q : r.phi_c_samples) {
      fit.push_back(q.fit);
      fit_err.push_back(q.fit_error);
      thr.push_back(q.threshold);
      thr_err.push_back(q.threshold_error);
    }
    write_vec(g, "phi_c_fit_per_sample", fit);
    write_vec(g, "phi_c_fit_error_per_sample", fit_err);
    write_vec(g, "phi_c_threshold_per_sample", thr);
    write_vec(g, "phi_c_threshold_error_per_sample", thr_err);
    write_scalar_attr<std::int64_t>(g, "samples", static_cast<std::int64_t>(r.phi_c_samples.size()));
    write_scalar_attr<double>(g, "phi_c_fit", r.phi_c.fit);
    write_scalar_attr<double>(g, "phi_c_fit_error", r.phi_c.fit_error);
    write_scalar_attr<std::int64_t>(g, "phi_c_fit_points", static_cast<std::int64_t>(r.phi_c.fit_points));
    write_scalar_attr<double>(g, "phi_c_fit_slope", r.phi_c.slope);
    write_scalar_attr<double>(g, "phi_c_threshold", r.phi_c.threshold);
    write_scalar_attr<double>(g, "phi_c_threshold_error", r.phi_c.threshold_error);
    write_scalar_attr<double>(g, "threshold_pressure", scene.protocol.phi_c_threshold);
    write_scalar_attr<double>(g, "fit_max_pressure", scene.protocol.phi_c_fit_max_pressure);
    H5Gclose(g);
  }
  if (!r.biaxial.empty()) {
    const hid_t g = group(f, "biaxial");
    std::vector<double> eps, sxx, syy, exx_in, eyy_in;
    std::vector<const Relaxed*> rs;
    for (const auto& b : r.biaxial) {
      exx_in.push_back(b.eps_xx_interior);
      eyy_in.push_back(b.eps_yy_interior);
      eps.push_back(b.eps_yy);
      sxx.push_back(b.sigma_xx);
      syy.push_back(b.sigma_yy);
      rs.push_back(&b.r);
    }
    write_vec(g, "eps_yy", eps);
    write_vec(g, "sigma_xx", sxx);
    write_vec(g, "sigma_yy", syy);
    write_vec(g, "eps_xx_interior", exx_in);
    write_vec(g, "eps_yy_interior", eyy_in);
    write_relaxed(g, rs);
    write_scalar_attr<double>(g, "E", r.E);
    write_scalar_attr<double>(g, "nu", r.nu);
    write_string_attr(g, "stress", scene.biaxial.virial_stress ? "virial" : "wall");
    write_string_attr(g, "strain_measure", scene.biaxial.interior_strain ? "interior" : "box");
    H5Gclose(g);
  }
}

void write_contents(hid_t f, const Scene& scene, const System& s, const TimeSeries& ts,
                    const std::string& summary_json, const ProtocolResult* protocol) {
  write_scalar_attr<std::int64_t>(f, "schema_version", kSchemaVersion);
  write_string_attr(f, "engine", "jamdem " JAMDEM_VERSION);
  write_string_attr(f, "summary", summary_json);
  write_string_dataset(f, "scene", scene.resolved_toml());

  // /state in id order
  const Particles& p = s.p;
  std::vector<std::uint32_t> order(p.n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return p.id[a] < p.id[b]; });
  auto pick = [&](const AlignedVector<double>& a) {
    std::vector<double> v(p.n);
    for (std::size_t k = 0; k < p.n; ++k) v[k] = a[order[k]];
    return v;
  };
  {
    const hid_t g = group(f, "state");
    std::vector<std::uint32_t> ids(p.n);
    for (std::size_t k = 0; k < p.n; ++k) ids[k] = p.id[order[k]];
    write_vec(g, "id", ids);
    write_vec(g, "x", pick(p.x));
    write_vec(g, "y", pick(p.y));
    write_vec(g, "vx", pick(p.vx));
    write_vec(g, "vy", pick(p.vy));
    write_vec(g, "theta", pick(p.theta));
    write_vec(g, "omega", pick(p.omega));
    write_vec(g, "diameter", pick(p.diameter));
    write_vec(g, "box", std::vector<double>{s.box.xlo, s.box.xhi, s.box.ylo, s.box.yhi});
    write_scalar_attr<std::uint64_t>(g, "step", s.step);
    write_scalar_attr<double>(g, "time", s.time());
    write_string_attr(g, "state_hash", hash_hex(state_hash(s)));
    H5Gclose(g);
  }
  // /contacts at the final state; the wall partner j is -1 - wall (left, right, bottom, top)
  {
    std::vector<std::int64_t> ci, cj;
    std::vector<double> fn, ft, ut;
    LawResult<double> r;  // dt = 0: the forces implied by the stored u^t
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      if (!kernels::observe_pair(s, k, r)) continue;
      ci.push_back(p.id[s.nl.i[k]]);
      cj.push_back(p.id[s.nl.j[k]]);
      fn.push_back(r.fn);
      ft.push_back(r.ft);
      ut.push_back(s.variant.friction ? s.nl.ut[k] : 0.0);
    }
    for (std::size_t i = 0; i < p.n; ++i)
      for (int w = 0; w < kNumWalls; ++w) {
        if (!kernels::observe_wall(s, i, w, r)) continue;
        ci.push_back(p.id[i]);
        cj.push_back(-1 - w);
        fn.push_back(r.fn);
        ft.push_back(r.ft);
        ut.push_back(s.variant.friction ? s.wall.ut[w][i] : 0.0);
      }
    const hid_t g = group(f, "contacts");
    write_vec(g, "i", ci);
    write_vec(g, "j", cj);
    write_vec(g, "fn", fn);
    write_vec(g, "ft", ft);
    write_vec(g, "ut", ut);
    H5Gclose(g);
  }
  {
    const hid_t g = group(f, "timeseries");
    write_vec(g, "step", ts.step);
    write_vec(g, "time", ts.time);
    write_vec(g, "kinetic_energy", ts.kinetic_energy);
    write_vec(g, "potential_energy", ts.potential_energy);
    write_vec(g, "n_contacts", ts.n_contacts);
    write_vec(g, "pressure_wall", ts.pressure_wall);
    H5Gclose(g);
  }
  if (protocol) write_protocol(f, scene, *protocol);
  write_string_attr(f, "status", "complete");
}

}  // namespace

void write_run_h5(const std::string& path, const Scene& scene, const System& s,
                  const TimeSeries& ts, const std::string& summary_json, const ProtocolResult* protocol) {
  const std::string tmp = path + ".partial";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
  const hid_t f = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(path + ": cannot create the output file (directory missing or not writable?)");
  try {
    write_contents(f, scene, s, ts, summary_json, protocol);
  } catch (...) {
    H5Fclose(f);
    std::remove(tmp.c_str());
    throw;
  }
  if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0 || H5Fclose(f) < 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot finish writing the output file (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the finished output into place: " + ec.message());
  }
}

}  // namespace jamdem
