#pragma once
// Linear stability of the integrators on one contact mode (docs/stability.md).
//
// A contact, linearised, is a damped oscillator in one coordinate s with
//   s'' = -(k/m) S - (c/m) s',
// where for the normal mode S = s (the overlap follows the positions) and for the
// tangential mode S = u^t, the spring that the force kernel advances once per evaluation
// by u^t <- u^t + dt v^t at the evaluation state (contact_law.hpp), not by the integrator.
// Each integrator step is then a linear map of a small state vector, built exactly as the
// engine computes it:
//   Verlet        (s or u, v, a):                         kick, drift, force, kick
//   Adams PEC m   (s or u, v, m stored derivatives of (s, v)): AB_m predict, evaluate, AM_{m+1} correct
// Its spectral radius rho(dt) says whether errors grow. The critical time step is the
// smallest dt at which the amplitude of the mode would grow by more than 1e-6 per natural
// period T0 = 2 pi / omega0 (an overdamped mode: 2 pi m / c, the period of its fastest
// motion), i.e. rho^(T0/dt) > 1 + 1e-6. For a damped mode this is
// (to a part in 1e6) the rho = 1 boundary; for an undamped mode it also catches methods
// whose stability region misses the imaginary axis near 0 (Adams m = 1 and m = 4 amplify
// an undamped oscillation at every dt, slowly at small dt).
#include <string>

#include "kernels/integrators.hpp"
#include "kernels/system.hpp"

namespace jamdem {

struct ModeModel {
  double k_over_m = 1.0;             // stiffness over effective mass (omega_0^2)
  double c_over_m = 0.0;             // damping coefficient over effective mass (2 zeta omega_0)
  bool spring_from_history = false;  // tangential: the spring is u^t, advanced by dt v^t
  double omega0() const;             // sqrt(k/m); for a pure dashpot (k = 0) the rate c/m

  double damping_ratio() const;  // zeta = c / (2 sqrt(k m)); > 1: overdamped
};

struct Method {
  IntegratorKind kind = IntegratorKind::Adams;
  int order = 3;             // Adams: stored derivatives m (1..5)
  std::string name() const;  // "verlet", "adams-3"
};

// Largest |eigenvalue| of the one-step map (Eigen's EigenSolver on <= 12 x 12).
double spectral_radius(const Method& method, double dt, const ModeModel& mode);

// True when rho(dt)^(T0/dt) <= 1 + 1e-6 (see above).
bool mode_stable(const Method& method, double dt, const ModeModel& mode);

// The smallest dt at which mode_stable fails, found by a geometric scan from
// 1e-4 / max(omega_0, c/m) upward (factor 1.05) and bisection (relative accuracy 1e-9). 0
// when even the smallest dt scanned is unstable (a mode stiffer than doubles can hold).
double critical_dt(const Method& method, const ModeModel& mode);

// Collective modes of a packing. A disk with several contacts has modes stiffer than any
// isolated pair: with M the masses and inertias and G_n, G_t the geometric stiffness
// matrices of the contact network (unit stiffness; G_t with rotation, arm d/2), the
// linearised dynamics is M x'' = -(k_n G_n + k_t G_t) x - (eta_n G_n + eta_t G_t) x'.
// The normal and tangential parts are bounded separately by their largest eigenvalues
// lambda_n, lambda_t of M^-1 G: the modes {k_n lambda_n, eta_n lambda_n} and
// {k_t lambda_t, eta_t lambda_t} (for an isolated pair lambda_n = 1/meff, lambda_t = 3/meff).
struct NetworkStiffness {
  double lambda_n = 0, lambda_t = 0;  // largest eigenvalues of M^-1 G_n, M^-1 G_t
  std::size_t contacts = 0;           // disk-disk and disk-wall contacts used
  double mean_z = 0;                  // contacts per disk (a wall contact counts once)
};

// Over the overlapping pairs of the current neighbour list and the wall contacts (the list
// must be built); power iteration (400 steps, Rayleigh quotient, deterministic start).
NetworkStiffness network_stiffness(const System& s);

}  // namespace jamdem
