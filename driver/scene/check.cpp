#include "driver/scene/check.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <numbers>
#include <optional>

#include <Eigen/Dense>

#include "backends/backend.hpp"
#include "driver/scene/memory.hpp"
#include "driver/scene/projection.hpp"
#include "driver/scene/setup.hpp"

namespace jamdem {

namespace {

std::string g(double x, int prec = 4) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", prec, x);
  return b;
}

double disk_mass(double d, double rho) { return std::numbers::pi * d * d / 4.0 * rho; }

// Largest overlap per unit approach speed of the linear spring-dashpot started at
// delta = 0, delta' = 1: delta'' = -w0^2 delta - 2 g delta'.
double max_overlap_per_speed(double w0, double gam) {
  const double d2 = w0 * w0 - gam * gam;
  const double s = std::sqrt(std::fabs(d2));
  if (s < 1e-9 * w0) return 1.0 / (gam * std::numbers::e);  // critical damping
  if (d2 > 0) {
    const double t = std::atan2(s, gam) / s;
    return std::exp(-gam * t) * std::sin(s * t) / s;
  }
  const double t = std::log((gam + s) / (gam - s)) / (2 * s);
  return (std::exp((-gam + s) * t) - std::exp((-gam - s) * t)) / (2 * s);
}

PairPhysics pair_physics(const ContactParams& law, double di, double dj, double rho) {
  PairPhysics p;
  p.di = di;
  p.dj = dj;
  const double mi = disk_mass(di, rho);
  p.meff = dj > 0 ? mi * disk_mass(dj, rho) / (mi + disk_mass(dj, rho)) : mi;
  p.normal = {law.kn / p.meff, law.eta_n / p.meff, false};
  // Tangential: d v^t/dt = -F^t (1/m_i + 1/m_j + (d_i/2)^2/I_i + (d_j/2)^2/I_j) = -3 F^t / meff
  // for disks (I = m d^2/8); u^t is the spring, advanced by the force kernel.
  p.tangential = {3.0 * law.kt / p.meff, 3.0 * law.eta_t / p.meff, true};
  p.has_tangential = law.mu > 0 && (law.kt > 0 || law.eta_t > 0);
  const double gam = 0.5 * p.normal.c_over_m, w0 = p.normal.omega0();
  p.overdamped = gam >= w0;
  if (p.overdamped) {
    p.restitution = 0.0;
    p.contact_time = std::numeric_limits<double>::infinity();
  } else {
    const double w = std::sqrt(w0 * w0 - gam * gam);
    p.restitution = std::exp(-std::numbers::pi * gam / w);
    p.contact_time = std::numbers::pi / w;
  }
  p.tunnel_speed = 0.5 * (di + dj) / max_overlap_per_speed(w0, gam);
  return p;
}

const char* kind_word(const SceneStability& st) {
  return st.scene.method.kind == IntegratorKind::Verlet ? "velocity Verlet" : "Adams PEC";
}

}  // namespace

std::string PairPhysics::name() const { return g(di) + "-" + (dj > 0 ? g(dj) : std::string("wall")); }

std::vector<double> distinct_diameters(const System& s) {
  std::vector<double> d(s.p.diameter.begin(), s.p.diameter.begin() + static_cast<long>(s.p.n));
  std::sort(d.begin(), d.end());
  d.erase(std::unique(d.begin(), d.end()), d.end());
  if (d.size() > 8) d.erase(d.begin() + 4, d.end() - 4);
  return d;
}

SceneStability analyse_stability(const ContactParams& law, const std::vector<double>& diameters, double density,
                                 IntegratorKind kind, int order, const NetworkStiffness* net, bool only_scene_method) {
  SceneStability st;
  if (net) st.network = *net;
  for (std::size_t a = 0; a < diameters.size(); ++a) {
    for (std::size_t b = a; b < diameters.size(); ++b)
      st.pairs.push_back(pair_physics(law, diameters[b], diameters[a], density));
  }
  for (double d : diameters) st.pairs.push_back(pair_physics(law, d, 0.0, density));
  std::vector<Method> methods{{IntegratorKind::Verlet, 1}};
  for (int m = 1; m <= kMaxAdamsOrder; ++m) methods.push_back({IntegratorKind::Adams, m});
  for (const Method& me : methods) {
    const bool mine = me.kind == kind && (kind == IntegratorKind::Verlet || me.order == order);
    if (only_scene_method && !mine) continue;
    ModeLimit lim{me, std::numeric_limits<double>::infinity(), "none (no contacts)"};
    for (const auto& p : st.pairs) {
      const double dn = critical_dt(me, p.normal);
      if (dn < lim.dt_crit) lim = {me, dn, "normal " + p.name()};
      if (p.has_tangential) {
        const double dtt = critical_dt(me, p.tangential);
        if (dtt < lim.dt_crit) lim = {me, dtt, "tangential " + p.name()};
      }
    }
    if (net && net->lambda_n > 0) {
      const double dn = critical_dt(me, {law.kn * net->lambda_n, law.eta_n * net->lambda_n, false});
      if (dn < lim.dt_crit) lim = {me, dn, "normal, collective"};
      const bool tang = law.mu > 0 && (law.kt > 0 || law.eta_t > 0) && net->lambda_t > 0;
      const double dtt = tang ? critical_dt(me, {law.kt * net->lambda_t, law.eta_t * net->lambda_t, true}) : 0;
      if (tang && dtt < lim.dt_crit) lim = {me, dtt, "tangential, collective"};
    }
    st.limits.push_back(lim);
    if (mine) st.scene = lim;
  }
  return st;
}

namespace {

// Largest eigenvalues of the per-disk matrices of the local bound (docs/stability.md,
// "A bound for any packing") for a disk of mass mi and diameter di with k neighbours of mass
// mj, placed in two arcs (c of them centred on angle 0, k - c on angle pi) at the smallest
// angular spacing delta that equal neighbours allow: the arrangement that loads one
// direction most. Normal: lambda_max(sum w n n^T) / mi; tangential with rotation:
// lambda_max(sum w h h^T) with h = (t / sqrt(mi), -(di/2) / sqrt(Ii)); w = 1 + sqrt(mi/mj).
std::pair<double, double> local_bound(double mi, double mj, int k, int c, double delta) {
  const double w = 1.0 + std::sqrt(mi / mj);
  Eigen::Matrix2d nn = Eigen::Matrix2d::Zero();
  Eigen::Matrix3d hh = Eigen::Matrix3d::Zero();
  auto add = [&](double th) {
    const Eigen::Vector2d n(std::cos(th), std::sin(th));
    nn += w * n * n.transpose();
    const Eigen::Vector3d h(-n.y(), n.x(), -std::numbers::sqrt2);  // units of 1/sqrt(mi); (di/2)^2/Ii = 2/mi
    hh += w * h * h.transpose();
  };
  for (int a = 0; a < c; ++a) add((a - 0.5 * (c - 1)) * delta);
  for (int a = 0; a < k - c; ++a) add(std::numbers::pi + (a - 0.5 * (k - c - 1)) * delta);
  const double ln = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(nn).eigenvalues().maxCoeff();
  const double lt = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(hh).eigenvalues().maxCoeff();
  return {ln / mi, lt / mi};
}

}  // namespace

NetworkStiffness neighbourhood_bound(const std::vector<double>& diameters, double density) {
  NetworkStiffness b;
  for (double di : diameters)
    for (double dj : diameters) {
      const double mi = disk_mass(di, density), mj = disk_mass(dj, density);
      // Equal disks of diameter dj touching disk i and each other: angular spacing delta.
      const double delta = 2.0 * std::asin(std::min(1.0, dj / (di + dj)));
      const int zmax = static_cast<int>(std::floor(2.0 * std::numbers::pi / delta + 1e-9));
      for (int k = 1; k <= zmax; ++k)
        for (int c = 0; c <= k; ++c) {
          // the two arcs must not overlap: each spans (count - 1) delta, and they are pi apart
          const int big = std::max(c, k - c), small = std::min(c, k - c);
          if (small > 0 && 0.5 * (big - 1) * delta + 0.5 * (small - 1) * delta + delta > std::numbers::pi + 1e-12)
            continue;
          if (small == 0 && (big - 1) * delta > 2.0 * std::numbers::pi - delta + 1e-12) continue;
          const auto [ln, lt] = local_bound(mi, mj, k, c, delta);
          if (ln > b.lambda_n) {
            b.lambda_n = ln;
            b.mean_z = k;
          }
          b.lambda_t = std::max(b.lambda_t, lt);
        }
    }
  return b;
}

NetworkStiffness dense_reference(const Scene& scene, const System& initial) {
  const std::vector<double> diam = distinct_diameters(initial);
  NetworkStiffness best;
  if (diam.empty()) return best;
  Scene r;
  r.origin = "<dense reference packing>";
  r.diameters = diam;
  r.fractions.assign(diam.size(), 1.0 / static_cast<double>(diam.size()));
  r.count = 256;
  r.phi = 0.85;
  double area = 0;
  for (double d : diam) area += std::numbers::pi * d * d / 4.0 / static_cast<double>(diam.size());
  r.width = std::sqrt(static_cast<double>(r.count) * area / r.phi);
  r.height = r.width;
  r.placement = "lattice";
  r.law = scene.law;
  r.density = scene.density;
  r.integrator = IntegratorKind::Verlet;
  const SceneStability pair =
      analyse_stability(scene.law, diam, scene.density, IntegratorKind::Verlet, 1, nullptr, true);
  r.dt = 0.2 * std::min(pair.scene.dt_crit, 1.0);
  r.skin = 0.3 * diam.back();
  System s;
  build_system(r, s);
  auto b = make_backend("scalar", 1);
  const auto steps = static_cast<std::uint64_t>(std::min(2000.0, std::ceil(5.0 / r.dt)));
  for (std::uint64_t k = 0; k < steps; ++k) b->step(s);
  best = network_stiffness(s);
  if (initial.p.n > 0) {
    System own = initial;
    b->rebuild(own);
    const NetworkStiffness mine = network_stiffness(own);
    if (mine.lambda_n > best.lambda_n) {
      best.lambda_n = mine.lambda_n;
      best.contacts = mine.contacts;
      best.mean_z = mine.mean_z;
    }
    best.lambda_t = std::max(best.lambda_t, mine.lambda_t);
  }
  return best;
}

SceneStability scene_stability(const Scene& scene, const System& initial, bool only_scene_method) {
  const std::vector<double> diam = distinct_diameters(initial);
  const NetworkStiffness ref = dense_reference(scene, initial);
  const NetworkStiffness bound = neighbourhood_bound(diam, scene.density);
  NetworkStiffness net = ref;  // the enforced limit: the bound, or a packing beyond it
  net.lambda_n = std::max(ref.lambda_n, bound.lambda_n);
  net.lambda_t = std::max(ref.lambda_t, bound.lambda_t);
  SceneStability st =
      analyse_stability(scene.law, diam, scene.density, scene.integrator, scene.adams_order, &net, only_scene_method);
  st.bound = bound;
  st.reference = ref;
  st.reference_limits =
      analyse_stability(scene.law, diam, scene.density, scene.integrator, scene.adams_order, &ref, only_scene_method)
          .limits;
  return st;
}

std::optional<std::string> dt_refusal(const Scene& scene, const SceneStability& st) {
  const ModeLimit& l = st.scene;
  if (!(l.dt_crit < std::numeric_limits<double>::infinity())) return std::nullopt;
  if (l.dt_crit == 0.0)
    return scene.origin + ": " + l.method.name() + " (" + kind_word(st) + ") has no stable time step for the " +
           l.mode +
           " contact mode of this scene (it amplifies that undamped oscillation at every dt); "
           "use run.integrator = \"verlet\" or another run.adams_order (jamdem check lists "
           "them), or --force";
  if (scene.dt <= l.dt_crit) return std::nullopt;
  return scene.origin + ": key 'run.dt': " + g(scene.dt, 6) + " is above the stability limit " + g(l.dt_crit, 6) +
         " of " + l.method.name() + " (" + kind_word(st) + ") for this scene (stiffest mode: " + l.mode +
         " contact); use run.dt <= " + g(l.dt_crit, 6) +
         " (jamdem check SCENE prints every limit), or --force to run anyway";
}

Throughput measure_throughput(Backend& backend, const System& sys, std::uint64_t warm, std::uint64_t max_steps,
                              double seconds) {
  System probe = sys;
  for (std::uint64_t k = 0; k < warm; ++k) backend.step(probe);
  const auto t0 = std::chrono::steady_clock::now();
  Throughput t;
  double el = 0;
  while (t.steps < max_steps && el < seconds) {
    backend.step(probe);
    ++t.steps;
    el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  t.rate = el > 0 ? static_cast<double>(t.steps) * static_cast<double>(sys.p.n) / el : 0;
  return t;
}

namespace {

// The scene's disks, contact law and kernel variant: the head of `jamdem check`.
void print_scene(const Scene& scene, const System& sys) {
  const auto diam = distinct_diameters(sys);
  std::printf("jamdem check: %s\n", scene.origin.c_str());
  std::printf("  particles %zu, diameters", sys.p.n);
  for (double d : diam) std::printf(" %s", g(d, 6).c_str());
  std::printf(", density %g; kn %g kt %g eta_n %g eta_t %g mu %g\n", scene.density, scene.law.kn, scene.law.kt,
              scene.law.eta_n, scene.law.eta_t, scene.law.mu);
  std::printf("  kernel variant %s (run.kernel = \"%s\"; docs/ARCHITECTURE.md, \"Kernel variants\")\n",
              sys.variant.name().c_str(), scene.kernel.c_str());
}

// One row per contact type (pairs of sizes, disk on wall): the isolated contact's physics.
void print_pairs(const Scene& scene, const SceneStability& st) {
  std::printf(
      "\n  contact        meff      zeta_n  restitution  contact time      steps/contact"
      "  zeta_t  tunnel speed\n");
  for (const auto& p : st.pairs) {
    const std::string tc = p.overdamped ? "inf (no rebound)" : g(p.contact_time, 6);
    const std::string spc = p.overdamped ? "inf" : g(p.contact_time / scene.dt, 4);
    std::printf("  %-14s %-9s %-7s %-12s %-17s %-14s %-7s %s\n", p.name().c_str(), g(p.meff, 4).c_str(),
                g(p.normal.damping_ratio(), 3).c_str(), g(p.restitution, 4).c_str(), tc.c_str(), spc.c_str(),
                p.has_tangential ? g(p.tangential.damping_ratio(), 3).c_str() : "-", g(p.tunnel_speed, 4).c_str());
  }
  std::printf(
      "  (zeta: damping ratio, > 1 overdamped; zeta_t: the tangential mode with rotation,"
      " meff/3, while sticking;\n   tunnel speed: head-on approach speed at which the"
      " centres meet (pairs) or the centre reaches the wall)\n");
}

// The collective modes (the bound for any packing, the reference packing) as multiples of
// the stiffest isolated pair.
void print_networks(const Scene& scene, const SceneStability& st) {
  double pair_n = 0, pair_t = 0;
  for (const auto& p : st.pairs) {
    pair_n = std::max(pair_n, p.normal.k_over_m / scene.law.kn);
    pair_t = std::max(pair_t, 3.0 / p.meff);
  }
  if (st.bound.lambda_n > 0)
    std::printf(
        "\n  any packing of these disks (bound, docs/stability.md; %g neighbours at most):\n"
        "  largest eigenvalue of M^-1 G at most: normal %.4g (%.2f x the stiffest pair), tangential"
        " with rotation %.4g (%.2f x)\n",
        st.bound.mean_z, st.bound.lambda_n, st.bound.lambda_n / pair_n, st.bound.lambda_t, st.bound.lambda_t / pair_t);
  if (st.reference.contacts > 0)
    std::printf(
        "  reference packing (256 disks of these sizes at phi 0.85, relaxed, or the scene's own contacts where"
        " stiffer%s; %zu contacts, z = %.2f):\n"
        "  largest eigenvalue of M^-1 G: normal %.4g (%.2f x the stiffest pair), tangential"
        " with rotation %.4g (%.2f x)\n",
        "", st.reference.contacts, st.reference.mean_z, st.reference.lambda_n, st.reference.lambda_n / pair_n,
        st.reference.lambda_t, st.reference.lambda_t / pair_t);
}

// The critical time step of every integrator, this scene's marked.
void print_limits(const Scene& scene, const SceneStability& st) {
  std::printf("\n  critical time step (linear stability of the stiffest mode; docs/stability.md)\n");
  std::printf("  integrator  dt_crit      dt/dt_crit  reference   stiffest mode (any packing)\n");
  for (std::size_t k = 0; k < st.limits.size(); ++k) {
    const auto& l = st.limits[k];
    const bool mine = l.method.kind == st.scene.method.kind && l.method.order == st.scene.method.order;
    const double ref = k < st.reference_limits.size() ? st.reference_limits[k].dt_crit : l.dt_crit;
    std::printf("  %-11s %-12s %-11s %-11s %s%s\n", l.method.name().c_str(), g(l.dt_crit, 6).c_str(),
                l.dt_crit > 0 ? g(scene.dt / l.dt_crit, 3).c_str() : "inf", g(ref, 4).c_str(), l.mode.c_str(),
                mine ? "   <- this scene" : "");
  }
}

// The scene's disks as a dense packing (a shuffled lattice at phi 0.84, overlaps allowed,
// the run's contact law and integrator), where a protocol's relaxations step; nothing for a
// scene read from a file, whose disks have no generated counterpart.
std::optional<System> dense_version(const Scene& scene) {
  if (!scene.file.empty() || scene.count == 0) return std::nullopt;
  Scene d = scene;
  d.origin = "<dense version of " + scene.origin + ">";
  d.protocol = Scene::Protocol{};
  d.placement = "lattice";
  d.phi = 0.84;
  d.width = d.height = std::sqrt(static_cast<double>(d.count) * mean_disk_area(d.diameters, d.fractions) / d.phi);
  System s;
  build_system(d, s);
  return s;
}

// Particle-steps/s of backend on sys, or a note why not.
double rate_on(Backend& backend, const System& sys, std::uint64_t steps, std::string& how) {
  try {
    const Throughput t = measure_throughput(backend, sys, std::min<std::uint64_t>(20, steps), steps, 0.5);
    how += std::to_string(t.steps) + " steps";
    return t.rate;
  } catch (const std::exception& e) {
    how += std::string("not measured: ") + e.what();
    return 0;
  }
}

// The particle-steps of the run and their time, at the stated throughput or at the rates
// measured on the scene (backend is there when none was stated). A plain run steps
// run.steps; a protocol ignores them: its compaction and relaxations are projected
// (projected_particle_steps), the compaction at the mean time per step of the scene's start
// and a dense packing of its disks, the relaxations at the dense packing's rate.
void print_projection(const CheckOptions& opt, const Scene& scene, const System& sys, Backend* backend) {
  Scene counted = scene;
  counted.count = sys.p.n;
  const ProjectedSteps ps = projected_particle_steps(counted);
  const bool protocol = scene.protocol.kind != Scene::Kind::Run;
  double start = opt.throughput, dense = opt.throughput;
  std::string how = "stated";
  if (!(opt.throughput > 0) && sys.p.n > 0 && ps.total() > 0) {
    how = "measured, backend " + backend->name() + ", " + std::to_string(backend->threads()) + " thread(s): ";
    start = rate_on(*backend, sys, protocol ? 1000 : scene.steps, how);
    dense = start;
    if (protocol)
      if (const auto d = dense_version(scene)) {
        how += " of the start and ";
        dense = rate_on(*backend, *d, 1000, how);
        how += " of a dense packing of its disks";
      }
  }
  const double n = static_cast<double>(sys.p.n);
  if (protocol)
    std::printf(
        "\n  projected   %s: compaction about %.3g steps, relaxations about %.3g steps (docs/scenes.md); "
        "%.3g particle-steps",
        kind_name(scene.protocol.kind).c_str(), ps.compaction / std::max(n, 1.0), ps.relaxation / std::max(n, 1.0),
        ps.total());
  else
    std::printf("\n  projected   %llu steps x %zu particles = %.3g particle-steps",
                static_cast<unsigned long long>(scene.steps), sys.p.n, ps.total());
  if (start > 0 && dense > 0) {
    const double seconds = projected_seconds(ps, Throughputs{dense, start});
    if (protocol)
      std::printf(", %.3g s (%s; %.3g and %.3g particle-steps/s)\n", seconds, how.c_str(), start, dense);
    else
      std::printf(", %.3g s (%s; %.3g particle-steps/s)\n", seconds, how.c_str(), start);
  } else {
    std::printf(" (%s)\n", how.c_str());
  }
  const MemoryNeed plain = memory_need(scene, false), ck = memory_need(scene, true);
  const MemoryAvailable have = memory_available();
  std::printf("  memory      about %s (%s), %s with checkpoints; %s available (%s)\n",
              format_bytes(plain.bytes()).c_str(), plain.describe().c_str(), format_bytes(ck.bytes()).c_str(),
              format_bytes(have.bytes).c_str(), have.source.c_str());
}

}  // namespace

int check_command(const CheckOptions& opt) {
  Scene scene;
  System sys;
  std::unique_ptr<Backend> backend;
  try {
    scene = load_scene_or_default(opt.scene_path, opt.overrides);
    if (!(opt.throughput > 0)) backend = make_backend(opt.backend, opt.threads);
    build_system(scene, sys);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 2;
  }
  const SceneStability st = scene_stability(scene, sys);
  print_scene(scene, sys);
  print_pairs(scene, st);
  print_networks(scene, st);
  print_limits(scene, st);
  print_projection(opt, scene, sys, backend.get());
  if (const auto msg = dt_refusal(scene, st)) {
    std::fprintf(stderr, "jamdem: %s: %s\n", opt.force ? "warning" : "error", msg->c_str());
    return opt.force ? 0 : 2;
  }
  std::printf("  verdict     dt %g is %.3g of the limit of %s: stable\n", scene.dt, scene.dt / st.scene.dt_crit,
              st.scene.method.name().c_str());
  return 0;
}

}  // namespace jamdem
