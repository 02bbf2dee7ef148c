#include "strata/volume/resample.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "strata/util/error.h"

namespace strata {

Geometry regridded(const Geometry& g, const Index3& dims) {
  Geometry r = g;
  r.dims = dims;
  Vec3 corner_shift{0, 0, 0};  // index-space shift of voxel 0's centre, in g's voxels
  for (int a = 0; a < 3; ++a) {
    r.spacing[a] = g.spacing[a] * double(g.dims[a]) / double(dims[a]);
    corner_shift[a] = 0.5 * (double(g.dims[a]) / double(dims[a]) - 1.0);
  }
  r.origin = g.index_to_world(corner_shift);
  return r;
}

Geometry coarsened(const Geometry& g, int factor) {
  if (factor < 1)
    throw InputError("--downsample", "must be at least 1, not " + std::to_string(factor));
  Index3 d;
  for (int a = 0; a < 3; ++a)
    d[a] = std::max<std::int64_t>(1, std::llround(double(g.dims[a]) / double(factor)));
  return regridded(g, d);
}

bool same_box(const Geometry& a, const Geometry& b, double rel_tol) {
  for (int k = 0; k < 9; ++k)
    if (std::abs(a.direction[k] - b.direction[k]) > 1e-6) return false;
  auto corner = [](const Geometry& g, int c) {
    Vec3 x;
    for (int ax = 0; ax < 3; ++ax) x[ax] = (c >> ax & 1) ? double(g.dims[ax]) - 0.5 : -0.5;
    return g.index_to_world(x);
  };
  const Vec3 lo = corner(a, 0), hi = corner(a, 7);
  double diag = 0;
  for (int ax = 0; ax < 3; ++ax) diag += (hi[ax] - lo[ax]) * (hi[ax] - lo[ax]);
  const double tol = rel_tol * std::sqrt(diag);
  for (int c = 0; c < 8; ++c) {
    const Vec3 p = corner(a, c), q = corner(b, c);
    for (int ax = 0; ax < 3; ++ax)
      if (!(std::abs(p[ax] - q[ax]) <= tol)) return false;
  }
  return true;
}

Mask downsample_mask(const Mask& m, const Geometry& to) {
  const Index3& n = m.dims();
  for (int a = 0; a < 3; ++a)
    if (to.dims[a] < 1 || to.dims[a] > n[a])
      throw InputError("downsample_mask", "the coarse grid must have 1 to " + std::to_string(n[a]) +
                                              " voxels along axis " + std::to_string(a));
  if (!same_box(m.geom, to))
    throw InputError("downsample_mask", "the coarse grid covers another box than the mask");
  // Per axis, the coarse cell of each fine voxel's centre: floor((i + 0.5) * N / n), exact in
  // integers, so the vote does not depend on rounding.
  std::vector<std::int64_t> cell[3];
  for (int a = 0; a < 3; ++a) {
    cell[a].resize(std::size_t(n[a]));
    for (std::int64_t i = 0; i < n[a]; ++i)
      cell[a][std::size_t(i)] = ((2 * i + 1) * to.dims[a]) / (2 * n[a]);
  }
  std::vector<std::uint32_t> inside(to.voxel_count(), 0), total(to.voxel_count(), 0);
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j) {
      const std::size_t row = std::size_t(
          to.dims[0] * (cell[1][std::size_t(j)] + to.dims[1] * cell[2][std::size_t(k)]));
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const std::size_t c = row + std::size_t(cell[0][std::size_t(i)]);
        total[c] += 1;
        inside[c] += m(i, j, k) != 0 ? 1u : 0u;
      }
    }
  Mask r(to, 0);
  for (std::size_t c = 0; c < r.data.size(); ++c)
    r.data[c] = 2 * inside[c] >= total[c] && inside[c] > 0 ? 1 : 0;
  return r;
}

namespace {

/// The affine map from a's continuous index to b's: p0 + i axis[0] + j axis[1] + k axis[2].
struct IndexMap {
  Vec3 p0;
  std::array<Vec3, 3> axis;
  std::array<std::int64_t, 3> nearest(std::int64_t i, std::int64_t j, std::int64_t k) const {
    std::array<std::int64_t, 3> q;
    for (int b = 0; b < 3; ++b) {
      const double x =
          p0[b] + double(i) * axis[0][b] + double(j) * axis[1][b] + double(k) * axis[2][b];
      // Snapped to 1/1024 of a voxel, so that rounding noise cannot decide a tie; clamped far
      // outside any grid before the cast.
      const double snapped = std::nearbyint(x * 1024.0) / 1024.0;
      q[b] = static_cast<std::int64_t>(std::floor(std::clamp(snapped, -1e15, 1e15) + 0.5));
    }
    return q;
  }
};

IndexMap index_map(const Geometry& from, const Geometry& to) {
  IndexMap m;
  m.p0 = to.world_to_index(from.index_to_world({0, 0, 0}));
  for (int a = 0; a < 3; ++a) {
    Vec3 e{0, 0, 0};
    e[a] = 1;
    const Vec3 p = to.world_to_index(from.index_to_world(e));
    for (int b = 0; b < 3; ++b) m.axis[a][b] = p[b] - m.p0[b];
  }
  bool finite = true;
  for (int b = 0; b < 3; ++b) {
    finite = finite && std::isfinite(m.p0[b]);
    for (int a = 0; a < 3; ++a) finite = finite && std::isfinite(m.axis[a][b]);
  }
  if (!finite)
    throw InputError("mask grid", "its space directions cannot be inverted (degenerate axes)");
  return m;
}

}  // namespace

Mask resample_mask_nearest(const Mask& m, const Geometry& to, std::size_t* lost) {
  if (m.geom.same_grid(to)) {
    if (lost) *lost = 0;
    Mask r = m;
    r.geom = to;
    return r;
  }
  const IndexMap into_m = index_map(to, m.geom);
  Mask r(to);
  const Index3& n = to.dims;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const auto q = into_m.nearest(i, j, k);
        if (m.geom.contains(q[0], q[1], q[2]) && m(q[0], q[1], q[2])) r(i, j, k) = 1;
      }
  if (lost) {
    const IndexMap into_to = index_map(m.geom, to);
    *lost = 0;
    const Index3& d = m.dims();
    for (std::int64_t k = 0; k < d[2]; ++k)
      for (std::int64_t j = 0; j < d[1]; ++j)
        for (std::int64_t i = 0; i < d[0]; ++i) {
          if (!m(i, j, k)) continue;
          const auto q = into_to.nearest(i, j, k);
          if (!to.contains(q[0], q[1], q[2])) ++*lost;
        }
  }
  return r;
}

Grid<float> resample_trilinear(const Grid<float>& v, const Geometry& to) {
  if (!same_box(v.geom, to))
    throw InputError("resample_trilinear", "the grid covers another box than the volume");
  const Index3& n = v.dims();
  // Per axis, the source index (lower neighbour) and weight of each target voxel's centre.
  std::vector<std::int64_t> i0[3];
  std::vector<double> f[3];
  for (int a = 0; a < 3; ++a) {
    i0[a].resize(std::size_t(to.dims[a]));
    f[a].resize(std::size_t(to.dims[a]));
    for (std::int64_t i = 0; i < to.dims[a]; ++i) {
      const double x = std::clamp((double(i) + 0.5) * double(n[a]) / double(to.dims[a]) - 0.5, 0.0,
                                  double(n[a] - 1));
      const auto b = std::min<std::int64_t>(std::int64_t(std::floor(x)), n[a] - 1);
      i0[a][std::size_t(i)] = b;
      f[a][std::size_t(i)] = x - double(b);
    }
  }
  Grid<float> r(to, 0.0f);
  for (std::int64_t k = 0; k < to.dims[2]; ++k)
    for (std::int64_t j = 0; j < to.dims[1]; ++j)
      for (std::int64_t i = 0; i < to.dims[0]; ++i) {
        const std::int64_t b[3] = {i0[0][std::size_t(i)], i0[1][std::size_t(j)],
                                   i0[2][std::size_t(k)]};
        const double w[3] = {f[0][std::size_t(i)], f[1][std::size_t(j)], f[2][std::size_t(k)]};
        double sum = 0;
        for (int c = 0; c < 8; ++c) {
          double weight = 1;
          std::int64_t idx[3];
          for (int a = 0; a < 3; ++a) {
            const int o = c >> a & 1;
            weight *= o ? w[a] : 1.0 - w[a];
            idx[a] = std::min<std::int64_t>(b[a] + o, n[a] - 1);
          }
          if (weight > 0) sum += weight * double(v(idx[0], idx[1], idx[2]));
        }
        r(i, j, k) = float(sum);
      }
  return r;
}

}  // namespace strata
