#include "kernels/neighbor_list.hpp"

namespace jamdem {

void enumerate_pairs(const Particles& p, const CellGrid& grid, double skin, int row_begin, int row_end,
                     std::vector<std::uint32_t>& out_i, std::vector<std::uint32_t>& out_j) {
  static constexpr int kStencil[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  const int ncx = grid.ncx(), ncy = grid.ncy();
  const auto& sorted = grid.sorted();
  for (int cy = row_begin; cy < row_end; ++cy) {
    for (int cx = 0; cx < ncx; ++cx) {
      const std::size_t c = static_cast<std::size_t>(cy) * ncx + cx;
      const std::uint32_t c_begin = grid.start(c), c_end = grid.start(c + 1);
      for (std::uint32_t a = c_begin; a < c_end; ++a) {
        const std::uint32_t i = sorted[a];
        const double xi = p.x[i], yi = p.y[i], ri = 0.5 * p.diameter[i];
        auto consider = [&](std::uint32_t j) {
          const double dx = xi - p.x[j], dy = yi - p.y[j];
          const double rc = ri + 0.5 * p.diameter[j] + skin;
          if (dx * dx + dy * dy < rc * rc) {
            out_i.push_back(i);
            out_j.push_back(j);
          }
        };
        for (std::uint32_t b = a + 1; b < c_end; ++b) consider(sorted[b]);
        for (const auto& off : kStencil) {
          const int nx = cx + off[0], ny = cy + off[1];
          if (nx < 0 || nx >= ncx || ny >= ncy) continue;
          const std::size_t nc = static_cast<std::size_t>(ny) * ncx + nx;
          for (std::uint32_t b = grid.start(nc); b < grid.start(nc + 1); ++b) consider(sorted[b]);
        }
      }
    }
  }
}

}  // namespace jamdem
