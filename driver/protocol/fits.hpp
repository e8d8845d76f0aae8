#pragma once
// The protocol's estimates from measured points: straight-line fits, phi_c from a p(phi)
// curve (docs/model.md, choice 8) and its pooling over samples, and the isotropic moduli
// of a biaxial test. Pure arithmetic on vectors: no System, no I/O.
#include <cstddef>
#include <limits>
#include <vector>

namespace jamdem {

// Least-squares line y = slope x + intercept (NaN slope with fewer than two distinct x).
struct LineFit {
  std::size_t n = 0;
  double slope = std::numeric_limits<double>::quiet_NaN();
  double intercept = std::numeric_limits<double>::quiet_NaN();
  double mean_x = 0, mean_y = 0, sxx = 0, ssr = 0;  // ssr: sum of squared residuals
};
LineFit line_fit(const std::vector<double>& x, const std::vector<double>& y);
double ls_slope(const std::vector<double>& x, const std::vector<double>& y);

struct PhiC {
  double fit = std::numeric_limits<double>::quiet_NaN();  // linear low-pressure branch at p = 0
  double fit_error = std::numeric_limits<double>::quiet_NaN();
  std::size_t fit_points = 0;
  double slope = std::numeric_limits<double>::quiet_NaN();
  double threshold = std::numeric_limits<double>::quiet_NaN();  // first crossing of phi_c_threshold
  double threshold_error = std::numeric_limits<double>::quiet_NaN();
};

// phi_c from a p(phi) curve (docs/model.md, choice 8).
PhiC estimate_phi_c(const std::vector<double>& phi, const std::vector<double>& p, double threshold, double fit_max);

// Several samples: each estimate is the mean over samples of the finite ones, its error
// their sample standard deviation (NaN with fewer than two); fit_points is the total.
PhiC pool_phi_c(const std::vector<PhiC>& per);

// Isotropic 2D moduli from stress increments against strain increments (both from the
// start of the test): least squares, through the origin, of
//   d_sigma_xx = C11 e_xx + C12 e_yy,  d_sigma_yy = C12 e_xx + C11 e_yy
// over all increments; nu = C12 / C11 and E = (1 - nu^2) C11. With e_xx = 0 (the box
// strain, the side walls held) this is nu = d_sigma_xx / d_sigma_yy and
// E = (1 - nu^2) d_sigma_yy / d_eps_yy of the paper.
struct Moduli {
  double c11, c12, E, nu;
};
Moduli isotropic_moduli(const std::vector<double>& exx, const std::vector<double>& eyy, const std::vector<double>& dsxx,
                        const std::vector<double>& dsyy);

}  // namespace jamdem
