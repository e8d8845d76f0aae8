#pragma once
// The square box: four walls whose positions are part of the state (they move under
// compaction). Walls are flat, of infinite mass, and at rest between moves.
namespace jamdem {

struct Box {
  double xlo = 0.0, xhi = 0.0, ylo = 0.0, yhi = 0.0;
  double width() const { return xhi - xlo; }
  double height() const { return yhi - ylo; }
  // Signed distance of (x, y) from wall w, positive inside (walls ordered as kWallNormal*),
  // over a value type: the reference wall kernel (double) and the lane kernels (a SIMD
  // batch) take the same difference.
  template <class T>
  T wall_distance(int w, T x, T y) const {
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
  // Length of wall w (the side it spans).
  double wall_length(int w) const { return w < 2 ? height() : width(); }
};

}  // namespace jamdem
