#pragma once
// Analytic test shapes for the mask tests (voxel centres at integer indices).
#include <cmath>
#include <cstdint>
#include <functional>

#include "strata/volume/grid.h"

namespace strata::test {

inline Geometry cube_geom(std::int64_t n) {
  Geometry g;
  g.dims = {n, n, n};
  return g;
}

/// Mask of the voxels (i, j, k) where inside(x, y, z) holds, with (x, y, z) = (i, j, k) - centre.
inline Mask shape(std::int64_t n, const std::function<bool(double, double, double)>& inside,
                  double centre = -1) {
  if (centre < 0) centre = static_cast<double>(n - 1) / 2;
  Mask m(cube_geom(n), 0);
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i)
        m(i, j, k) = inside(static_cast<double>(i) - centre, static_cast<double>(j) - centre,
                            static_cast<double>(k) - centre);
  return m;
}

inline bool in_ball(double x, double y, double z, double r) {
  return x * x + y * y + z * z <= r * r;
}

/// Torus around the z axis: ring radius R, tube radius r.
inline bool in_torus(double x, double y, double z, double R, double r) {
  const double q = std::sqrt(x * x + y * y) - R;
  return q * q + z * z <= r * r;
}

inline Mask sphere(std::int64_t n, double r) {
  return shape(n, [r](double x, double y, double z) { return in_ball(x, y, z, r); });
}

inline Mask torus(std::int64_t n, double R, double r) {
  return shape(n, [R, r](double x, double y, double z) { return in_torus(x, y, z, R, r); });
}

inline std::size_t count(const Mask& m) {
  std::size_t c = 0;
  for (auto v : m.data) c += v != 0;
  return c;
}

}  // namespace strata::test
