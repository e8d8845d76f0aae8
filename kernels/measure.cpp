#include "kernels/measure.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "kernels/reduction.hpp"
#include "kernels/observe.hpp"
#include "kernels/step_kernels.hpp"

namespace jamdem {

namespace {

// Primitive of sqrt(r^2 - x^2) on [-r, r].
double prim(double x, double r) {
  const double q = std::max(0.0, r * r - x * x);
  const double t = std::clamp(x / r, -1.0, 1.0);
  return 0.5 * (x * std::sqrt(q) + r * r * std::asin(t));
}

// Integral over [u, v] (clipped to [lo, hi]) of c + k sqrt(r^2 - x^2).
double piece(double u, double v, double lo, double hi, double c, double k, double r) {
  const double a = std::max(u, lo), b = std::min(v, hi);
  if (!(b > a)) return 0.0;
  return c * (b - a) + k * (prim(b, r) - prim(a, r));
}

// Area of the disk of radius r at the origin with x <= X and y <= Y.
double quadrant_area(double X, double Y, double r) {
  if (!(X > -r) || !(Y > -r)) return 0.0;
  const double xc = std::min(X, r);
  if (Y >= r) return piece(-r, xc, -r, r, 0.0, 2.0, r);
  const double a = std::sqrt(r * r - Y * Y);
  if (Y >= 0.0) {
    // |x| > a: the whole chord (2 s); |x| < a: from -s up to Y.
    return piece(-r, xc, -r, -a, 0.0, 2.0, r) + piece(-r, xc, -a, a, Y, 1.0, r) + piece(-r, xc, a, r, 0.0, 2.0, r);
  }
  return piece(-r, xc, -a, a, Y, 1.0, r);  // only |x| < a reaches below Y < 0
}

}  // namespace

double clipped_disk_area(double cx, double cy, double r, const Window& w) {
  if (cx - r >= w.xlo && cx + r <= w.xhi && cy - r >= w.ylo && cy + r <= w.yhi) return std::numbers::pi * r * r;
  if (cx + r <= w.xlo || cx - r >= w.xhi || cy + r <= w.ylo || cy - r >= w.yhi) return 0.0;
  const double x0 = w.xlo - cx, x1 = w.xhi - cx, y0 = w.ylo - cy, y1 = w.yhi - cy;
  const double a =
      quadrant_area(x1, y1, r) - quadrant_area(x0, y1, r) - quadrant_area(x1, y0, r) + quadrant_area(x0, y0, r);
  return std::max(0.0, a);
}

Window interior_window(const Box& b, double margin) {
  if (!b.periodic_any()) return Window{b.xlo + margin, b.xhi - margin, b.ylo + margin, b.yhi - margin};
  const double mx = b.periodic_x ? 0.0 : margin, my = b.periodic_y ? 0.0 : margin;
  return Window{b.xlo + mx, b.xhi - mx, b.ylo + my, b.yhi - my};
}

double interior_phi(const System& s, const Window& w) {
  if (!(w.xhi > w.xlo) || !(w.yhi > w.ylo)) return 0.0;
  const Particles& p = s.p;
  const bool all_x = s.box.periodic_x, all_y = s.box.periodic_y;  // the window spans the box there
  if (all_x && all_y) {                                           // the whole periodic box: total disk area / box area
    const double area = fixed_order_sum(p.n, [&](std::size_t i) {
      const double r = 0.5 * p.diameter[i];
      return std::numbers::pi * r * r;
    });
    return area / w.area();
  }
  if (all_x || all_y) {  // one periodic axis: the disk and its images along it, clipped
    const double lx = all_x ? w.xhi - w.xlo : 0.0, ly = all_y ? w.yhi - w.ylo : 0.0;
    const double area = fixed_order_sum(p.n, [&](std::size_t i) {
      const double r = 0.5 * p.diameter[i];
      return clipped_disk_area(p.x[i] - lx, p.y[i] - ly, r, w) + clipped_disk_area(p.x[i], p.y[i], r, w) +
             clipped_disk_area(p.x[i] + lx, p.y[i] + ly, r, w);
    });
    return area / w.area();
  }
  const double area =
      fixed_order_sum(p.n, [&](std::size_t i) { return clipped_disk_area(p.x[i], p.y[i], 0.5 * p.diameter[i], w); });
  return area / w.area();
}

double kinetic_energy(const System& s) {
  const Particles& p = s.p;
  const double tr = fixed_order_sum(p.n, [&](std::size_t i) { return kernels::kinetic_translational(p, i); });
  const double rot = fixed_order_sum(p.n, [&](std::size_t i) { return kernels::kinetic_rotational(p, i); });
  return tr + rot;
}

double kinetic_energy_without_free_spin(const System& s) {
  const Particles& p = s.p;
  std::vector<std::uint8_t> touching(p.n, 0);
  for (std::size_t k = 0; k < s.nl.size(); ++k)
    if (s.nl.active[k]) touching[s.nl.i[k]] = touching[s.nl.j[k]] = 1;
  for (int w = 0; w < kNumWalls; ++w)
    for (std::size_t i = 0; i < p.n; ++i) touching[i] |= s.wall.active[w][i];
  const double tr = fixed_order_sum(p.n, [&](std::size_t i) { return kernels::kinetic_translational(p, i); });
  const double rot =
      fixed_order_sum(p.n, [&](std::size_t i) { return touching[i] ? kernels::kinetic_rotational(p, i) : 0.0; });
  return tr + rot;
}

double psi6_from_bonds(const System& s, const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b,
                       std::size_t* n_angles) {
  const Particles& p = s.p;
  // Bonds per disk (in list order), then sorted by angle.
  std::vector<std::uint32_t> start(p.n + 1, 0);
  for (std::size_t k = 0; k < a.size(); ++k) {
    ++start[a[k] + 1];
    ++start[b[k] + 1];
  }
  for (std::size_t i = 0; i < p.n; ++i) start[i + 1] += start[i];
  std::vector<double> ang(start[p.n]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t k = 0; k < a.size(); ++k) {
    const std::uint32_t i = a[k], j = b[k];
    if (!s.box.periodic_any()) {
      ang[fill[i]++] = std::atan2(p.y[j] - p.y[i], p.x[j] - p.x[i]);
      ang[fill[j]++] = std::atan2(p.y[i] - p.y[j], p.x[i] - p.x[j]);
      continue;
    }
    // minimum image of the bond along a periodic axis
    double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i];
    if (s.box.periodic_x) dx -= s.box.width() * std::nearbyint(dx / s.box.width());
    if (s.box.periodic_y) dy -= s.box.height() * std::nearbyint(dy / s.box.height());
    ang[fill[i]++] = std::atan2(dy, dx);
    ang[fill[j]++] = std::atan2(0.0 - dy, 0.0 - dx);
  }
  double re = 0.0, im = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < p.n; ++i) {
    const std::uint32_t b0 = start[i], b1 = start[i + 1];
    if (b1 - b0 < 2) continue;
    std::sort(ang.begin() + b0, ang.begin() + b1);
    for (std::uint32_t k = b0; k < b1; ++k) {
      const double th = k + 1 < b1 ? ang[k + 1] - ang[k] : ang[b0] + 2.0 * std::numbers::pi - ang[k];
      re += std::cos(6.0 * th);
      im += std::sin(6.0 * th);
      ++count;
    }
  }
  if (n_angles) *n_angles = count;
  return count ? std::sqrt(re * re + im * im) / static_cast<double>(count) : 0.0;
}

std::vector<std::uint8_t> find_rattlers(std::size_t n, const std::vector<std::uint32_t>& ca,
                                        const std::vector<std::uint32_t>& cb, std::vector<int> contacts,
                                        int min_contacts) {
  // Partners per disk (CSR), then a work list: removing a rattler lowers its partners'
  // counts, which may make them rattlers. The final set does not depend on the order.
  std::vector<std::uint32_t> first(n + 1, 0), partner(2 * ca.size());
  for (std::size_t k = 0; k < ca.size(); ++k) {
    ++first[ca[k] + 1];
    ++first[cb[k] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) first[i + 1] += first[i];
  {
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::size_t k = 0; k < ca.size(); ++k) {
      partner[fill[ca[k]]++] = cb[k];
      partner[fill[cb[k]]++] = ca[k];
    }
  }
  std::vector<std::uint8_t> rattler(n, 0);
  std::vector<std::uint32_t> work;
  for (std::size_t i = 0; i < n; ++i)
    if (contacts[i] < min_contacts) {
      rattler[i] = 1;
      work.push_back(static_cast<std::uint32_t>(i));
    }
  while (!work.empty()) {
    const std::uint32_t i = work.back();
    work.pop_back();
    for (std::uint32_t k = first[i]; k < first[i + 1]; ++k) {
      const std::uint32_t j = partner[k];
      if (rattler[j]) continue;
      if (--contacts[j] < min_contacts) {
        rattler[j] = 1;
        work.push_back(j);
      }
    }
  }
  return rattler;
}

namespace {

// One pass over the contacts for everything measured from them: the measurement, and on
// request the network balance and the rattler flags (the relaxation's judgement needs both
// every 100 steps, so the contacts are evaluated once).
Measurement measure_all(const System& s, const MeasureOptions& opt, bool with_psi6, NetworkBalance* nb,
                        std::vector<std::uint8_t>* rattlers_out) {
  const Particles& p = s.p;
  Measurement m;
  m.time = s.time();
  m.step = s.step;
  m.kinetic_energy = kinetic_energy(s);
  m.window = interior_window(s.box, opt.window * s.max_diameter);
  m.phi = interior_phi(s, m.window);

  // Net force and torque per disk, |force| per contact (list order, then walls): the balance.
  std::vector<double> fx, fy, tq, cf, wf;
  std::vector<std::uint32_t> wi;
  if (nb) fx.assign(p.n, 0.0), fy.assign(p.n, 0.0), tq.assign(p.n, 0.0);

  // Disk-disk contacts in list order, with their virial terms.
  std::vector<std::uint32_t> ca, cb;
  double sxx = 0, sxy = 0, syx = 0, syy = 0;
  LawResult<double> r;
  const Window& w = m.window;
  // The kernel variant is chosen once for the whole list (observe_pair per pair would
  // dispatch at every pair); the same evaluation, so the same bits.
  with_variant(s.variant, [&]<class F>() {
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      if (!kernels::eval_pair<false, F>(s, k, 0.0, r)) continue;
      const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
      ca.push_back(i);
      cb.push_back(j);
      if (nb) {
        cf.push_back(std::sqrt(r.fx * r.fx + r.fy * r.fy));
        fx[i] += r.fx;
        fy[i] += r.fy;
        fx[j] -= r.fx;
        fy[j] -= r.fy;
        tq[i] += r.ti;
        tq[j] += r.tj;
      }
      const double lx = pair_dx(s, k), ly = pair_dy(s, k);  // minimum image in a periodic box
      const double len = std::sqrt(lx * lx + ly * ly);
      const double delta = 0.5 * p.diameter[i] + 0.5 * p.diameter[j] - len;
      const double arm = len > 0 ? (0.5 * p.diameter[i] - 0.5 * delta) / len : 0.0;
      if (!w.contains(s.box, p.x[i] - arm * lx, p.y[i] - arm * ly)) continue;
      sxx += lx * r.fx;
      sxy += lx * r.fy;
      syx += ly * r.fx;
      syy += ly * r.fy;
    }
  });
  for (std::size_t i = 0; i < p.n; ++i) {
    if (!w.contains(s.box, p.x[i], p.y[i])) continue;
    const double mass = 1.0 / p.inv_mass[i];
    sxx += mass * p.vx[i] * p.vx[i];
    sxy += mass * p.vx[i] * p.vy[i];
    syx += mass * p.vy[i] * p.vx[i];
    syy += mass * p.vy[i] * p.vy[i];
  }
  const double area = w.area();
  if (area > 0 && w.xhi > w.xlo) {
    m.sigma_xx = sxx / area;
    m.sigma_xy = sxy / area;
    m.sigma_yx = syx / area;
    m.sigma_yy = syy / area;
  }
  m.pressure_virial = 0.5 * (m.sigma_xx + m.sigma_yy);
  m.n_contacts = ca.size();

  // Wall contacts and pressures.
  std::vector<int> contacts(p.n, 0);
  double mean = 0;
  for (int wl = 0; wl < kNumWalls; ++wl) {
    double force = 0;
    if (s.box.has_wall(wl))  // a periodic axis has no walls: pressure 0
      with_variant(s.variant, [&]<class F>() {
        for (std::size_t i = 0; i < p.n; ++i) {
          if (!kernels::eval_wall<false, F>(s, i, wl, 0.0, r)) continue;
          force += -r.fn;
          ++contacts[i];
          ++m.n_wall_contacts;
          if (nb) {
            wi.push_back(static_cast<std::uint32_t>(i));
            wf.push_back(std::sqrt(r.fx * r.fx + r.fy * r.fy));
            fx[i] += r.fx;
            fy[i] += r.fy;
            tq[i] += r.ti;
          }
        }
      });
    m.wall_pressure[wl] = kernels::wall_pressure(s.box, wl, force);
    mean += m.wall_pressure[wl];
  }
  m.pressure_wall = kernels::mean_wall_pressure(s.box, mean);

  // Coordination and rattlers (iterative removal).
  for (std::size_t k = 0; k < ca.size(); ++k) {
    ++contacts[ca[k]];
    ++contacts[cb[k]];
  }
  std::vector<std::uint8_t> rattler = find_rattlers(p.n, ca, cb, contacts, opt.rattler_min_contacts);
  std::size_t n_r = 0, c_nr = 0;
  for (std::size_t i = 0; i < p.n; ++i) n_r += rattler[i];
  for (std::size_t k = 0; k < ca.size(); ++k) c_nr += !rattler[ca[k]] && !rattler[cb[k]];
  if (p.n > 0) {
    m.z = 2.0 * static_cast<double>(ca.size()) / static_cast<double>(p.n);
    m.rattler_fraction = static_cast<double>(n_r) / static_cast<double>(p.n);
  }
  if (p.n > n_r) m.z_no_rattlers = 2.0 * static_cast<double>(c_nr) / static_cast<double>(p.n - n_r);
  if (with_psi6) m.psi6 = psi6_from_bonds(s, ca, cb, &m.n_bond_angles);

  if (nb) {
    *nb = NetworkBalance{};
    double sum_f = 0;
    std::size_t nf = 0;
    for (std::size_t k = 0; k < ca.size(); ++k)
      if (!rattler[ca[k]] && !rattler[cb[k]]) {
        sum_f += cf[k];
        ++nf;
      }
    for (std::size_t k = 0; k < wi.size(); ++k)
      if (!rattler[wi[k]]) {
        sum_f += wf[k];
        ++nf;
      }
    nb->mean_contact_force = nf ? sum_f / static_cast<double>(nf) : 0.0;
    nb->network_contacts = nf;
    double ke_net = 0, ke_rat = 0, fmax = 0, tmax = 0;
    for (std::size_t i = 0; i < p.n; ++i) {
      const double ke = kernels::kinetic_translational(p, i) + kernels::kinetic_rotational(p, i);
      if (rattler[i]) {
        ke_rat += ke;
        ++nb->rattlers;
        continue;
      }
      ke_net += ke;
      const double f = std::sqrt(fx[i] * fx[i] + fy[i] * fy[i]);
      const double t = std::fabs(tq[i]) / (0.5 * p.diameter[i]);
      if (f > fmax || (f == fmax && nb->worst_force_id < 0)) {
        fmax = f;
        nb->worst_force_id = p.id[i];
      }
      tmax = std::max(tmax, t);
    }
    nb->ke_network = ke_net;
    nb->ke_rattlers = ke_rat;
    if (nb->mean_contact_force > 0) {
      nb->force_imbalance = fmax / nb->mean_contact_force;
      nb->torque_imbalance = tmax / nb->mean_contact_force;
    }
  }
  if (rattlers_out) *rattlers_out = std::move(rattler);
  return m;
}

}  // namespace

Measurement measure(const System& s, const MeasureOptions& opt, bool with_psi6, NetworkBalance* balance) {
  return measure_all(s, opt, with_psi6, balance, nullptr);
}

NetworkBalance network_balance(const System& s, const MeasureOptions& opt) {
  NetworkBalance nb;
  measure_all(s, opt, false, &nb, nullptr);
  return nb;
}

NetworkKinetics network_kinetics(const System& s, const MeasureOptions& opt) {
  const Particles& p = s.p;
  NetworkKinetics nk;
  // Contacts and wall pressures as measure_all finds them: a pair touches where eval_pair's
  // geometry says so (pair_reach is that test, without the normal), a wall where eval_wall
  // evaluates the law; the wall forces are summed in the same order.
  std::vector<int> contacts(p.n, 0);
  std::vector<std::uint32_t> ca, cb;
  LawResult<double> r;
  double mean = 0;
  with_variant(s.variant, [&]<class F>() {
    for (int wl = 0; wl < kNumWalls; ++wl) {
      double force = 0;
      for (std::size_t i = 0; i < p.n && s.box.has_wall(wl); ++i) {
        if (!kernels::eval_wall<false, F>(s, i, wl, 0.0, r)) continue;
        force += -r.fn;
        ++contacts[i];
      }
      mean += kernels::wall_pressure(s.box, wl, force);
    }
    for (std::size_t k = 0; k < s.nl.size(); ++k) {
      const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
      const double di = kernels::diameter_of<F>(s, i), dj = kernels::diameter_of<F>(s, j);
      if (!pair_reach(pair_dx(s, k), pair_dy(s, k), di, dj).touching) continue;
      ca.push_back(i);
      cb.push_back(j);
    }
  });
  nk.pressure_wall = kernels::mean_wall_pressure(s.box, mean);
  for (std::size_t k = 0; k < ca.size(); ++k) {
    ++contacts[ca[k]];
    ++contacts[cb[k]];
  }
  const std::vector<std::uint8_t> rattler = find_rattlers(p.n, ca, cb, contacts, opt.rattler_min_contacts);
  for (std::size_t i = 0; i < p.n; ++i) {
    const double ke = kernels::kinetic_translational(p, i) + kernels::kinetic_rotational(p, i);
    if (rattler[i]) {
      nk.ke_rattlers += ke;
      ++nk.rattlers;
    } else {
      nk.ke_network += ke;
    }
  }
  return nk;
}

std::vector<std::uint8_t> rattler_flags(const System& s, const MeasureOptions& opt) {
  std::vector<std::uint8_t> flags;
  measure_all(s, opt, false, nullptr, &flags);
  return flags;
}

}  // namespace jamdem
