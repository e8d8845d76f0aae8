// Problem (a) of the accuracy study: binary head-on collisions of the paper's contact types,
// restitution and contact time against the closed forms of the linear spring-dashpot.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "backends/backend.hpp"
#include "driver/studies/accuracy_internal.hpp"

namespace jamdem {

namespace accuracy_study {

namespace {

constexpr double kLarge = 1.0, kSmall = 1.0 / 1.4;

struct PairCase {
  const char* name;
  double di, dj;
};
const PairCase kPairs[] = {{"1-1", kLarge, kLarge},
                           {"0.714-0.714", kSmall, kSmall},
                           {"1-0.714", kLarge, kSmall},
                           {"1-wall", kLarge, 0.0},
                           {"0.714-wall", kSmall, 0.0}};

}  // namespace

Table study_collisions(const AccuracyOptions& opt, std::ostream& md, std::ostream& log) {
  const int phases = opt.quick ? 8 : 32;
  const ContactParams law{};
  Table t;
  t.header = {"method",     "dt",         "dt_label", "dt_over_limit", "e_err_max",
              "e_err_mean", "tc_err_max", "seconds",  "status"};
  for (const Method& m : all_methods()) {
    const double limit = paper_limit(m);
    for (const DtPoint& p : dt_grid(opt.quick ? -4 : -6, 1, limit)) {
      const double t0 = thread_seconds();
      double worst = 0, sum = 0, tc_worst = 0;
      int count = 0;
      bool ended = true;
      for (const PairCase& pc : kPairs) {
        const double mi = std::numbers::pi * pc.di * pc.di / 4;
        const double mj = std::numbers::pi * pc.dj * pc.dj / 4;
        const double meff = pc.dj > 0 ? mi * mj / (mi + mj) : mi;
        const double gam = law.eta_n / (2 * meff), w = std::sqrt(law.kn / meff - gam * gam);
        const double e_c = std::exp(-std::numbers::pi * gam / w), tc_c = std::numbers::pi / w;
        for (int ph = 0; ph < phases; ++ph) {
          const CollisionResult r = head_on(law, m, p.dt, pc.di, pc.dj, (ph + 0.5) / phases, opt.backend);
          ended = ended && r.ended;
          const double err = std::fabs(r.restitution - e_c) / e_c;
          worst = std::max(worst, err);
          sum += err;
          tc_worst = std::max(tc_worst, std::fabs(r.contact_time - tc_c) / tc_c);
          ++count;
        }
      }
      const double sec = thread_seconds() - t0;
      const bool ok = ended && std::isfinite(worst);
      t.rows.push_back({m.name(), num(p.dt), p.label, num(p.dt / limit, 3), ok ? num(worst, 3) : "nan",
                        ok ? num(sum / count, 3) : "nan", ok ? num(tc_worst, 3) : "nan", num(sec, 3),
                        ok ? "ok" : "failed"});
      log << "  collisions " << m.name() << " dt " << num(p.dt, 4) << ": e error max " << num(worst, 3) << ", "
          << num(sec, 3) << " s\n";
    }
  }
  md << "\n(a) Binary head-on collisions at relative speed 1, five contact types of the paper's "
        "scene, "
     << phases
     << " start phases per step each; e_err is |e - e_closed|/e_closed (worst and mean "
        "over types and phases), tc_err the relative error of the contact time.\n";
  t.write(std::filesystem::path(opt.out) / "collisions.csv", md, "(a) binary collisions");
  return t;
}

}  // namespace accuracy_study

using accuracy_study::kNaN;
using accuracy_study::set_method;

CollisionResult head_on(const ContactParams& law, const Method& method, double dt, double di, double dj, double phase,
                        const std::string& backend, double speed) {
  const double width = 20.0, mid = 0.5 * width, gap = (10.0 + phase) * dt * speed;
  System s;
  const bool wall = !(dj > 0);
  s.p.resize(wall ? 1 : 2);
  if (wall) {
    s.p.x[0] = mid;
    s.p.y[0] = 0.5 * di + gap;
    s.p.vy[0] = -speed;
  } else {
    const double rsum = 0.5 * (di + dj);
    s.p.x[0] = mid - 0.5 * (rsum + gap);
    s.p.x[1] = mid + 0.5 * (rsum + gap);
    s.p.y[0] = s.p.y[1] = mid;
    s.p.vx[0] = 0.5 * speed;
    s.p.vx[1] = -0.5 * speed;
    s.p.id[1] = 1;
  }
  s.p.id[0] = 0;
  s.p.set_disk(0, di, 1.0);
  if (!wall) s.p.set_disk(1, dj, 1.0);
  s.box = Box{0.0, width, 0.0, width};
  s.law = law;
  s.prepare();
  set_method(s, method, dt);
  auto b = make_backend(backend, 1);
  auto slot = [&](std::uint32_t id) { return s.p.id[0] == id ? 0u : 1u; };
  auto overlap = [&] {
    const auto a = slot(0);
    if (wall) return 0.5 * di - s.p.y[a];
    const auto c = slot(1);
    return 0.5 * (di + dj) - std::hypot(s.p.x[a] - s.p.x[c], s.p.y[a] - s.p.y[c]);
  };
  auto vrel = [&] { return wall ? s.p.vy[slot(0)] : s.p.vx[slot(0)] - s.p.vx[slot(1)]; };
  const double v0 = vrel();
  CollisionResult r;
  double prev = overlap(), t_start = -1, t_end = -1;
  int after = 0;
  const auto max_steps = static_cast<std::uint64_t>(60.0 / dt) + 100;
  for (std::uint64_t k = 1; k <= max_steps; ++k) {
    b->step(s);
    const double cur = overlap();
    if (!std::isfinite(cur)) break;
    r.max_overlap = std::max(r.max_overlap, cur);
    if (cur > 0.0 && t_start < 0) t_start = dt * ((k - 1) + (-prev) / (cur - prev));
    if (cur <= 0.0 && prev > 0.0 && t_end < 0) t_end = dt * ((k - 1) + prev / (prev - cur));
    prev = cur;
    // Adams keeps the contact force in its history for `order` steps after the contact.
    if (t_end >= 0 && ++after > 20) break;
  }
  r.ended = t_start >= 0 && t_end >= 0;
  r.restitution = -vrel() / v0;
  r.contact_time = r.ended ? t_end - t_start : kNaN;
  return r;
}

}  // namespace jamdem
