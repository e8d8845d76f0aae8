#include "kernels/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace jamdem {

namespace {
int cells_along(double length, double min_cell) {
  if (!(length > 0.0)) return 1;
  const double c = std::floor(length / min_cell);
  if (!(c >= 1.0)) return 1;
  return c > 1.0e6 ? 1000000 : static_cast<int>(c);
}
}  // namespace

void CellGrid::build(const Particles& p, const Box& box, double min_cell) {
  if (!(min_cell > 0.0) || !std::isfinite(min_cell))
    throw std::invalid_argument("cell grid: cell size must be positive and finite");
  ncx_ = cells_along(box.width(), min_cell);
  ncy_ = cells_along(box.height(), min_cell);
  const std::size_t cap = kMaxCellsPerParticle * p.n + 64;
  px_ = box.periodic_x;
  py_ = box.periodic_y;
  const int min_x = px_ ? 3 : 1, min_y = py_ ? 3 : 1;  // a periodic axis: three cells at least
  while (static_cast<std::size_t>(ncx_) * ncy_ > cap && (ncx_ > min_x || ncy_ > min_y)) {
    ncx_ = std::max(min_x, ncx_ / 2);
    ncy_ = std::max(min_y, ncy_ / 2);
  }
  // W / n can round one ulp below min_cell: then use one cell fewer.
  while (ncx_ > 1 && box.width() / ncx_ < min_cell) --ncx_;
  while (ncy_ > 1 && box.height() / ncy_ < min_cell) --ncy_;
  // the scene check's criterion (driver/scene/setup.cpp): L / 3 >= min_cell gives 3 cells
  if (px_ && ncx_ < 3 && box.width() / 3.0 >= min_cell) ncx_ = 3;
  if (py_ && ncy_ < 3 && box.height() / 3.0 >= min_cell) ncy_ = 3;
  if (ncx_ < min_x || ncy_ < min_y)
    throw std::invalid_argument(
        "cell grid: a periodic axis of the box is shorter than 3 list cutoffs (largest diameter + skin)");
  x0_ = box.xlo;
  y0_ = box.ylo;
  sx_ = box.width() > 0 ? box.width() / ncx_ : min_cell;
  sy_ = box.height() > 0 ? box.height() / ncy_ : min_cell;

  const std::size_t nc = num_cells();
  cell_of_.resize(p.n);
  start_.assign(nc + 1, 0u);
  for (std::size_t i = 0; i < p.n; ++i) {
    const auto c = static_cast<std::uint32_t>(cell_y(p.y[i]) * ncx_ + cell_x(p.x[i]));
    cell_of_[i] = c;
    ++start_[c + 1];
  }
  for (std::size_t c = 0; c < nc; ++c) start_[c + 1] += start_[c];
  sorted_.resize(p.n);
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < p.n; ++i) sorted_[fill[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
}

int CellGrid::cell_x(double x) const {
  const double f = std::floor((x - x0_) / sx_);
  if (!(f >= 0.0)) return 0;  // also catches NaN
  return f >= ncx_ ? ncx_ - 1 : static_cast<int>(f);
}

int CellGrid::cell_y(double y) const {
  const double f = std::floor((y - y0_) / sy_);
  if (!(f >= 0.0)) return 0;
  return f >= ncy_ ? ncy_ - 1 : static_cast<int>(f);
}

}  // namespace jamdem
