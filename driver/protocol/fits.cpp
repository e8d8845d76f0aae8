#include "driver/protocol/fits.hpp"

#include <cmath>

namespace jamdem {

LineFit line_fit(const std::vector<double>& x, const std::vector<double>& y) {
  LineFit f;
  f.n = x.size();
  if (f.n < 2) return f;
  for (std::size_t k = 0; k < f.n; ++k) {
    f.mean_x += x[k];
    f.mean_y += y[k];
  }
  f.mean_x /= static_cast<double>(f.n);
  f.mean_y /= static_cast<double>(f.n);
  double sxy = 0;
  for (std::size_t k = 0; k < f.n; ++k) {
    f.sxx += (x[k] - f.mean_x) * (x[k] - f.mean_x);
    sxy += (x[k] - f.mean_x) * (y[k] - f.mean_y);
  }
  if (!(f.sxx > 0)) return f;
  f.slope = sxy / f.sxx;
  f.intercept = f.mean_y - f.slope * f.mean_x;
  for (std::size_t k = 0; k < f.n; ++k) {
    const double r = y[k] - (f.slope * x[k] + f.intercept);
    f.ssr += r * r;
  }
  return f;
}

double ls_slope(const std::vector<double>& x, const std::vector<double>& y) { return line_fit(x, y).slope; }

Moduli isotropic_moduli(const std::vector<double>& exx, const std::vector<double>& eyy, const std::vector<double>& dsxx,
                        const std::vector<double>& dsyy) {
  double a11 = 0, a12 = 0, b1 = 0, b2 = 0;
  for (std::size_t k = 0; k < exx.size(); ++k) {
    a11 += exx[k] * exx[k] + eyy[k] * eyy[k];
    a12 += 2.0 * exx[k] * eyy[k];
    b1 += exx[k] * dsxx[k] + eyy[k] * dsyy[k];
    b2 += eyy[k] * dsxx[k] + exx[k] * dsyy[k];
  }
  const double det = a11 * a11 - a12 * a12;
  Moduli m;
  m.c11 = (a11 * b1 - a12 * b2) / det;
  m.c12 = (a11 * b2 - a12 * b1) / det;
  m.nu = m.c12 / m.c11;
  m.E = (1.0 - m.nu * m.nu) * m.c11;
  return m;
}

PhiC estimate_phi_c(const std::vector<double>& phi, const std::vector<double>& p, double threshold, double fit_max) {
  PhiC c;
  // Threshold: the crossing of p = threshold, interpolated linearly between the last sample
  // at or below it and the first above it; the error is half that phi interval.
  for (std::size_t k = 0; k < phi.size(); ++k) {
    if (!(p[k] > threshold)) continue;
    if (k > 0) {
      const double f = (threshold - p[k - 1]) / (p[k] - p[k - 1]);
      c.threshold = phi[k - 1] + f * (phi[k] - phi[k - 1]);
      c.threshold_error = 0.5 * (phi[k] - phi[k - 1]);
    }
    break;
  }
  // Fit p = a phi + b over threshold < p <= fit_max; phi_c = -b/a, its standard error from
  // the fit's residual variance (needs three points or more).
  std::vector<double> x, y;
  for (std::size_t k = 0; k < phi.size(); ++k)
    if (p[k] > threshold && p[k] <= fit_max) {
      x.push_back(phi[k]);
      y.push_back(p[k]);
    }
  c.fit_points = x.size();
  const LineFit lf = line_fit(x, y);
  const double a = lf.slope;
  if (!std::isfinite(a) || !(a > 0)) return c;
  c.slope = a;
  c.fit = -lf.intercept / a;
  if (lf.n >= 3) {
    const double s2 = lf.ssr / static_cast<double>(lf.n - 2);
    const double n = static_cast<double>(lf.n), my = lf.mean_y;
    // phi_c = mean_x - mean_y / a: var = s2 / (n a^2) + (mean_y^2 / a^4) s2 / sxx (mean and
    // slope are independent)
    c.fit_error = std::sqrt(s2 / (n * a * a) + (my * my) / (a * a * a * a) * s2 / lf.sxx);
  }
  return c;
}

PhiC pool_phi_c(const std::vector<PhiC>& per) {
  if (per.size() == 1) return per[0];
  PhiC c;
  // mean and sample standard deviation of the finite estimates
  auto pool = [&](double PhiC::*field, double& mean, double& sd) {
    std::vector<double> v;
    for (const auto& q : per)
      if (std::isfinite(q.*field)) v.push_back(q.*field);
    if (v.empty()) return;
    mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    if (v.size() < 2) return;
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
  };
  double unused = 0;
  pool(&PhiC::fit, c.fit, c.fit_error);
  pool(&PhiC::threshold, c.threshold, c.threshold_error);
  pool(&PhiC::slope, c.slope, unused);
  for (const auto& q : per) c.fit_points += q.fit_points;
  return c;
}

}  // namespace jamdem
