// jamdem_divergence: where two backends (or thread counts) first disagree on a scene.
//   jamdem_divergence [SCENE.toml] --a BACKEND[:THREADS] --b BACKEND[:THREADS] [--steps N]
// Two copies of the scene's System are stepped side by side and compared bit for bit, by
// particle id, after every phase of every step (driver/studies/divergence.hpp); the first
// difference is printed with both values as %.17g and as hex bits. No scene: the embedded
// default (`jamdem default-scene`). Only the scene's dynamics are stepped (Backend::step):
// a [protocol] (compaction, relaxation, biaxial test) is not run.
// Exit status: 0 no divergence, 1 a divergence found, 2 bad input, 3 an error stopped it.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "driver/cli/cli_checks.hpp"
#include "driver/studies/divergence.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"

namespace {

// --plant-ulp STEP:PHASE:ID:FIELD
struct Plant {
  std::uint64_t step = 0;
  jamdem::StepPhase phase = jamdem::StepPhase::Correct;
  std::uint32_t id = 0;
  std::string field;
};

Plant parse_plant(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  for (std::string w; std::getline(ss, w, ':');) parts.push_back(w);
  const std::string usage = "--plant-ulp '" + text + "': expected STEP:PHASE:ID:FIELD, e.g. 150:forces:17:fx";
  if (parts.size() != 4) throw jamdem::InputError(usage);
  auto number = [&](const std::string& w, std::uint64_t max) {
    if (w.empty() || w.size() > 19 || w.find_first_not_of("0123456789") != std::string::npos)
      throw jamdem::InputError(usage);
    const std::uint64_t v = std::stoull(w);
    if (v > max) throw jamdem::InputError(usage);
    return v;
  };
  Plant p;
  p.step = number(parts[0], ~std::uint64_t{0});
  if (p.step == 0) throw jamdem::InputError(usage + " (steps count from 1)");
  const auto phase = jamdem::parse_phase(parts[1]);
  if (!phase) throw jamdem::InputError(usage + " (phases: start, predict, kick-drift, list, forces, correct, kick)");
  p.phase = *phase;
  p.id = static_cast<std::uint32_t>(number(parts[2], 0xFFFFFFEFull));
  p.field = parts[3];
  jamdem::Particles probe;
  if (!jamdem::particle_field(probe, p.field))
    throw jamdem::InputError(usage + " (fields: x, y, theta, vx, vy, omega, fx, fy, tq)");
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "jamdem_divergence: step two copies of a scene with backends a and b side by side and name "
      "the first step, phase, particle id and field whose bits differ (driver/studies/divergence.hpp)"};
  std::string scene_path, a_text, b_text, plant_text;
  std::vector<std::string> overrides;
  std::uint64_t steps = 0;
  std::size_t listed = 8;
  bool end_only = false;
  app.add_option("scene", scene_path, "Scene file (TOML, docs/scenes.md); none: the embedded default scene");
  app.add_option("--set", overrides, "Override a scene key: --set section.key=value (repeatable)")
      ->type_name("KEY=VALUE");
  app.add_option("--a", a_text, "Backend of copy a: NAME[:THREADS], e.g. scalar, omp:2, simd:avx2, omp-simd:avx512:3")
      ->required();
  app.add_option("--b", b_text, "Backend of copy b, as --a")->required();
  std::size_t parallel_min = jamdem::BackendOptions{}.parallel_min;
  app.add_option("--parallel-min", parallel_min,
                 "Threaded backends run ranges shorter than N elements on one thread; 0 splits every range (the "
                 "schedule only, never the bits)")
      ->type_name("N")
      ->capture_default_str();
  auto* steps_opt = app.add_option("--steps", steps, "Steps to compare (default: the scene's run.steps)")
                        ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 62) & jamdem::cli::kFinite);
  app.add_flag("--end-of-step", end_only, "Compare only at the end of each step (faster; the phase is not named)");
  app.add_option("--list", listed, "Differences of the divergent phase to list")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000) & jamdem::cli::kFinite);
  app.add_option("--plant-ulp", plant_text,
                 "Testing the tool: after PHASE of step STEP move FIELD of particle ID in copy b one ulp up "
                 "(std::nextafter toward +inf); the tool must then name that step, phase, particle and field")
      ->type_name("STEP:PHASE:ID:FIELD");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "jamdem_divergence: error: " << e.what() << " (jamdem_divergence --help)\n";
    return 2;
  }

  jamdem::System sys;
  jamdem::BackendSpec a, b;
  jamdem::DivergenceOptions opt;
  opt.every_phase = !end_only;
  opt.max_listed = listed;
  Plant plant;
  try {
    a = jamdem::parse_backend_spec(a_text);
    b = jamdem::parse_backend_spec(b_text);
    a.parallel_min = b.parallel_min = parallel_min;
    const jamdem::Scene scene = jamdem::load_scene_or_default(scene_path, overrides);
    if (steps_opt->count() == 0) steps = scene.steps;
    jamdem::build_system(scene, sys);
    if (!plant_text.empty()) {
      plant = parse_plant(plant_text);
      bool known = false;
      for (std::size_t i = 0; i < sys.p.n && !known; ++i) known = sys.p.id[i] == plant.id;
      if (!known) throw jamdem::InputError("--plant-ulp: no particle has id " + std::to_string(plant.id));
      if (plant.step > steps)
        throw jamdem::InputError("--plant-ulp: step " + std::to_string(plant.step) + " is beyond --steps " +
                                 std::to_string(steps));
      const bool adams = sys.integ.kind == jamdem::IntegratorKind::Adams;
      const auto ph = plant.phase;
      if ((adams && (ph == jamdem::StepPhase::KickDrift || ph == jamdem::StepPhase::Kick)) ||
          (!adams && (ph == jamdem::StepPhase::Predict || ph == jamdem::StepPhase::Correct)))
        throw jamdem::InputError(std::string("--plant-ulp: the ") + (adams ? "adams" : "verlet") +
                                 " integrator has no phase " + jamdem::phase_name(ph));
      if (ph == jamdem::StepPhase::Start && plant.step != 1)
        throw jamdem::InputError("--plant-ulp: phase start runs in step 1 only (and after restarts)");
      opt.perturb_b = [plant](jamdem::System& s, std::uint64_t step, jamdem::StepPhase phase) {
        if (step != plant.step || phase != plant.phase) return;
        auto& f = *jamdem::particle_field(s.p, plant.field);
        for (std::size_t i = 0; i < s.p.n; ++i)
          if (s.p.id[i] == plant.id) f[i] = std::nextafter(f[i], HUGE_VAL);
      };
    }
    // Both backends are made here first, so a bad name is bad input (exit 2), not a failed run.
    jamdem::make_backend(a.name, a.threads);
    jamdem::make_backend(b.name, b.threads);
  } catch (const std::invalid_argument& e) {
    std::cerr << "jamdem_divergence: error: " << e.what() << "\n";
    return 2;
  } catch (const jamdem::InputError& e) {
    std::cerr << "jamdem_divergence: error: " << e.what() << "\n";
    return 2;
  }

  try {
    const jamdem::Divergence d = jamdem::find_divergence(sys, a, b, steps, opt);
    if (!plant_text.empty())
      std::printf("planted: one ulp up in %s of particle %u of b after phase %s of step %llu\n", plant.field.c_str(),
                  plant.id, jamdem::phase_name(plant.phase), static_cast<unsigned long long>(plant.step));
    std::fputs(jamdem::format_divergence(d).c_str(), stdout);
    return d.found ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "jamdem_divergence: error: " << e.what() << "\n";
    return 3;
  }
}
