// `jamdem figures` (driver/studies/figures.hpp, docs/results.md) on its smoke profile: the sweeps
// run, the figures and tables appear with numbers in them, and a second call reuses the
// result files instead of running again.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "driver/output/output_policy.hpp"
#include "driver/studies/figures.hpp"
#include "tests/bin_util.hpp"

using namespace jamdem;
using namespace jamdem::test;

namespace {

// The value column of the first row of results.md whose quantity and series match.
double table_value(const std::string& md, const std::string& quantity, const std::string& series) {
  const std::string head = "| " + quantity + " | " + series + " |";
  const auto at = md.find(head);
  if (at == std::string::npos) return std::nan("");
  std::string row = md.substr(at, md.find('\n', at) - at);
  // | quantity | series | rate | value | ...
  std::size_t pos = 0;
  for (int bar = 0; bar < 4; ++bar) pos = row.find('|', pos) + 1;
  return std::strtod(row.c_str() + pos, nullptr);
}

// The cells of a Markdown table row "| a | b |", trimmed.
std::vector<std::string> row_cells(const std::string& line) {
  std::vector<std::string> out;
  std::size_t pos = line.find('|');
  while (pos != std::string::npos) {
    const std::size_t next = line.find('|', pos + 1);
    if (next == std::string::npos) break;
    std::string c = line.substr(pos + 1, next - pos - 1);
    const auto b = c.find_first_not_of(' '), e = c.find_last_not_of(' ');
    out.push_back(b == std::string::npos ? "" : c.substr(b, e - b + 1));
    pos = next;
  }
  return out;
}

// The table of docs/results.md whose first heading is `first_heading`: its rows, in order,
// each a map from column heading to cell.
std::vector<std::map<std::string, std::string>> doc_table(const std::string& md, const std::string& first_heading) {
  std::vector<std::map<std::string, std::string>> rows;
  std::istringstream in(md);
  std::string line;
  std::vector<std::string> head;
  while (std::getline(in, line)) {
    if (head.empty()) {
      if (line.rfind("| " + first_heading + " |", 0) == 0) head = row_cells(line);
      continue;
    }
    if (line.rfind("|", 0) != 0) break;        // the table ends
    if (line.rfind("|---", 0) == 0) continue;  // the separator
    const auto c = row_cells(line);
    std::map<std::string, std::string> row;
    for (std::size_t k = 0; k < head.size() && k < c.size(); ++k) row[head[k]] = c[k];
    rows.push_back(row);
  }
  return rows;
}

// A number as the docs write it: "1.42e-3", "200,000" (thousands separated by commas).
double doc_number(std::string s, const std::string& what) {
  std::erase(s, ',');
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0') ADD_FAILURE() << what << ": '" << s << "' is not a number";
  return v;
}

// The first match of `re` in `text`, group 1 ("" and a failure when none).
std::string doc_match(const std::string& text, const std::string& re, const std::string& what) {
  std::smatch m;
  if (std::regex_search(text, m, std::regex(re))) return m[1];
  ADD_FAILURE() << what << ": '" << text << "' does not match " << re;
  return "";
}

}  // namespace

// docs/results.md, "What is run", states each profile in a table (strain rates, samples,
// relaxation budget, tasks) and the disk count, the p(phi) targets and the biaxial
// increments in the text and sweep table above it. Each number there is read from the page
// and compared with what figures_profile returns.
TEST(Figures, ProfilesAreWhatTheDocsSay) {
  const std::string doc = std::string(JAMDEM_SOURCE_DIR) + "/docs/results.md";
  const std::string md = slurp(doc);
  ASSERT_FALSE(md.empty()) << doc;
  const auto rows = doc_table(md, "profile");
  ASSERT_FALSE(rows.empty()) << doc << ": no '| profile | ...' table";
  // "All tasks: the paper's model (1000 bidisperse disks, ...": every profile's count unless
  // its row says otherwise
  const int all_count = static_cast<int>(doc_number(doc_match(md, R"(\((\d+) bidisperse disks)", "disks"), "disks"));

  std::set<std::string> documented;
  std::vector<double> above;  // the previous row's rates ("the above with ...")
  for (const auto& row : rows) {
    for (const char* col : {"profile", "strain rates", "samples (p(phi) / moduli)", "relaxation budget", "tasks"})
      ASSERT_TRUE(row.count(col)) << doc << ": the profile table has no column '" << col << "'";
    std::string name = row.at("profile");
    std::erase(name, '`');
    documented.insert(name);
    SCOPED_TRACE(doc + ", profile " + name);
    FiguresProfile p;
    ASSERT_NO_THROW(p = figures_profile(name)) << "documented but not a profile";

    // strain rates: "1e-2, 1.42e-3, ...", optionally ending in "150 disks", or "the above
    // with 1e-5, 3.16e-6, 1e-6 in place of 1.1e-5"
    std::vector<double> rates;
    int count = all_count;
    const std::string rates_cell = row.at("strain rates");
    std::smatch m;
    std::string list = rates_cell;
    std::string replaced;
    if (std::regex_match(rates_cell, m, std::regex(R"(the above with (.*) in place of (\S+))"))) {
      list = m[1];
      replaced = m[2];
    }
    std::vector<double> listed;
    std::istringstream items(list);
    for (std::string item; std::getline(items, item, ',');) {
      item.erase(0, item.find_first_not_of(' '));
      if (item.size() > 6 && item.ends_with(" disks"))
        count = static_cast<int>(doc_number(item.substr(0, item.size() - 6), "disks"));
      else
        listed.push_back(doc_number(item, "strain rate"));
    }
    if (replaced.empty()) {
      rates = listed;
    } else {
      const double r = doc_number(replaced, "strain rate");
      bool found = false;
      for (double a : above) {
        if (a == r) {
          rates.insert(rates.end(), listed.begin(), listed.end());
          found = true;
        } else {
          rates.push_back(a);
        }
      }
      EXPECT_TRUE(found) << replaced << " is not in the row above";
    }
    above = rates;
    EXPECT_EQ(p.rates, rates) << "strain rates: " << rates_cell;
    EXPECT_EQ(p.count, count) << "disks";

    // samples: "20 / 40 (the paper's)"
    const std::string samples = row.at("samples (p(phi) / moduli)");
    EXPECT_EQ(p.samples_curves, doc_number(doc_match(samples, R"(^(\d+) /)", "samples"), "samples")) << samples;
    EXPECT_EQ(p.samples_moduli, doc_number(doc_match(samples, R"(^\d+ / (\d+))", "samples"), "samples")) << samples;

    // relaxation budget: "to static (guard 200,000 steps)", "1,500 steps"
    const std::string budget = row.at("relaxation budget");
    EXPECT_EQ(p.max_relax_steps, doc_number(doc_match(budget, R"((\d[\d,]*) steps)", "budget"), "budget")) << budget;

    // tasks: the sweep table's grids, curves_mu0 over the strain rates, curves_mu04 and
    // moduli over 2 slip rules x the strain rates (the dry-run test reads the code's count)
    const int tasks = static_cast<int>(p.rates.size()) * (p.samples_curves * (1 + 2) + p.samples_moduli * 2);
    EXPECT_EQ(tasks, doc_number(row.at("tasks"), "tasks")) << row.at("tasks");
  }

  // the table names every profile there is (the error lists them) and no other
  std::set<std::string> known;
  try {
    figures_profile("fast");
    ADD_FAILURE() << "'fast' is not a profile";
  } catch (const std::invalid_argument& e) {
    const std::string allowed = doc_match(e.what(), R"(allowed: (.*))", "the error");
    std::istringstream names(allowed);
    for (std::string n; std::getline(names, n, ',');) known.insert(n.substr(n.find_first_not_of(' ')));
  }
  EXPECT_EQ(documented, known) << doc << ": the profile table";

  // the sweep table (the quick profile, whose figures the page shows): "relaxed forks at 14
  // targets phi = 0.76 .. 0.87", "eps_yy = 0.01 in 5 increments"
  const auto q = figures_profile("quick");
  const std::string targets = doc_match(md, R"(relaxed forks at ([^|]*targets[^|]*\d))", "targets");
  EXPECT_EQ(q.phi_targets.size(), doc_number(doc_match(targets, R"(^(\d+) targets)", "targets"), "targets")) << targets;
  EXPECT_EQ(q.phi_targets.front(), doc_number(doc_match(targets, R"(phi = ([\d.]+) \.\.)", "targets"), "targets"))
      << targets;
  EXPECT_EQ(q.phi_targets.back(), doc_number(doc_match(targets, R"(\.\. ([\d.]+)$)", "targets"), "targets")) << targets;
  EXPECT_EQ(q.biaxial_increments, doc_number(doc_match(md, R"(in (\d+) increments)", "increments"), "increments"));
}

TEST(Figures, DryRunPrintsTheProjectionAndRunsNothing) {
  const TempDir d("figures_dry");
  const auto r = run_bin(d, "figures --profile paper --out out --dry-run");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("projected run time"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("moduli"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(d.path() / "out" / "moduli.toml"));
  EXPECT_TRUE(fs::exists(d.path() / "out" / "scene_curves.toml"));
  EXPECT_FALSE(fs::exists(d.path() / "out" / "moduli.h5")) << "a dry run runs nothing";
  // the paper's sample counts: 8 rates x 2 slip rules x 40 samples
  EXPECT_NE(r.out.find(" 640 tasks"), std::string::npos) << r.out;
}

// The folder's name has quotes, `$()`, `;`, a newline and non-ASCII: the plot script gets
// it as it is spelt (no shell), and nothing named INJECTED appears.
TEST(Figures, SmokeProfileDrawsEveryFigureAndReusesItsResults) {
  const TempDir d("figures_smoke");
  const std::string name = "o'u\"t $(touch INJECTED) ;touch INJECTED; \xc3\xbc\nx";
  const auto r = jamdem::test::run_bin_argv(d, {"figures", "--profile", "smoke", "--out", name, "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  const fs::path out = d.path() / name;
  for (const auto& e : fs::recursive_directory_iterator(d.path()))
    EXPECT_NE(e.path().filename().string(), "INJECTED") << e.path();
  for (const char* f : {"fig2_p_phi", "fig3_phi_c", "fig4_moduli", "fig5_psi6", "error_vs_time"})
    for (const char* ext : {".png", ".svg"}) EXPECT_GT(fs::file_size(out / (std::string(f) + ext)), 1000u) << f << ext;
  for (const char* f : {"curves_mu0.h5", "curves_mu04.h5", "moduli.h5", "results.csv", "results.md"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  // every file written is one the output policy checks, and says it is jamdem's, so the
  // call below may replace it
  FiguresOptions opt;
  opt.profile = "smoke";
  opt.out = out.string();
  std::set<std::string> listed;
  for (const OutputPath& o : figures_outputs(opt)) {
    listed.insert(fs::path(o.path).filename().string());
    EXPECT_TRUE(jamdem_file(o.path, o.kind)) << o.path << " is not jamdem's " << o.kind;
  }
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string f = e.path().filename().string();
    if (!f.ends_with(".lock") && !f.ends_with(".tasks")) {
      EXPECT_TRUE(listed.count(f)) << f << " is not checked";
    }
  }
  const std::string md = slurp(out / "results.md");
  const double phi_c0 = table_value(md, "phi_c(mu = 0), every rate pooled", "mu=0");
  EXPECT_GT(phi_c0, 0.6) << md;
  EXPECT_LT(phi_c0, 0.9) << md;
  const double E = table_value(md, "E", "slip literal");
  EXPECT_GT(E, 0.0) << md;
  EXPECT_TRUE(std::isfinite(table_value(md, "E_max / E_min", "slip truncate"))) << md;
  EXPECT_TRUE(std::isfinite(table_value(md, "psi_6", "slip literal"))) << md;
  EXPECT_NE(md.find("## Error vs run time"), std::string::npos) << md;
  std::map<std::string, std::string> pictures;
  for (const char* f : {"fig2_p_phi", "fig3_phi_c", "fig4_moduli", "fig5_psi6", "error_vs_time"})
    for (const char* ext : {".png", ".svg"}) pictures[std::string(f) + ext] = slurp(out / (std::string(f) + ext));
  // again: every task is in the result files, nothing runs, the tables are the same
  const auto again = jamdem::test::run_bin_argv(d, {"figures", "--profile", "smoke", "--out", name, "--quiet"});
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_NE(again.out.find("0 to run"), std::string::npos) << again.out;
  const std::string md2 = slurp(out / "results.md");
  // CPU times are the same numbers read back; every estimate too
  EXPECT_EQ(md, md2);
  // the same results draw the same bytes: no date or random ids in the SVGs, nor in the PNGs
  for (const char* f : {"fig2_p_phi", "fig3_phi_c", "fig4_moduli", "fig5_psi6", "error_vs_time"})
    for (const char* ext : {".png", ".svg"})
      EXPECT_EQ(pictures[std::string(f) + ext], slurp(out / (std::string(f) + ext))) << f << ext << " changed";
}

// The smoke profile's figures are fit to print (tests/figure_checks.py: no title, no "Fig."
// heading, every text at least 8 pt, no colliding tick labels, no legend or inset over the
// data) and every one says it is not of the paper's statistics; no "phi" or "mu" spelled out.
TEST(Figures, SmokeFiguresAreFitToPrintAndSayTheyAreTheSmokeProfile) {
  if (!test::python_imports("matplotlib, h5py")) GTEST_SKIP() << "no matplotlib and h5py for /usr/bin/python3";
  const TempDir d("figures_print");
  ASSERT_EQ(run_bin(d, "figures --profile smoke --out out --quiet").rc, 0);
  const std::string script = (fs::path(JAMDEM_BIN).parent_path() / "jamdem_figures.py").string();
  const auto c = jamdem::test::figure_checks(
      d, {"--require-all", "smoke profile, N = 150: not the paper's statistics", "--forbid", R"((?<!\\)\bphi)",
          "--forbid", R"((?<!\\)\bmu\b)", "--forbid", R"(\brate \d)", "--", script, (d.path() / "out").string()});
  EXPECT_EQ(c.rc, 0) << c.out << c.err;
  EXPECT_NE(c.out.find("10 figures checked, 0 problems"), std::string::npos) << c.out;
}
