#include "kernels/particles.hpp"

#include <numbers>

namespace jamdem {

void Particles::resize(std::size_t count) {
  n = count;
  const std::size_t cap = padded_size(count);
  for (auto* a : double_arrays()) a->assign(cap, 0.0);
  id.assign(cap, 0u);
}

void Particles::set_disk(std::size_t i, double d, double rho) {
  const double m = std::numbers::pi * d * d / 4.0 * rho;
  const double inertia = m * d * d / 8.0;
  diameter[i] = d;
  inv_mass[i] = 1.0 / m;
  inv_inertia[i] = 1.0 / inertia;
}

std::vector<AlignedVector<double>*> Particles::double_arrays() {
  return {&x, &y, &vx, &vy, &theta, &omega, &fx, &fy, &tq, &diameter, &inv_mass, &inv_inertia};
}

void Particles::permute(const std::vector<std::uint32_t>& perm) {
  AlignedVector<double> scratch;
  for (auto* a : double_arrays()) permute_array(*a, perm, scratch);
  AlignedVector<std::uint32_t> iscratch;
  permute_array(id, perm, iscratch);
}

}  // namespace jamdem
