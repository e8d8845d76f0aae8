#pragma once
// Half neighbour list (Verlet list with skin) built from the cell grid, with the
// tangential history of each pair stored beside it.
//
// Reference enumeration order (every backend must reproduce it): cells in row-major order
// c = cy * ncx + cx; within a cell, first members a in sorted (cell, storage) order; for
// each a the partners b in this fixed stencil: the same cell after a, then cells
// (cx+1, cy), (cx-1, cy+1), (cx, cy+1), (cx+1, cy+1), each in sorted order. A pair is
// listed when |r_ab| < d_a/2 + d_b/2 + skin. The list is valid while no particle has
// moved more than skin/2 since the build (checked every step on the positions at which
// forces are evaluated).
#include <cstdint>
#include <vector>

#include "kernels/aligned_vector.hpp"
#include "kernels/cell_grid.hpp"
#include "kernels/particles.hpp"

namespace jamdem {

struct NeighborList {
  double skin = 0.3;
  std::vector<std::uint32_t> i, j;     // storage slots of the two members
  AlignedVector<double> ut;            // u^t of the pair (0 when not in contact)
  std::vector<std::uint8_t> active;    // 1 when in contact at the last evaluation
  AlignedVector<double> x_ref, y_ref;  // positions at the build, per slot
  std::uint64_t builds = 0;

  std::size_t size() const { return i.size(); }
};

// Appends, in reference order, the pairs whose first member lies in cell rows
// [row_begin, row_end). Concatenating consecutive row ranges gives the full list.
void enumerate_pairs(const Particles& p, const CellGrid& grid, double skin, int row_begin, int row_end,
                     std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j);

}  // namespace jamdem
