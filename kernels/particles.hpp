#pragma once
// Structure-of-arrays particle storage (the data model of docs/ARCHITECTURE.md).
//
// Index i is the *storage slot*; it changes when the arrays are reordered by cell.
// `id` is the stable particle identity: it never changes and keys the contact history.
// Arrays hold padded_size(n) elements; padding slots have diameter 0 and inverse mass 0
// and are never touched by scalar loops (which run to n).
#include <cstdint>
#include <vector>

#include "kernels/aligned_vector.hpp"

namespace jamdem {

struct Particles {
  std::size_t n = 0;
  AlignedVector<double> x, y;          // centre position
  AlignedVector<double> vx, vy;        // velocity
  AlignedVector<double> theta, omega;  // rotation angle and angular velocity (about z)
  AlignedVector<double> fx, fy, tq;    // force and torque from the last evaluation
  AlignedVector<double> diameter;      // d_i
  AlignedVector<double> inv_mass;      // 1/m_i, m_i = pi d_i^2 rho / 4
  AlignedVector<double> inv_inertia;   // 1/I_i, I_i = m_i d_i^2 / 8 (disk)
  AlignedVector<std::uint32_t> id;     // stable identity, survives reordering

  void resize(std::size_t count);
  // Sets diameter and the derived inverse mass and inertia of slot i for density rho.
  void set_disk(std::size_t i, double d, double rho);

  // The double arrays that describe the particle (moved together by permute()).
  std::vector<AlignedVector<double>*> double_arrays();

  // new slot k receives old slot perm[k]. perm is a permutation of 0..n-1.
  void permute(const std::vector<std::uint32_t>& perm);
};

// Applies new[k] = old[perm[k]] to one array, using scratch as the buffer.
template <class V>
void permute_array(V& a, const std::vector<std::uint32_t>& perm, V& scratch) {
  scratch.resize(a.size());
  const std::size_t n = perm.size();
  for (std::size_t k = 0; k < n; ++k) scratch[k] = a[perm[k]];
  for (std::size_t k = n; k < a.size(); ++k) scratch[k] = a[k];
  a.swap(scratch);
}

}  // namespace jamdem
