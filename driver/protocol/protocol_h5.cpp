#include "driver/protocol/protocol_h5.hpp"

#include <string>
#include <vector>

#include "driver/base/h5.hpp"
#include "driver/protocol/relaxed_quantities.hpp"

namespace jamdem {

namespace {

// One entry per relaxed, measured state: the measurement arrays of docs/hdf5.md, made from
// the declared quantities (driver/protocol/relaxed_quantities.hpp), each with its unit and
// description.
void write_relaxed(hid_t g, const std::vector<const Relaxed*>& rs) {
  put_quantities(g, relaxed_quantities(), rs, kRunH5);
}

}  // namespace

void write_protocol_h5(hid_t f, const Scene& scene, const ProtocolResult& r) {
  h5::put_attr(f, "protocol", kind_name(scene.protocol.kind));
  {
    const hid_t g = h5::create_group(f, "relaxations");
    h5::put(g, "steps", r.relax_steps);
    const StepStats st = step_stats(r.relax_steps);
    h5::put_attr<std::int64_t>(g, "steps_min", static_cast<std::int64_t>(st.min));
    h5::put_attr<std::int64_t>(g, "steps_median", static_cast<std::int64_t>(st.median));
    h5::put_attr<std::int64_t>(g, "steps_max", static_cast<std::int64_t>(st.max));
    h5::put_attr<std::int64_t>(g, "guard_hits", static_cast<std::int64_t>(r.relax_guard_hits));
    h5::put_attr<std::int64_t>(g, "static_literal", static_cast<std::int64_t>(r.literal_static));
    h5::put_attr<std::int64_t>(g, "unjammed", static_cast<std::int64_t>(r.unjammed));
    h5::put_attr<double>(g, "dt_over_limit", r.dt_over_limit);
    H5Gclose(g);
  }
  if (r.has_final) {
    const hid_t g = h5::create_group(f, "measurements");
    write_relaxed(g, {&r.final});
    H5Gclose(g);
  }
  if (!r.compaction.empty()) {
    const hid_t g = h5::create_group(f, "compaction");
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
    h5::put(g, "jump", jump);
    h5::put(g, "step", step);
    h5::put(g, "time", time);
    h5::put(g, "width", width);
    h5::put(g, "height", height);
    h5::put(g, "phi", phi);
    h5::put(g, "pressure_wall_dynamic", p);
    h5::put_attr<double>(g, "strain_rate", scene.protocol.strain_rate);
    h5::put_attr<double>(g, "delta_tau", scene.protocol.delta_tau);
    h5::put_attr<double>(g, "delta_w", scene.protocol.delta_w);
    H5Gclose(g);
  }
  // A group of relaxed states with the jump each was forked at: `jump` and the
  // measurement arrays; returns the open group for the caller's own datasets.
  auto forks = [&](const char* name, const auto& items) {
    const hid_t g = h5::create_group(f, name);
    std::vector<std::uint64_t> jump;
    std::vector<const Relaxed*> rs;
    for (const auto& it : items) {
      jump.push_back(it.jump);
      rs.push_back(&it.r);
    }
    h5::put(g, "jump", jump);
    write_relaxed(g, rs);
    return g;
  };
  if (!r.probes.empty()) {
    const hid_t g = forks("probes", r.probes);
    h5::put_attr<double>(g, "pressure_target", scene.protocol.pressure_target);
    h5::put_attr<std::int64_t>(g, "bracketed", r.pressure_bracketed ? 1 : 0);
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
    h5::put(g, "phi_target", target);
    h5::put(g, "sample", sample);
    std::vector<double> fit, fit_err, thr, thr_err;
    for (const auto& q : r.phi_c_samples) {
      fit.push_back(q.fit);
      fit_err.push_back(q.fit_error);
      thr.push_back(q.threshold);
      thr_err.push_back(q.threshold_error);
    }
    h5::put(g, "phi_c_fit_per_sample", fit);
    h5::put(g, "phi_c_fit_error_per_sample", fit_err);
    h5::put(g, "phi_c_threshold_per_sample", thr);
    h5::put(g, "phi_c_threshold_error_per_sample", thr_err);
    h5::put_attr<std::int64_t>(g, "samples", static_cast<std::int64_t>(r.phi_c_samples.size()));
    h5::put_attr<double>(g, "phi_c_fit", r.phi_c.fit);
    h5::put_attr<double>(g, "phi_c_fit_error", r.phi_c.fit_error);
    h5::put_attr<std::int64_t>(g, "phi_c_fit_points", static_cast<std::int64_t>(r.phi_c.fit_points));
    h5::put_attr<double>(g, "phi_c_fit_slope", r.phi_c.slope);
    h5::put_attr<double>(g, "phi_c_threshold", r.phi_c.threshold);
    h5::put_attr<double>(g, "phi_c_threshold_error", r.phi_c.threshold_error);
    h5::put_attr<double>(g, "threshold_pressure", scene.protocol.phi_c_threshold);
    h5::put_attr<double>(g, "fit_max_pressure", scene.protocol.phi_c_fit_max_pressure);
    H5Gclose(g);
  }
  if (!r.biaxial.empty()) {
    const hid_t g = h5::create_group(f, "biaxial");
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
    h5::put(g, "eps_yy", eps);
    h5::put(g, "sigma_xx", sxx);
    h5::put(g, "sigma_yy", syy);
    h5::put(g, "eps_xx_interior", exx_in);
    h5::put(g, "eps_yy_interior", eyy_in);
    write_relaxed(g, rs);
    h5::put_attr<double>(g, "E", r.E);
    h5::put_attr<double>(g, "nu", r.nu);
    h5::put_attr(g, "stress", scene.biaxial.virial_stress ? "virial" : "wall");
    h5::put_attr(g, "strain_measure", scene.biaxial.interior_strain ? "interior" : "box");
    H5Gclose(g);
  }
}

}  // namespace jamdem
