// `jamdem accuracy`: the study put together (docs/accuracy.md): the problems asked for, the
// recommended dt per method from their tables, accuracy.md and the plot script.
#include "driver/studies/accuracy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/base/errors.hpp"
#include "driver/base/spawn.hpp"
#include "driver/studies/accuracy_internal.hpp"

namespace jamdem {

using namespace accuracy_study;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Per method, the largest dt (below 0.9 of the limit) at which a problem's error is within
// its tolerance at that dt and at every smaller dt of the grid. columns: the error column
// and the tolerance column (or a fixed tolerance).
struct Criterion {
  const Table* table;
  std::string name, column, tol_column;
  double tol;
};
double column_value(const Table& t, const std::vector<std::string>& row, const std::string& col) {
  for (std::size_t k = 0; k < t.header.size(); ++k)
    if (t.header[k] == col) return row[k] == "nan" ? kNaN : std::stod(row[k]);
  return kNaN;
}
double largest_good_dt(const Criterion& c, const std::string& method) {
  std::vector<std::pair<double, bool>> pts;
  for (const auto& row : c.table->rows) {
    if (row[0] != method || column_value(*c.table, row, "dt_over_limit") > 0.91) continue;
    const double err = std::fabs(column_value(*c.table, row, c.column));
    const double tol = c.tol_column.empty() ? c.tol : column_value(*c.table, row, c.tol_column);
    pts.push_back({column_value(*c.table, row, "dt"), row.back() == "ok" && err <= tol});
  }
  std::sort(pts.begin(), pts.end());
  double best = kNaN;
  for (const auto& [dt, ok] : pts) {
    if (!ok) break;
    best = dt;
  }
  return best;
}

void recommend(const std::vector<Criterion>& cs, std::ostream& md);

// The same table as text for stdout (the study's result in a few lines).
void recommend(const std::vector<Criterion>& cs, std::ostream& md, std::ostream& text) {
  text << "recommended dt per method (the largest dt of the grid within every tolerance):\n  " << std::left
       << std::setw(9) << "method";
  for (const auto& c : cs) text << "  " << std::setw(16) << c.name;
  text << "  " << std::setw(12) << "recommended"
       << "  paper dt 0.022 within all?\n";
  for (const Method& m : all_methods()) {
    text << "  " << std::setw(9) << m.name();
    double rec = std::numeric_limits<double>::infinity();
    for (const auto& c : cs) {
      const double d = largest_good_dt(c, m.name());
      text << "  " << std::setw(16) << num(d, 4);
      rec = std::isnan(d) ? kNaN : std::min(rec, d);
    }
    text << "  " << std::setw(12) << num(rec, 4) << "  " << (rec >= 0.0219 ? "yes" : "no") << "\n";
  }
  recommend(cs, md);
}

void recommend(const std::vector<Criterion>& cs, std::ostream& md) {
  md << "\n## Recommended dt\n\nPer method, the largest dt of the grid (at most 0.9 of the limit) at "
        "which every problem run is within its tolerance, at that dt and at every smaller one: ";
  for (std::size_t k = 0; k < cs.size(); ++k)
    md << (k ? "; " : "") << cs[k].name << ": " << cs[k].column
       << " <= " << (cs[k].tol_column.empty() ? num(cs[k].tol) : cs[k].tol_column);
  md << ".\n\n| method |";
  for (const auto& c : cs) md << " " << c.name << " |";
  md << " recommended dt | paper dt 0.022 within all? |\n|---|";
  for (std::size_t k = 0; k < cs.size(); ++k) md << "---|";
  md << "---|---|\n";
  for (const Method& m : all_methods()) {
    md << "| " << m.name() << " |";
    double rec = std::numeric_limits<double>::infinity();
    for (const auto& c : cs) {
      const double d = largest_good_dt(c, m.name());
      md << " " << num(d, 4) << " |";
      rec = std::isnan(d) ? kNaN : std::min(rec, d);
    }
    md << " " << num(rec, 4) << " | " << (rec >= 0.0219 ? "yes" : "no") << " |\n";
  }
}

}  // namespace

std::vector<OutputPath> accuracy_outputs(const AccuracyOptions& opt) {
  namespace fs = std::filesystem;
  const bool all = opt.only.empty();
  const fs::path dir = opt.out;
  std::vector<OutputPath> out;
  auto add = [&](const std::string& name, const char* kind) { out.push_back({(dir / name).string(), kind, "--out"}); };
  // the tables of each problem (its Table::write) and the plot bench/plot_accuracy.py draws of each
  const std::pair<const char*, bool> tables[] = {{"collisions", all || opt.only == "collisions"},
                                                 {"trajectory", all || opt.only == "trajectory"},
                                                 {"horizon", all || opt.only == "trajectory"},
                                                 {"pressure", all || opt.only == "pressure"}};
  for (const auto& [name, runs] : tables)
    if (runs) add(std::string(name) + ".csv", "csv");
  add("accuracy.md", "md");
  if (!opt.no_plot)
    for (const auto& [name, runs] : tables) {
      std::error_code ec;
      if (runs || fs::exists(dir / (std::string(name) + ".csv"), ec)) add(std::string(name) + ".png", "png");
    }
  return out;
}

int accuracy_command(const AccuracyOptions& opt) {
  try {
    make_backend(opt.backend, 1);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 2;
  }
  // every file this call writes is checked, and the folder locked, before anything runs
  std::unique_ptr<FileLock> lock;
  try {
    lock = claim_output_folder(opt.out, accuracy_outputs(opt), opt.overwrite, "another jamdem figures or accuracy");
  } catch (const Error& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return code(e.status());
  }
  const auto t0 = Clock::now();
  std::ostringstream md;
  md << text_marker("md", "accuracy (docs/accuracy.md)") << "# jamdem accuracy" << (opt.quick ? " --quick" : "")
     << "\n\nWork-precision study (docs/accuracy.md): "
        "error against run time (backend "
     << opt.backend
     << ", one thread; the CPU time of the thread, which is the wall time on an idle core) per method and time step. "
        "Methods: verlet (velocity Verlet), "
        "adams-m (Adams-Bashforth-Moulton PEC with m stored derivatives, order m+1). "
        "dt_over_limit is dt over the method's critical time step for the paper's scene as "
        "jamdem check computes and jamdem run enforces it (the stiffest of the isolated contacts "
        "and of the collective modes of a dense packing): 1.1 x limit is run on purpose, to show "
        "what happens above it.\n\nLimits:";
  for (const Method& m : all_methods()) md << " " << m.name() << " " << num(paper_limit(m), 4) << ";";
  md << "\n";
  std::ostream& log = std::cerr;
  const bool all = opt.only.empty();
  std::ostringstream table;
  try {
    Table a, b, c;
    std::vector<Criterion> cs;
    if (all || opt.only == "collisions") {
      a = study_collisions(opt, md, log);
      cs.push_back({&a, "(a) collisions", "e_err_mean", "", 0.01});
    }
    if (all || opt.only == "trajectory") {
      b = study_trajectory(opt, md, log);
      cs.push_back({&b, "(b) trajectory", "err_rms", "", 1e-4});
    }
    if (all || opt.only == "pressure") {
      c = study_pressure(opt, md, log);
      cs.push_back({&c, "(c) pressure", "bias", "ref_se", 0});
    }
    recommend(cs, md, table);
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: accuracy study failed: " << e.what() << "\n";
    return 3;
  }
  md << "\nTotal wall time " << num(seconds_since(t0), 3) << " s.\n";
  const auto md_path = std::filesystem::path(opt.out) / "accuracy.md";
  try {
    write_file_atomic(md_path.string(), md.str());
  } catch (const AtomicWriteError& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return 3;
  }
  std::printf("%sjamdem accuracy: tables in %s (accuracy.md, *.csv), %.1f s\n", table.str().c_str(), opt.out.c_str(),
              seconds_since(t0));
  if (opt.no_plot) return 0;
  const std::string script = JAMDEM_PLOT_ACCURACY;
  if (!std::filesystem::exists(script) || !std::filesystem::exists("/usr/bin/python3")) {
    std::fprintf(stderr, "jamdem: no plots: needs /usr/bin/python3 and %s\n", script.c_str());
    return code(Exit::NoPlot);  // the tables are written, the pictures are not (as figures)
  }
  const std::vector<std::string> argv{"/usr/bin/python3", script, opt.out};
  if (!run_child(argv).ok()) {
    std::fprintf(stderr, "jamdem: the plot script failed: %s\n", shell_quoted(argv).c_str());
    return code(Exit::NoPlot);
  }
  return 0;
}

}  // namespace jamdem
