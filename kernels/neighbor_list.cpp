#include "kernels/neighbor_list.hpp"

namespace jamdem {

namespace {

// The pairs of cell rows [row_begin, row_end) within the list cutoff, in the reference order:
// each cell's own later members, then its half stencil. Periodic: the stencil wraps round a
// periodic axis of the grid and each pair keeps the image shift of its second member
// (out_sx, out_sy); the branch vector is then taken as the kernels take it
// (kernels/neighbor_list.hpp). A wall box runs the plain differences, as before there was a
// periodic one.
template <bool Periodic>
void enumerate(const Particles& p, const CellGrid& grid, const Box* box, double skin, int row_begin, int row_end,
               std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j, std::vector<double>* out_sx,
               std::vector<double>* out_sy) {
  static constexpr int kStencil[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  const int ncx = grid.ncx(), ncy = grid.ncy();
  const bool px = Periodic && grid.periodic_x(), py = Periodic && grid.periodic_y();
  const double lx = Periodic ? box->width() : 0.0, ly = Periodic ? box->height() : 0.0;
  const auto& sorted = grid.sorted();
  for (int cy = row_begin; cy < row_end; ++cy) {
    for (int cx = 0; cx < ncx; ++cx) {
      const std::size_t c = static_cast<std::size_t>(cy) * ncx + cx;
      const std::uint32_t c_begin = grid.start(c), c_end = grid.start(c + 1);
      for (std::uint32_t a = c_begin; a < c_end; ++a) {
        const std::uint32_t i = sorted[a];
        const double xi = p.x[i], yi = p.y[i], ri = 0.5 * p.diameter[i];
        auto consider = [&](std::uint32_t j, double sx, double sy) {
          double dx = xi - p.x[j], dy = yi - p.y[j];
          if constexpr (Periodic) {
            dx = dx + sx * lx;
            dy = dy + sy * ly;
          }
          const double rc = ri + 0.5 * p.diameter[j] + skin;
          if (dx * dx + dy * dy < rc * rc) {
            out_i.push_back(i);
            out_j.push_back(j);
            if constexpr (Periodic) {
              out_sx->push_back(sx);
              out_sy->push_back(sy);
            }
          }
        };
        for (std::uint32_t b = a + 1; b < c_end; ++b) consider(sorted[b], 0.0, 0.0);
        for (const auto& off : kStencil) {
          int nx = cx + off[0], ny = cy + off[1];
          double sx = 0.0, sy = 0.0;
          if (nx >= ncx) {
            if (!px) continue;
            nx -= ncx;  // across the high end: j's image at x_j + L
            sx = -1.0;
          } else if (nx < 0) {
            if (!px) continue;
            nx += ncx;
            sx = 1.0;
          }
          if (ny >= ncy) {
            if (!py) continue;
            ny -= ncy;
            sy = -1.0;
          }
          const std::size_t nc = static_cast<std::size_t>(ny) * ncx + nx;
          for (std::uint32_t b = grid.start(nc); b < grid.start(nc + 1); ++b) consider(sorted[b], sx, sy);
        }
      }
    }
  }
}

}  // namespace

void enumerate_pairs(const Particles& p, const CellGrid& grid, double skin, int row_begin, int row_end,
                     std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j) {
  enumerate<false>(p, grid, nullptr, skin, row_begin, row_end, out_i, out_j, nullptr, nullptr);
}

void enumerate_pairs(const Particles& p, const CellGrid& grid, const Box& box, double skin, int row_begin, int row_end,
                     std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j, std::vector<double>& out_sx,
                     std::vector<double>& out_sy) {
  enumerate<true>(p, grid, &box, skin, row_begin, row_end, out_i, out_j, &out_sx, &out_sy);
}

void set_shifts(NeighborList& nl, const std::vector<double>& sx, const std::vector<double>& sy) {
  const std::size_t np = sx.size(), cap = padded_size(np);
  nl.sx.assign(cap, 0.0);
  nl.sy.assign(cap, 0.0);
  for (std::size_t k = 0; k < np; ++k) {
    nl.sx[k] = sx[k];
    nl.sy[k] = sy[k];
  }
}

}  // namespace jamdem
