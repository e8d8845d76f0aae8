#include "driver/cli/run_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "driver/base/build_info.hpp"
#include "driver/protocol/path_quantities.hpp"
#include "driver/protocol/relaxed_quantities.hpp"

namespace jamdem {

namespace {

void print_relaxed(const char* label, const Relaxed& r) {
  std::printf("  %-16s %s\n", label, print_quantities(relaxed_quantities(), r).c_str());
  // The verdict of the relaxation: sentences whose words follow from several flags, not a
  // list of values, so they are written here.
  const RelaxResult& x = r.relax;
  std::printf(
      "  %-16s %s after %llu relaxation steps: network force imbalance %.1e, torque %.1e, KE %.1e;"
      " pressure drift %.1e\n",
      "",
      x.reached    ? "static"
      : x.unjammed ? "unjammed (no load-bearing network: static pressure 0)"
                   : "NOT static (the max_relax_steps guard stopped it)",
      static_cast<unsigned long long>(x.steps), x.force_imbalance, x.torque_imbalance, x.ke_network, x.pressure_drift);
  std::printf("  %-16s rattlers' KE %.1e; total KE %.3e: %s by the paper's criterion (KE < ke_threshold)%s\n", "",
              x.ke_rattlers, x.kinetic_energy, x.literal_static ? "static" : "NOT static", "");
  std::printf("  %-16s dt is %.2f of the stability limit %.4g of this packing%s\n", "", r.dt_over_limit, r.dt_crit,
              r.dt_over_limit > 1 ? ": UNSTABLE on it (docs/stability.md)" : "");
}

// The protocol's keys of the JSON summary: the scene's target, then the run's own results
// and its phi_c estimate by their declarations (the packing's come from its own).
void json_protocol(std::ostream& js, const Scene& scene, const ProtocolResult& pres) {
  if (scene.protocol.kind == Scene::Kind::Compact && scene.protocol.pressure_target > 0)
    js << ",\"pressure_target\":" << json_number(scene.protocol.pressure_target);
  if (!pres.curve.empty()) {
    js << ",\"samples\":" << pres.phi_c_samples.size();
    json_quantities(js, phi_c_quantities(), pres.phi_c);
  }
  json_quantities(js, run_quantities(), pres);
}

}  // namespace

void print_protocol(const Scene& sc, const ProtocolResult& r) {
  const Scene::Protocol& pr = sc.protocol;
  std::printf("  protocol         %s", kind_name(pr.kind).c_str());
  if (pr.kind == Scene::Kind::Compact || pr.kind == Scene::Kind::PressureCurve)
    std::printf(", strain rate %.4g (delta_w %g every delta_tau %.4g), %zu jumps", pr.strain_rate, pr.delta_w,
                pr.delta_tau, r.compaction.size());
  if (pr.kind == Scene::Kind::Compact && pr.pressure_target > 0)
    std::printf(", stop at static %s pressure %g: %zu relaxed probes%s", pr.pressure_virial ? "virial" : "wall",
                pr.pressure_target, r.probes.size(),
                r.pressure_bracketed ? "" : " (no probe below the target was kept: open bracket)");
  if (pr.kind == Scene::Kind::Compact && pr.phi_target > 0) std::printf(", stop at phi %g", pr.phi_target);
  std::printf("\n");
  if (r.has_final) print_relaxed(pr.kind == Scene::Kind::PressureCurve ? "last point" : "packing", r.final);
  if (!r.curve.empty()) {
    const std::size_t ns = r.phi_c_samples.size();
    std::printf("  p(phi)           %zu points in %zu sample%s", r.curve.size(), ns, ns == 1 ? "" : "s");
    std::printf("; phi_c %.4f +- %.4f (fit of %zu points %g < p <= %g), %.4f +- %.4f (threshold p = %g)%s\n",
                r.phi_c.fit, r.phi_c.fit_error, r.phi_c.fit_points, pr.phi_c_threshold, pr.phi_c_fit_max_pressure,
                r.phi_c.threshold, r.phi_c.threshold_error, pr.phi_c_threshold,
                ns == 1 ? "; errors: fit residuals, half the phi interval" : "; errors: sample-to-sample SD");
  }
  if (!r.biaxial.empty())
    std::printf("  biaxial          eps_yy %g in %d increments (%s stress): E %.4f, nu %.4f\n", sc.biaxial.strain,
                sc.biaxial.increments, sc.biaxial.virial_stress ? "virial" : "wall", r.E, r.nu);
  const StepStats& st = r.relax_stats;
  std::printf(
      "  relaxations      %llu, %llu steps in all (min %llu, median %llu, max %llu), %llu stopped by the guard,"
      " %llu unjammed; %llu static by the paper's KE criterion too\n",
      static_cast<unsigned long long>(r.relaxations), static_cast<unsigned long long>(r.relax_steps_total),
      static_cast<unsigned long long>(st.min), static_cast<unsigned long long>(st.median),
      static_cast<unsigned long long>(st.max), static_cast<unsigned long long>(r.relax_guard_hits),
      static_cast<unsigned long long>(r.unjammed), static_cast<unsigned long long>(r.literal_static));
  std::printf("  stability        dt/dt_crit at most %.2f over the %llu measured packings%s\n", r.dt_over_limit,
              static_cast<unsigned long long>(r.relaxations),
              r.dt_over_limit > 1 ? ": a packing was past the limit of its integrator (docs/stability.md)" : "");
}

std::string run_summary_json(const RunReport& r) {
  const System& sys = r.sys;
  const Observables& obs = r.obs;
  std::ostringstream js;
  js << "{\"engine\":\"jamdem " JAMDEM_VERSION "\",\"engine_commit\":\"" << engine_commit()
     << "\",\"steps\":" << r.steps_run << ",\"n_particles\":" << sys.p.n
     << ",\"wall_seconds\":" << json_number(r.wall_seconds)
     << ",\"particle_steps_per_second\":" << json_number(r.particle_steps_per_second)
     << ",\"kinetic_energy\":" << json_number(obs.kinetic_energy)
     << ",\"potential_energy\":" << json_number(obs.potential_energy) << ",\"n_contacts\":" << obs.n_contacts()
     << ",\"n_wall_contacts\":" << obs.n_wall_contacts << ",\"pressure_wall\":" << json_number(obs.pressure_wall)
     << ",\"time\":" << json_number(sys.time()) << ",\"list_builds\":" << sys.nl.builds << ",\"backend\":\""
     << r.backend.name() << "\",\"threads\":" << r.backend.threads() << ",\"kernel\":\"" << sys.variant.name() << "\"";
  if (!r.is_run) {
    js << ",\"protocol\":\"" << kind_name(r.scene.protocol.kind) << "\"";
    if (r.pres.has_final) json_quantities(js, relaxed_quantities(), r.pres.final);
    json_protocol(js, r.scene, r.pres);
  }
  js << ",\"state_hash\":\"" << r.hash << "\"}";
  return js.str();
}

// The packing fraction of the scene's box: the resolved particles.phi of a generated scene;
// for a scene read from a file, the disks' area over the box's (diameters never change).
static double initial_phi(const Scene& scene, const System& sys) {
  if (scene.file.empty()) return scene.phi;
  double area = 0.0;
  for (std::size_t i = 0; i < sys.p.n; ++i) area += 0.25 * std::numbers::pi * sys.p.diameter[i] * sys.p.diameter[i];
  return area / (scene.width * scene.height);
}

// Two disks that met and parted (a plain run, no contact left, none with a wall): the
// restitution of their encounter, the square root of the kinetic energy in the centre-of-mass
// frame after over before (for a head-on collision without spin, |v_n after| / |v_n before|,
// the e of `jamdem check`). Momentum between two free disks is conserved, so the centre of
// mass moves as in the final state throughout. Returns a negative value where not defined.
static double two_disk_restitution(const RunReport& r) {
  const Particles& p = r.sys.p;
  if (!r.is_run || p.n != 2 || r.obs.n_contacts() != 0 || !(r.ke0 > 0)) return -1;
  const double m0 = 1.0 / p.inv_mass[0], m1 = 1.0 / p.inv_mass[1], m = m0 + m1;
  const double vx = (m0 * p.vx[0] + m1 * p.vx[1]) / m, vy = (m0 * p.vy[0] + m1 * p.vy[1]) / m;
  const double ke_com = 0.5 * m * (vx * vx + vy * vy);
  if (!(r.ke0 - ke_com > 0)) return -1;
  return std::sqrt(std::max(0.0, r.obs.kinetic_energy - ke_com) / (r.ke0 - ke_com));
}

void print_run_summary(const RunReport& r, const std::string& out, const std::string& png,
                       const std::string& png_note) {
  const Scene& scene = r.scene;
  const System& sys = r.sys;
  const Backend& backend = r.backend;
  std::printf("jamdem run: %s\n", scene.origin.c_str());
  std::printf("  particles        %zu in a %.6g x %.6g box (initial phi %.4f)\n", sys.p.n, scene.width, scene.height,
              initial_phi(scene, sys));
  std::printf("  contact law      kn %g kt %g eta_n %g eta_t %g mu %g, slip %s%s\n", scene.law.kn, scene.law.kt,
              scene.law.eta_n, scene.law.eta_t, scene.law.mu,
              scene.law.slip == SlipRule::Literal ? "literal" : "truncate",
              scene.law.normal_clamp ? ", normal force clamped" : "");
  if (scene.integrator == IntegratorKind::Adams)
    std::printf("  integrator       Adams-Bashforth-Moulton, %d-step (order %d), dt %g\n", scene.adams_order,
                scene.adams_order + 1, scene.dt);
  else
    std::printf("  integrator       velocity Verlet, dt %g\n", scene.dt);
  if (!r.is_run) print_protocol(scene, r.pres);
  std::printf("  steps            %llu (time %.6g), %llu neighbour-list builds",
              static_cast<unsigned long long>(r.steps_run), sys.time(), static_cast<unsigned long long>(sys.nl.builds));
  if (!r.is_run) std::printf("; %llu steps with the forks", static_cast<unsigned long long>(r.steps_all));
  std::printf("\n");
  std::printf("  kinetic energy   %.6e -> %.6e\n", r.ke0, r.obs.kinetic_energy);
  if (const double e = two_disk_restitution(r); e >= 0)
    std::printf(
        "  restitution      %.4f (two disks: sqrt of the kinetic energy in their centre-of-mass frame, after / "
        "before; jamdem check gives the law's closed form)\n",
        e);
  std::printf("  contacts         %zu (%zu with walls)\n", r.obs.n_contacts(), r.obs.n_wall_contacts);
  std::printf("  wall pressure    %.6e%s\n", r.obs.pressure_wall, r.is_run ? "" : " (final state)");
  std::printf("  wall time        %.3f s, %.3g particle-steps/s (backend %s, %d thread%s, kernel %s)\n", r.wall_seconds,
              r.particle_steps_per_second, backend.name().c_str(), backend.threads(), backend.threads() == 1 ? "" : "s",
              sys.variant.name().c_str());
  std::printf("  state hash       %s\n", r.hash.c_str());
  if (!out.empty()) std::printf("  output           %s\n", out.c_str());
  if (!png.empty()) std::printf("  picture          %s\n", png_note.empty() ? png.c_str() : png_note.c_str());
}

}  // namespace jamdem
