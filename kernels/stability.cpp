#include "kernels/stability.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

namespace jamdem {

double ModeModel::omega0() const { return k_over_m > 0.0 ? std::sqrt(k_over_m) : c_over_m; }
double ModeModel::damping_ratio() const {
  return k_over_m > 0.0 ? c_over_m / (2.0 * std::sqrt(k_over_m)) : std::numeric_limits<double>::infinity();
}

std::string Method::name() const {
  return kind == IntegratorKind::Verlet ? std::string("verlet") : "adams-" + std::to_string(order);
}

namespace {

// One step of the method on the linear mode; st is (S, v, then for Adams the stored
// derivatives (dS, dv) newest first; for Verlet the stored acceleration a).
std::vector<double> one_step(const Method& me, double dt, const ModeModel& mo, const std::vector<double>& st) {
  const double k = mo.k_over_m, c = mo.c_over_m;
  std::vector<double> out(st.size());
  if (me.kind == IntegratorKind::Verlet) {
    const double vh = st[1] + 0.5 * dt * st[2];
    const double s1 = st[0] + dt * vh;  // drift, or u^t += dt v^t at the half-step velocity
    const double a1 = -(k * s1 + c * vh);
    out[0] = s1;
    out[1] = vh + 0.5 * dt * a1;
    out[2] = a1;
    return out;
  }
  const int m = me.order;
  auto hs = [&](int j) { return st[2 + 2 * j]; };      // stored dS/dt
  auto hv = [&](int j) { return st[2 + 2 * j + 1]; };  // stored dv/dt
  double ps = 0, pv = 0;
  for (int j = 0; j < m; ++j) {
    ps += kAB[m - 1][j] * hs(j);
    pv += kAB[m - 1][j] * hv(j);
  }
  const double vp = st[1] + dt * pv;
  double s1, a;
  if (mo.spring_from_history) {
    s1 = st[0] + dt * vp;  // the force kernel's u^t update at the predicted state
    a = -(k * s1 + c * vp);
  } else {
    const double sp = st[0] + dt * ps;
    a = -(k * sp + c * vp);
    double cs = kAM[m - 1][0] * vp;
    for (int j = 0; j < m; ++j) cs += kAM[m - 1][j + 1] * hs(j);
    s1 = st[0] + dt * cs;
  }
  double cv = kAM[m - 1][0] * a;
  for (int j = 0; j < m; ++j) cv += kAM[m - 1][j + 1] * hv(j);
  out[0] = s1;
  out[1] = st[1] + dt * cv;
  out[2] = vp;  // the new newest derivative (f_p); older ones shift down
  out[3] = a;
  for (int j = 0; j + 1 < m; ++j) {
    out[2 + 2 * (j + 1)] = hs(j);
    out[2 + 2 * (j + 1) + 1] = hv(j);
  }
  return out;
}

}  // namespace

double spectral_radius(const Method& me, double dt, const ModeModel& mo) {
  const int n = me.kind == IntegratorKind::Verlet ? 3 : 2 + 2 * me.order;
  // The map in balanced units, D^-1 A D, with D scaling S by 1/omega_0 and the stored
  // accelerations by omega_0: the same eigenvalues, but entries of one size. Unbalanced (a
  // stiff mode: k dt next to dt), its two eigenvalues near 1 (omega_0 dt small) came out
  // with errors of about sqrt(eps), enough to call a stable step unstable.
  const double w = mo.omega0() > 0.0 && std::isfinite(mo.omega0()) ? mo.omega0() : 1.0;
  std::vector<double> d(n, 1.0);  // S, v, then stored (dS, dv) pairs, or Verlet's a
  d[0] = 1.0 / w;
  if (me.kind == IntegratorKind::Verlet)
    d[2] = w;
  else
    for (int j = 0; j < me.order; ++j) d[2 + 2 * j + 1] = w;
  Eigen::MatrixXd a(n, n);
  for (int col = 0; col < n; ++col) {
    std::vector<double> e(n, 0.0);
    e[col] = d[col];
    const auto r = one_step(me, dt, mo, e);
    for (int row = 0; row < n; ++row) a(row, col) = r[row] / d[row];
  }
  Eigen::EigenSolver<Eigen::MatrixXd> es(a, false);
  double rho = 0.0;
  for (int k = 0; k < n; ++k) rho = std::max(rho, std::abs(es.eigenvalues()[k]));
  return rho;
}

bool mode_stable(const Method& me, double dt, const ModeModel& mo) {
  const double rho = spectral_radius(me, dt, mo);
  if (!std::isfinite(rho)) return false;
  if (rho <= 1.0) return true;
  // Steps per period of the mode's fastest motion: 2 pi / omega_0, or for an overdamped mode
  // 2 pi m / c. Its slow branch decays by k dt / c per step, below rounding once c/m is
  // far above omega_0; a rounding-size excess of rho over 1 times the 1e10 steps of an
  // undamped period of omega_0 would make every step look unstable.
  const double rate = mo.damping_ratio() > 1.0 ? mo.c_over_m : mo.omega0();
  const double periods = 2.0 * std::numbers::pi / rate / dt;
  return std::log(rho) * periods <= std::log1p(1e-6);
}

double critical_dt(const Method& me, const ModeModel& mo) {
  const double w = mo.omega0();
  // No motion to resolve (an infinitely heavy disk, a mode without stiffness or damping):
  // no limit. Stiffer than any step this arithmetic can hold: no stable step.
  if (!(w > 0.0)) return std::numeric_limits<double>::infinity();
  // The scan starts below the mode's fastest rate: omega_0, or c/m when the mode is
  // heavily overdamped, where the dashpot sets the limit (2 m / c for Verlet), far below
  // 1e-4 / omega_0 once c/m > 2e4 omega_0.
  const double rate = std::max(w, mo.c_over_m);
  if (!std::isfinite(w) || !std::isfinite(rate)) return 0.0;
  double dt = 1e-4 / rate;
  if (!(dt > 0.0) || !std::isfinite(dt) || !mode_stable(me, dt, mo)) return 0.0;
  // Geometric scan (log(1e10 rate / w) / log(1.05) steps: 472 for an underdamped mode, at
  // most 3000), then bisection (about 30 halvings to 1e-9; bounded for subnormal or
  // rounding-stuck ends).
  for (int k = 0; mode_stable(me, dt * 1.05, mo); ++k) {
    dt *= 1.05;
    if (dt > 1e6 / w || k > 3000) return dt;  // never unstable (not met by these methods)
  }
  double lo = dt, hi = dt * 1.05;
  for (int k = 0; k < 200 && hi - lo > 1e-9 * lo; ++k) {
    const double mid = 0.5 * (lo + hi);
    (mode_stable(me, mid, mo) ? lo : hi) = mid;
  }
  return lo;
}

namespace {

struct Constraint {
  std::uint32_t i, j;     // j == i: a wall
  double cx, cy, ci, cj;  // s = cx (u_i - u_j)_x + cy (u_i - u_j)_y + ci phi_i + cj phi_j
};

// Largest eigenvalue of M^-1 G, G = sum c c^T, by power iteration on M^-1/2 G M^-1/2.
double largest(const std::vector<Constraint>& cs, const Particles& p) {
  const std::size_t n = p.n, dof = 3 * n;
  if (cs.empty()) return 0.0;
  std::vector<double> w(dof), v(dof), g(dof), sq(dof);
  for (std::size_t i = 0; i < n; ++i) {
    sq[3 * i] = sq[3 * i + 1] = std::sqrt(p.inv_mass[i]);
    sq[3 * i + 2] = std::sqrt(p.inv_inertia[i]);
    const std::uint64_t h = (p.id[i] + 1) * 0x9E3779B97F4A7C15ull;
    for (int k = 0; k < 3; ++k) w[3 * i + k] = ((h >> (8 * k)) & 0xff) / 255.0 - 0.5;
  }
  double lambda = 0;
  for (int it = 0; it < 400; ++it) {
    double norm = 0;
    for (double x : w) norm += x * x;
    norm = std::sqrt(norm);
    if (!(norm > 0)) return lambda;
    for (std::size_t k = 0; k < dof; ++k) v[k] = w[k] / norm * sq[k];
    std::fill(g.begin(), g.end(), 0.0);
    for (const Constraint& c : cs) {
      const bool wall = c.i == c.j;
      double s = c.cx * v[3 * c.i] + c.cy * v[3 * c.i + 1] + c.ci * v[3 * c.i + 2];
      if (!wall) s += -c.cx * v[3 * c.j] - c.cy * v[3 * c.j + 1] + c.cj * v[3 * c.j + 2];
      g[3 * c.i] += s * c.cx;
      g[3 * c.i + 1] += s * c.cy;
      g[3 * c.i + 2] += s * c.ci;
      if (!wall) {
        g[3 * c.j] -= s * c.cx;
        g[3 * c.j + 1] -= s * c.cy;
        g[3 * c.j + 2] += s * c.cj;
      }
    }
    double rq = 0;
    for (std::size_t k = 0; k < dof; ++k) {
      w[k] = g[k] * sq[k];
      rq += w[k] * (v[k] / sq[k]);  // (w/|w|)^T A (w/|w|): v/sq is the unit vector
    }
    lambda = rq;
  }
  return lambda;
}

}  // namespace

NetworkStiffness network_stiffness(const System& s) {
  const Particles& p = s.p;
  std::vector<Constraint> cn, ct;
  for (std::size_t k = 0; k < s.nl.size(); ++k) {
    const std::uint32_t i = s.nl.i[k], j = s.nl.j[k];
    const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
    const double r = std::sqrt(dx * dx + dy * dy), rs = 0.5 * (p.diameter[i] + p.diameter[j]);
    if (!(r < rs) || !(r > 0)) continue;
    const double nx = dx / r, ny = dy / r;
    cn.push_back({i, j, nx, ny, 0.0, 0.0});
    ct.push_back({i, j, -ny, nx, -0.5 * p.diameter[i], -0.5 * p.diameter[j]});
  }
  for (std::size_t i = 0; i < p.n; ++i)
    for (int w = 0; w < kNumWalls; ++w) {
      if (!(s.box.wall_distance(w, p.x[i], p.y[i]) < 0.5 * p.diameter[i])) continue;
      const auto u = static_cast<std::uint32_t>(i);
      const double nx = kWallNormalX[w], ny = kWallNormalY[w];
      cn.push_back({u, u, nx, ny, 0.0, 0.0});
      ct.push_back({u, u, -ny, nx, -0.5 * p.diameter[i], 0.0});
    }
  NetworkStiffness out;
  out.contacts = cn.size();
  const std::size_t walls = cn.size() - ct.size() + ct.size() - [&] {
    std::size_t pairs = 0;
    for (const Constraint& c : cn) pairs += c.i != c.j;
    return pairs;
  }();
  out.mean_z = p.n ? static_cast<double>(2 * (cn.size() - walls) + walls) / static_cast<double>(p.n) : 0.0;
  out.lambda_n = largest(cn, p);
  out.lambda_t = largest(ct, p);
  return out;
}

}  // namespace jamdem
