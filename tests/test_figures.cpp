// `jamdem figures` (driver/figures.hpp, docs/results.md) on its smoke profile: the sweeps
// run, the figures and tables appear with numbers in them, and a second call reuses the
// result files instead of running again.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "driver/figures.hpp"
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

}  // namespace

TEST(Figures, ProfilesAreWhatTheDocsSay) {
  const auto q = figures_profile("quick");
  EXPECT_EQ(q.count, 1000);
  EXPECT_EQ(q.rates.size(), 6u);
  EXPECT_EQ(q.rates.back(), 1.1e-5);
  EXPECT_EQ(q.samples_moduli, 4);
  const auto p = figures_profile("paper");
  EXPECT_EQ(p.samples_curves, 20);
  EXPECT_EQ(p.samples_moduli, 40);
  EXPECT_EQ(p.rates.back(), 1e-6);
  EXPECT_THROW(figures_profile("fast"), std::invalid_argument);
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
  const std::string md = slurp(out / "results.md");
  const double phi_c0 = table_value(md, "phi_c(mu = 0), every rate pooled", "mu=0");
  EXPECT_GT(phi_c0, 0.6) << md;
  EXPECT_LT(phi_c0, 0.9) << md;
  const double E = table_value(md, "E", "slip literal");
  EXPECT_GT(E, 0.0) << md;
  EXPECT_TRUE(std::isfinite(table_value(md, "E_max / E_min", "slip truncate"))) << md;
  EXPECT_TRUE(std::isfinite(table_value(md, "psi_6", "slip literal"))) << md;
  EXPECT_NE(md.find("## Error vs run time"), std::string::npos) << md;
  // again: every task is in the result files, nothing runs, the tables are the same
  const auto again = jamdem::test::run_bin_argv(d, {"figures", "--profile", "smoke", "--out", name, "--quiet"});
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_NE(again.out.find("0 to run"), std::string::npos) << again.out;
  const std::string md2 = slurp(out / "results.md");
  // CPU times are the same numbers read back; every estimate too
  EXPECT_EQ(md, md2);
}
