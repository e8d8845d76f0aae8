// The plan of a sweep: every task's scene resolved and checked (its stability limit
// included) before any task runs, the cost estimate that orders the tasks, and the
// sweep's identity.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "driver/scene/check.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep_internal.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace sweep_detail {

std::string without_comment_lines(const std::string& toml) {
  std::istringstream is(toml);
  std::string line, out;
  while (std::getline(is, line))
    if (line.empty() || line[0] != '#') out += line + "\n";
  return out;
}

}  // namespace sweep_detail

using namespace sweep_detail;

namespace {

std::uint64_t fnv1a(std::uint64_t h, const std::string& s) {
  for (const unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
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

}  // namespace jamdem
