#pragma once
// Uniform cell grid over the box with a stable counting sort.
//
// Cells are at least `min_cell` wide (the largest contact-plus-skin distance), numbered
// row-major: c = cy * ncx + cx. A centre outside the box is clamped into the edge cell,
// which keeps every pair closer than min_cell in the same or adjacent cells. Along a
// periodic axis of the box the grid wraps around (the first and last cells are neighbours)
// and has at least kPeriodicMinCutoffs = 3 cells (a shorter axis is refused), so the
// stencil of kernels/neighbor_list.hpp meets each neighbour cell once. The sort is
// stable: within a cell, slots keep their storage order. The number of cells is capped
// (kMaxCellsPerParticle * n + 64) by widening cells, so a sparse huge box costs no memory.
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/box.hpp"
#include "kernels/particles.hpp"

namespace jamdem {

class CellGrid {
 public:
  static constexpr std::size_t kMaxCellsPerParticle = 4;

  // Sizes the grid for box and min_cell, then bins and sorts slots 0..n-1.
  void build(const Particles& p, const Box& box, double min_cell);

  int ncx() const { return ncx_; }
  int ncy() const { return ncy_; }
  std::size_t num_cells() const { return static_cast<std::size_t>(ncx_) * ncy_; }
  double cell_width() const { return sx_; }
  double cell_height() const { return sy_; }
  bool periodic_x() const { return px_; }
  bool periodic_y() const { return py_; }

  // Cell of a point (clamped into the grid).
  int cell_x(double x) const;
  int cell_y(double y) const;

  // Slots of cell c are sorted()[start(c) .. start(c+1)).
  std::uint32_t start(std::size_t c) const { return start_[c]; }
  const std::vector<std::uint32_t>& sorted() const { return sorted_; }
  const std::vector<std::uint32_t>& cell_of() const { return cell_of_; }

 private:
  int ncx_ = 1, ncy_ = 1;
  bool px_ = false, py_ = false;
  double x0_ = 0, y0_ = 0, sx_ = 1, sy_ = 1;
  std::vector<std::uint32_t> cell_of_;  // per slot
  std::vector<std::uint32_t> start_;    // num_cells + 1
  std::vector<std::uint32_t> sorted_;   // slots in cell order
};

}  // namespace jamdem
