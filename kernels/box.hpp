#pragma once
// The rectangular box: four walls whose positions are part of the state (they move under
// compaction), or, along an axis marked periodic, the two ends of a periodic image
// (docs/ARCHITECTURE.md, "Periodic boxes"). Walls are flat, of infinite mass, and at rest
// between moves.
namespace jamdem {

struct Box {
  double xlo = 0.0, xhi = 0.0, ylo = 0.0, yhi = 0.0;
  // Periodic along x (y): no walls at xlo, xhi (ylo, yhi); a disk leaving at one end
  // enters at the other and pairs are taken at their minimum image (kernels/neighbor_list.hpp).
  bool periodic_x = false, periodic_y = false;
  double width() const { return xhi - xlo; }
  double height() const { return yhi - ylo; }
  bool periodic_any() const { return periodic_x || periodic_y; }
  bool periodic_both() const { return periodic_x && periodic_y; }
  // Whether wall w exists (the walls of a periodic axis do not).
  bool has_wall(int w) const { return w < 2 ? !periodic_x : !periodic_y; }
  // Signed distance of (x, y) from the plane of wall w, positive inside (walls ordered as
  // kWallNormal*), over a value type: the reference wall kernel (double) and the lane
  // kernels (a SIMD batch) take the same difference. No periodic test: the kernels call it
  // on wall_box(), whose walls of a periodic axis lie at -inf and +inf.
  template <class T>
  T plane_distance(int w, T x, T y) const {
    switch (w) {
      case 0:
        return x - T(xlo);
      case 1:
        return T(xhi) - x;
      case 2:
        return y - T(ylo);
      default:
        return T(yhi) - y;
    }
  }
  // The box as the wall kernels see it: the walls of a periodic axis moved to -inf and
  // +inf, so that their distance is +inf and they never touch (x - (-inf) = +inf).
  Box wall_box() const {
    Box b = *this;
    if (periodic_x) b.xlo = -__builtin_inf(), b.xhi = __builtin_inf();
    if (periodic_y) b.ylo = -__builtin_inf(), b.yhi = __builtin_inf();
    b.periodic_x = b.periodic_y = false;
    return b;
  }
  // Signed distance from wall w; +inf for a wall of a periodic axis (there is none).
  template <class T>
  T wall_distance(int w, T x, T y) const {
    if (w < 2 ? periodic_x : periodic_y) return T(__builtin_inf());
    return plane_distance(w, x, y);
  }
  // Length of wall w (the side it spans).
  double wall_length(int w) const { return w < 2 ? height() : width(); }
};

// A periodic axis must be at least this many list cutoffs (largest diameter + skin) long:
// the cell grid then has three cells or more along it, so the stencil meets each neighbour
// cell once, and a pair has one image within reach only (driver/scene/check.cpp refuses
// a smaller box).
inline constexpr double kPeriodicMinCutoffs = 3.0;

}  // namespace jamdem
