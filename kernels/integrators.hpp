#pragma once
// Time integrators, per element, over a value type T.
//
// Adams-Bashforth-Moulton (the paper's "Adams method"), PEC mode, one force evaluation
// per step, on the first-order system y = (x, y, theta, vx, vy, omega),
// y' = f(y) = (vx, vy, omega, Fx/m, Fy/m, T/I):
//   predict  y_p     = y_n + dt * sum_{j<m}  b^m_j f_{n-j}           (AB, m steps, order m)
//   evaluate f_p     = f(y_p)                                         (forces at y_p, v_p)
//   correct  y_{n+1} = y_n + dt * (c^m_0 f_p + sum_{j<m} c^m_{j+1} f_{n-j})  (AM, order m+1)
// and f_p becomes the newest entry of the derivative history. `order` = m (1..5) is the
// number of stored derivatives; the combined method has global order m+1.
// Start-up and restarts: the history begins empty; an evaluation at the current state
// without advancing u^t supplies f_n, and the first steps run with m = 1, 2, ... until the
// chosen order is reached. Any jump of positions (affine remap, file read) restarts it.
//
// Velocity Verlet (kick-drift-kick; forces see the half-step velocity, as in LAMMPS):
//   v += dt/2 F/m; x += dt v; w += dt/2 T/I; theta += dt w; [forces]; v += dt/2 F/m; ...
#include <array>
#include <cstdint>

namespace jamdem {

enum class IntegratorKind : std::uint8_t { Adams, Verlet };

inline constexpr int kMaxAdamsOrder = 5;

// The integrated quantities y = (x, y, theta, vx, vy, omega), in the order of the
// IntegratorState arrays and of the corrector's pass (the positions before the velocities
// that are their derivatives). Which arrays each one uses: kQuantityArrays
// (kernels/step_view.hpp).
enum Quantity { kX, kY, kTheta, kVx, kVy, kOmega, kNumQuantities };

// AB coefficients b^m_j, m = 1..5 (row m-1), applied to f_n, f_{n-1}, ...
inline constexpr double kAB[kMaxAdamsOrder][kMaxAdamsOrder] = {
    {1.0, 0, 0, 0, 0},
    {3.0 / 2.0, -1.0 / 2.0, 0, 0, 0},
    {23.0 / 12.0, -16.0 / 12.0, 5.0 / 12.0, 0, 0},
    {55.0 / 24.0, -59.0 / 24.0, 37.0 / 24.0, -9.0 / 24.0, 0},
    {1901.0 / 720.0, -2774.0 / 720.0, 2616.0 / 720.0, -1274.0 / 720.0, 251.0 / 720.0}};

// AM coefficients c^m_j, applied to f_p, f_n, f_{n-1}, ... (m+1 terms, order m+1)
inline constexpr double kAM[kMaxAdamsOrder][kMaxAdamsOrder + 1] = {
    {1.0 / 2.0, 1.0 / 2.0, 0, 0, 0, 0},
    {5.0 / 12.0, 8.0 / 12.0, -1.0 / 12.0, 0, 0, 0},
    {9.0 / 24.0, 19.0 / 24.0, -5.0 / 24.0, 1.0 / 24.0, 0, 0},
    {251.0 / 720.0, 646.0 / 720.0, -264.0 / 720.0, 106.0 / 720.0, -19.0 / 720.0, 0},
    {475.0 / 1440.0, 1427.0 / 1440.0, -798.0 / 1440.0, 482.0 / 1440.0, -173.0 / 1440.0, 27.0 / 1440.0}};

// Predictor for one quantity: q0 + dt * sum_j b_j f_j, summed in order j = 0, 1, ...
// hist[j] is f_{n-j}.
template <class T>
inline T adams_predict(int m, double dt, T q0, const T* hist) {
  T acc = T(kAB[m - 1][0]) * hist[0];
  for (int j = 1; j < m; ++j) acc = acc + T(kAB[m - 1][j]) * hist[j];
  return q0 + T(dt) * acc;
}

// Corrector: q0 + dt * (c_0 f_p + sum_j c_{j+1} f_{n-j}), summed in that order.
template <class T>
inline T adams_correct(int m, double dt, T q0, T fp, const T* hist) {
  T acc = T(kAM[m - 1][0]) * fp;
  for (int j = 0; j < m; ++j) acc = acc + T(kAM[m - 1][j + 1]) * hist[j];
  return q0 + T(dt) * acc;
}

}  // namespace jamdem
