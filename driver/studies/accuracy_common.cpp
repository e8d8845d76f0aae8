// The tools every problem of the accuracy study uses: the methods and the dt grid they run
// over, the limit each method is measured against, stepping under the guards, the CPU-time
// clock and the result table.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <sstream>

#include "backends/backend.hpp"
#include "driver/base/atomic_file.hpp"
#include "driver/output/output_policy.hpp"
#include "driver/scene/check.hpp"
#include "driver/scene/scene.hpp"
#include "driver/scene/setup.hpp"
#include "driver/studies/accuracy_internal.hpp"
#include "kernels/guards.hpp"

namespace jamdem::accuracy_study {

double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string num(double x, int prec) {
  if (std::isnan(x)) return "nan";
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", prec, x);
  return b;
}

std::vector<Method> all_methods() {
  std::vector<Method> m{{IntegratorKind::Verlet, 1}};
  for (int k = 1; k <= kMaxAdamsOrder; ++k) m.push_back({IntegratorKind::Adams, k});
  return m;
}

void set_method(System& s, const Method& m, double dt) {
  s.integ.kind = m.kind;
  s.integ.order = m.kind == IntegratorKind::Adams ? m.order : 1;
  s.integ.dt = dt;
  s.integ.resize(s.p.n);
}

bool advance(System& s, Backend& b, std::uint64_t steps) {
  const GuardLimits lim;
  for (std::uint64_t k = 0; k < steps; ++k) {
    b.step(s);
    if ((k + 1) % 50 == 0 || k + 1 == steps)
      if (check_guards(s, lim)) return false;
  }
  return true;
}

double paper_limit(const Method& m) {
  static const SceneStability st = [] {
    const Scene sc = parse_scene(kDefaultScene, "<default scene>", {});
    System s;
    build_system(sc, s);
    return scene_stability(sc, s);
  }();
  for (const ModeLimit& l : st.limits)
    if (l.method.kind == m.kind && l.method.order == m.order) return l.dt_crit;
  return kNaN;
}

std::vector<DtPoint> dt_grid(int k_lo, int k_hi, double limit) {
  std::vector<DtPoint> g;
  for (int k = k_lo; k <= k_hi; ++k)
    g.push_back({kPaperDt * std::ldexp(1.0, k), k == 0 ? "paper dt" : "paper dt x 2^" + std::to_string(k)});
  g.push_back({0.9 * limit, "0.9 x limit"});
  g.push_back({1.1 * limit, "1.1 x limit"});
  std::stable_sort(g.begin(), g.end(), [](const DtPoint& a, const DtPoint& b) { return a.dt < b.dt; });
  return g;
}

void Table::write(const std::filesystem::path& csv, std::ostream& md, const std::string& title) const {
  std::ostringstream c;
  c << text_marker("csv", "accuracy (docs/accuracy.md)");  // a comment line to the tools that read it
  for (std::size_t k = 0; k < header.size(); ++k) c << (k ? "," : "") << header[k];
  c << "\n";
  for (const auto& r : rows) {
    for (std::size_t k = 0; k < r.size(); ++k) c << (k ? "," : "") << r[k];
    c << "\n";
  }
  write_file_atomic(csv.string(), c.str());
  md << "\n## " << title << "\n\n|";
  for (const auto& h : header) md << " " << h << " |";
  md << "\n|";
  for (std::size_t k = 0; k < header.size(); ++k) md << "---|";
  md << "\n";
  for (const auto& r : rows) {
    md << "|";
    for (const auto& v : r) md << " " << v << " |";
    md << "\n";
  }
}

}  // namespace jamdem::accuracy_study
