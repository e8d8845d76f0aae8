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
//
// Periodic boxes (docs/ARCHITECTURE.md, "Periodic boxes"): the centres are wrapped into the
// box before each build (wrap_into_box, kernels/system.hpp), the grid wraps around along a
// periodic axis, and each pair keeps its image shift (sx, sy), each -1, 0 or +1 as a double:
// the branch vector of the pair at its minimum image is
//   dx = (x_i - x_j) + sx * L_x,   dy = (y_i - y_j) + sy * L_y
// with the box lengths of the moment (L_x = xhi - xlo), these operations in this order in
// every kernel. The shift is -1 where the stencil crossed the high end of the axis to find
// j (j's image lies at x_j + L), +1 where it crossed the low end. Without a periodic axis
// sx, sy stay empty and the kernels compute r_i - r_j alone.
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
  AlignedVector<double> sx, sy;        // image shifts (periodic box only; padded with 0 to a multiple of 8)
  AlignedVector<double> x_ref, y_ref;  // positions at the build, per slot
  std::uint64_t builds = 0;

  std::size_t size() const { return i.size(); }
};

// Appends, in reference order, the pairs whose first member lies in cell rows
// [row_begin, row_end). Concatenating consecutive row ranges gives the full list.
void enumerate_pairs(const Particles& p, const CellGrid& grid, double skin, int row_begin, int row_end,
                     std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j);
// The same in a box periodic along an axis (grid.periodic_x() or periodic_y()): the pairs
// and their image shifts, with box the box the grid was built for.
void enumerate_pairs(const Particles& p, const CellGrid& grid, const Box& box, double skin, int row_begin, int row_end,
                     std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j, std::vector<double>& out_sx,
                     std::vector<double>& out_sy);
// Moves the list's image shifts from (sx, sy) into nl, padded with 0 to a multiple of 8
// (the lane kernels load them W at a time).
void set_shifts(NeighborList& nl, const std::vector<double>& sx, const std::vector<double>& sy);

}  // namespace jamdem
