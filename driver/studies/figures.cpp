// `jamdem figures`: the three sweeps behind the paper's Figs. 2-5, their projected run
// time, the runs (resumable), and the plot script (docs/results.md).
#include "driver/studies/figures.hpp"

#include "driver/scene/projection.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/base/errors.hpp"
#include "driver/scene/check.hpp"
#include "driver/protocol/protocol.hpp"
#include "driver/base/spawn.hpp"
#include "driver/output/output_policy.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "driver/sweep/sweep.hpp"

namespace jamdem {

namespace fs = std::filesystem;

FiguresProfile figures_profile(const std::string& name) {
  FiguresProfile p;
  p.name = name;
  // p(phi) forks: below, through and above phi_c at mu = 0.4 (about 0.80-0.82) and mu = 0
  // (0.84)
  p.phi_targets = {0.76, 0.78, 0.80, 0.81, 0.815, 0.82, 0.825, 0.83, 0.835, 0.84, 0.845, 0.85, 0.86, 0.87};
  if (name == "quick") {
    // the paper's four, one faster and one four times slower
    p.rates = {1e-2, 1.42e-3, 3.56e-4, 1.78e-4, 4.45e-5, 1.1e-5};
    p.samples_curves = 4;
    p.samples_moduli = 4;
    p.max_relax_steps = 200000;
  } else if (name == "paper") {
    // the paper's sample counts (20 for Fig. 2, 40 for Fig. 4) and rates down to 1e-6
    p.rates = {1e-2, 1.42e-3, 3.56e-4, 1.78e-4, 4.45e-5, 1e-5, 3.16e-6, 1e-6};
    p.samples_curves = 20;
    p.samples_moduli = 40;
    p.max_relax_steps = 200000;
    p.phi_targets = {0.76,  0.78,   0.79, 0.80,   0.805, 0.81, 0.815, 0.82, 0.825, 0.83,
                     0.835, 0.8375, 0.84, 0.8425, 0.845, 0.85, 0.855, 0.86, 0.87};
  } else if (name == "smoke") {  // the test suite's: 150 disks, seconds
    p.count = 150;
    p.rates = {1e-2, 5e-3, 1.42e-3, 3.56e-4};
    p.samples_curves = 2;
    p.samples_moduli = 2;
    p.max_relax_steps = 1500;
    p.biaxial_increments = 3;
  } else {
    throw std::invalid_argument("unknown profile '" + name + "'; allowed: quick, paper, smoke");
  }
  return p;
}

namespace {

std::string num(double x) {  // shortest round-trip literal, always with a '.' or exponent
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t k = 0; k < v.size(); ++k) s += (k ? ", " : "") + num(v[k]);
  return s + "]";
}

const char* const kDisks =
    "[particles]\ncount = %d\nphi = 0.5\ndiameters = [1.0, 0.7142857142857143]\nfractions = [0.5, 0.5]\n"
    "seed = 1\n\n[contact]\nkn = 1.0\nkt = 0.1\neta_n = 0.35\neta_t = 0.35\nmu = 0.4\nslip = \"literal\"\n\n"
    "[run]\ndt = 0.022\nintegrator = \"adams\"\n\n";

std::string disks(const FiguresProfile& p) {
  char buf[512];
  std::snprintf(buf, sizeof buf, kDisks, p.count);
  return buf;
}

struct SweepFile {
  std::string name;  // curves_mu0 ...
  std::string text;
};

// The two base scenes and three sweeps of a profile (written into the output folder, so
// the runs can be repeated with `jamdem sweep` alone).
std::vector<std::pair<std::string, std::string>> scene_files(const FiguresProfile& p) {
  const std::string head = text_marker("toml", "figures, profile " + p.name + " (docs/results.md)");
  std::string curves =
      head + "# p(phi): one compaction; at each target a relaxed fork (Figs. 2, 3)\n" + disks(p) +
      "[protocol]\nkind = \"pressure_curve\"\nstrain_rate = 1.42e-3\nphi_targets = " + list(p.phi_targets) +
      "\nmax_relax_steps = " + std::to_string(p.max_relax_steps) + "\n";
  std::string moduli =
      head + "# compaction to the static pressure 0.025, then the biaxial test (Figs. 4, 5)\n" + disks(p) +
      "[protocol]\nkind = \"compact\"\nstrain_rate = 1.42e-3\npressure_target = 0.025\n"
      "max_relax_steps = " +
      std::to_string(p.max_relax_steps) +
      "\n\n[biaxial]\nenabled = true\nstrain = 0.01\nincrements = " + std::to_string(p.biaxial_increments) + "\n";
  return {{"scene_curves.toml", curves}, {"scene_moduli.toml", moduli}};
}

std::vector<SweepFile> sweep_files(const FiguresProfile& p) {
  const std::string head = text_marker("toml", "figures, profile " + p.name + " (docs/results.md)");
  const std::string rates = "\"protocol.strain_rate\" = " + list(p.rates) + "\n";
  const std::string slips = "\"contact.slip\" = [\"literal\", \"truncate\"]\n";
  auto sweep = [&](const char* scene, int samples) {
    return std::string("[sweep]\nscene = \"") + scene + "\"\nsamples = " + std::to_string(samples) + "\n\n";
  };
  return {
      {"curves_mu0", head + "# p(phi) and phi_c of frictionless disks over the strain rate\n" +
                         sweep("scene_curves.toml", p.samples_curves) + "[set]\n\"contact.mu\" = 0.0\n\n[grid]\n" +
                         rates},
      {"curves_mu04", head + "# p(phi) and phi_c at mu = 0.4, both slip rules, over the strain rate\n" +
                          sweep("scene_curves.toml", p.samples_curves) + "[grid]\n" + slips + rates},
      {"moduli", head + "# E, nu and psi_6 at p = 0.025, mu = 0.4, both slip rules, over the strain rate\n" +
                     sweep("scene_moduli.toml", p.samples_moduli) + "[grid]\n" + slips + rates},
  };
}

void write_file(const fs::path& path, const std::string& text) { write_file_atomic(path.string(), text); }

// Particle-steps per second of one task's backend on the profile's disks: on a dense
// packing (phi 0.84 on a lattice, overlaps allowed), where relaxations step, and on the
// scene's own start (the gas at phi 0.5), where a compaction begins; about 0.5 s each.
Throughputs measure_throughput(const FiguresProfile& p, const std::string& backend) {
  auto rate = [&](std::string text) {
    text += "steps = 1000000\n";
    System s;
    build_system(parse_scene(text, "<figures throughput>", {}), s);
    auto b = make_backend(backend, 1);
    return measure_throughput(*b, s, 50, ~std::uint64_t{0}, 0.5).rate;
  };
  std::string dense = disks(p);
  const auto at = dense.find("phi = 0.5\n");
  dense.replace(at, 10, "phi = 0.84\nplacement = \"lattice\"\nallow_overlap = true\n");
  return {rate(dense), rate(disks(p))};
}

fs::path plot_script() {
  std::error_code ec;
  const auto exe = fs::read_symlink("/proc/self/exe", ec);
  return exe.parent_path() / "jamdem_figures.py";
}

}  // namespace

std::vector<OutputPath> figures_outputs(const FiguresOptions& opt) {
  const FiguresProfile prof = figures_profile(opt.profile);
  const fs::path dir = opt.out;
  std::vector<OutputPath> out;
  auto add = [&](const std::string& name, const char* kind) { out.push_back({(dir / name).string(), kind, "--out"}); };
  if (!opt.plot_only) {
    for (const auto& sc : scene_files(prof)) add(sc.first, "toml");
    for (const auto& sw : sweep_files(prof)) add(sw.name + ".toml", "toml");
  }
  if (!opt.plot_only && !opt.dry_run)
    for (const auto& sw : sweep_files(prof)) add(sw.name + ".h5", "sweep");
  if (!opt.dry_run) {
    // what figures.py draws and tabulates (its save() and Table.write)
    for (const char* fig : {"fig2_p_phi", "fig3_phi_c", "fig4_moduli", "fig5_psi6", "error_vs_time"}) {
      add(std::string(fig) + ".png", "png");
      add(std::string(fig) + ".svg", "svg");
    }
    add("results.csv", "csv");
    add("results.md", "md");
  }
  return out;
}

namespace {

// With --overwrite, another program's file at a sweep's result name is removed before the
// sweeps start: a sweep resumes from the file at its name and refuses one it did not write.
// jamdem's own result files stay, to be resumed; every other output is renamed over when
// it is written.
void remove_foreign_results(const std::vector<OutputPath>& outs) {
  for (const OutputPath& o : outs) {
    std::error_code ec;
    const auto st = fs::symlink_status(o.path, ec);
    if (o.kind != "sweep" || !fs::exists(st) || fs::is_directory(st) || jamdem_file(o.path, o.kind)) continue;
    fs::remove(o.path, ec);
    if (ec) throw Error("--out " + o.path + ": cannot remove it (--overwrite): " + ec.message(), Exit::BadInput);
  }
}

// Writes the profile's scenes and sweeps into dir and parses the sweeps as `jamdem sweep`
// would; nothing on an error (printed).
std::optional<std::vector<SweepSpec>> write_sweeps(const FiguresProfile& prof, const std::vector<SweepFile>& sweeps,
                                                   const fs::path& dir) {
  std::vector<SweepSpec> specs;
  try {
    for (const auto& [name, text] : scene_files(prof)) write_file(dir / name, text);
    for (const auto& s : sweeps) {
      write_file(dir / (s.name + ".toml"), s.text);
      specs.push_back(parse_sweep(s.text, (dir / (s.name + ".toml")).string(), fs::absolute(dir).string()));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "jamdem: error: %s\n", e.what());
    return std::nullopt;
  }
  return specs;
}

// Prints the tasks of each sweep still to run and the projected run time, from this
// machine's measured throughput; returns that time in seconds, nothing on an error (printed).
std::optional<double> project(const FiguresProfile& prof, const std::vector<SweepSpec>& specs,
                              const std::vector<SweepFile>& sweeps, const fs::path& dir, const FiguresOptions& opt) {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int workers = opt.workers > 0 ? opt.workers : cores;
  Throughputs rate;
  try {
    rate = measure_throughput(prof, opt.backend);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "jamdem: error: %s\n", e.what());
    return std::nullopt;
  }
  double total_ps = 0, total_s = 0;  // particle-steps, and their seconds on one task's core
  std::size_t pending = 0, all = 0;
  std::printf(
      "jamdem figures, profile %s: %d disks, strain rates %s, %d samples (p(phi)) and %d (moduli), "
      "relaxations up to %d steps\n",
      prof.name.c_str(), prof.count, list(prof.rates).c_str(), prof.samples_curves, prof.samples_moduli,
      prof.max_relax_steps);
  for (std::size_t k = 0; k < specs.size(); ++k) {
    SweepPlan plan;
    std::vector<std::size_t> todo;
    try {
      plan = plan_sweep(specs[k]);
      todo = pending_tasks(plan, (dir / (sweeps[k].name + ".h5")).string());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "jamdem: error: %s\n", e.what());
      return std::nullopt;
    }
    double ps = 0;
    for (auto t : todo) {
      const ProjectedSteps st = projected_particle_steps(plan.tasks[t].scene);
      ps += st.compaction + st.relaxation;
      total_s += projected_seconds(st, rate);
    }
    std::printf("  %-12s %4zu tasks, %4zu to run, %.3g particle-steps\n", sweeps[k].name.c_str(), plan.tasks.size(),
                todo.size(), ps);
    total_ps += ps;
    pending += todo.size();
    all += plan.tasks.size();
  }
  const double eff =
      static_cast<double>(std::min<std::size_t>(static_cast<std::size_t>(workers), std::max<std::size_t>(pending, 1)));
  const double projected = total_s / eff;
  std::printf(
      "  projected run time %s: %.3g particle-steps at %.3g particle-steps/s per task (measured, backend %s: "
      "%.3g dense, %.3g in the gas a compaction starts from) x %d tasks at once\n",
      fmt_seconds(projected).c_str(), total_ps, total_s > 0 ? total_ps / total_s : 0.0, opt.backend.c_str(), rate.dense,
      rate.sparse, static_cast<int>(eff));
  std::fflush(stdout);
  return projected;
}

// Runs (or resumes) the sweeps: 0, 3 when a task failed, nothing when a sweep could not
// run (printed).
std::optional<int> run_sweeps(const std::vector<SweepSpec>& specs, const std::vector<SweepFile>& sweeps,
                              const fs::path& dir, const FiguresOptions& opt, double projected) {
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < specs.size(); ++k) {
    SweepOptions so;
    so.out = (dir / (sweeps[k].name + ".h5")).string();
    so.workers = opt.workers;
    so.backend = opt.backend;
    so.quiet = opt.quiet;
    try {
      const SweepResult r = run_sweep(specs[k], so);
      if (r.failed() > 0) {
        std::fprintf(stderr, "jamdem figures: %s: %zu of %zu tasks failed (see /summary/message)\n",
                     sweeps[k].name.c_str(), r.failed(), r.tasks.size());
        status = 3;
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "jamdem: error: %s\n", e.what());
      return std::nullopt;
    }
  }
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("  ran in %s (projected %s)\n", fmt_seconds(el).c_str(), fmt_seconds(projected).c_str());
  return status;
}

// The figures and tables drawn by the script next to the binary from the result files in
// dir: status as it was, or Exit::NoPlot when the script is missing or fails.
int draw_figures(const fs::path& dir, int status) {
  const fs::path script = plot_script();
  if (!fs::exists(script) || !fs::exists("/usr/bin/python3")) {
    std::fprintf(stderr, "jamdem: error: no figures: needs /usr/bin/python3 and %s (the sweep results are written)\n",
                 script.c_str());
    return code(Exit::NoPlot);
  }
  const std::vector<std::string> argv{"/usr/bin/python3", script.string(), dir.string()};
  if (!run_child(argv).ok()) {
    std::fprintf(stderr, "jamdem: error: the plot script failed: %s (the sweep results are written)\n",
                 shell_quoted(argv).c_str());
    return code(Exit::NoPlot);
  }
  return status;
}

}  // namespace

int figures_command(const FiguresOptions& opt) {
  FiguresProfile prof;
  try {
    prof = figures_profile(opt.profile);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "jamdem: error: --profile: %s\n", e.what());
    return 2;
  }
  const fs::path dir = opt.out;
  // every file this call writes is checked, and the folder locked, before anything runs
  std::unique_ptr<FileLock> lock;
  try {
    const auto outs = figures_outputs(opt);
    lock = claim_output_folder(opt.out, outs, opt.overwrite, "another jamdem figures or accuracy");
    if (opt.overwrite && !opt.plot_only && !opt.dry_run) remove_foreign_results(outs);
  } catch (const Error& e) {
    std::fprintf(stderr, "jamdem: error: %s\n", e.what());
    return code(e.status());
  }
  const auto sweeps = sweep_files(prof);
  int status = 0;
  if (!opt.plot_only) {
    const auto specs = write_sweeps(prof, sweeps, dir);
    if (!specs) return 2;
    const auto projected = project(prof, *specs, sweeps, dir, opt);
    if (!projected) return 2;
    if (opt.dry_run) return 0;
    const auto ran = run_sweeps(*specs, sweeps, dir, opt, *projected);
    if (!ran) return 2;
    status = *ran;
  }
  return draw_figures(dir, status);
}

}  // namespace jamdem
