// Sander et al.'s stretch on meshes with known maps (docs/algorithms.md §4).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "strata/eval/stretch.h"

namespace strata::eval {
namespace {

struct Mapped {
  std::vector<Vec3> p;
  std::vector<Vec2> uv;
  std::vector<std::array<std::int32_t, 3>> tris;
};

/// An n x n grid over the unit square in uv; the surface point of (u, v) is f(u, v).
template <class F>
Mapped grid_patch(int nu, int nv, F f) {
  Mapped m;
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double u = double(i) / nu, v = double(j) / nv;
      m.uv.push_back({u, v});
      m.p.push_back(f(u, v));
    }
  auto id = [&](int i, int j) { return std::int32_t(i + (nu + 1) * j); };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      m.tris.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
      m.tris.push_back({id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

TEST(Stretch, IsometricPlaneIsOne) {
  const Mapped m = grid_patch(7, 5, [](double u, double v) { return Vec3{u, v, 0}; });
  const Stretch s = sander_stretch(m.p, m.uv, m.tris);
  EXPECT_NEAR(s.l2, 1.0, 1e-9);
  EXPECT_NEAR(s.linf, 1.0, 1e-9);
  EXPECT_NEAR(s.l2_raw, 1.0, 1e-9);
  EXPECT_EQ(s.flipped, 0u);
  EXPECT_EQ(s.triangles, m.tris.size());
}

TEST(Stretch, PlaneScaledByKnownFactors) {
  for (const auto& [sx, sy] : {std::pair{2.0, 2.0}, std::pair{3.0, 0.5}, std::pair{0.25, 4.0}}) {
    // A tilted plane so that the 3D coordinates mix: the stretch only depends on the metric.
    const double c = std::cos(0.3), s = std::sin(0.3);
    const Mapped m = grid_patch(6, 9, [&](double u, double v) {
      return Vec3{sx * u * c, sy * v, sx * u * s};
    });
    const Stretch st = sander_stretch(m.p, m.uv, m.tris);
    EXPECT_NEAR(st.l2_raw, std::sqrt((sx * sx + sy * sy) / 2), 1e-9) << sx << " " << sy;
    EXPECT_NEAR(st.linf_raw, std::max(sx, sy), 1e-9);
    // Normalised: the uv domain rescaled to the surface's area (sx * sy).
    EXPECT_NEAR(st.l2, std::sqrt((sx * sx + sy * sy) / (2 * sx * sy)), 1e-9);
    EXPECT_NEAR(st.linf, std::max(sx, sy) / std::sqrt(sx * sy), 1e-9);
    EXPECT_NEAR(st.surface_area, sx * sy, 1e-9);
    EXPECT_EQ(st.flipped, 0u);
  }
}

TEST(Stretch, MirroredMapGivesTheSameValues) {
  const Mapped m = grid_patch(4, 4, [](double u, double v) { return Vec3{2 * u, v, 0}; });
  Mapped mirrored = m;
  for (auto& q : mirrored.uv) q[0] = 1 - q[0];
  const Stretch a = sander_stretch(m.p, m.uv, m.tris), b = sander_stretch(m.p, mirrored.uv, m.tris);
  EXPECT_FALSE(a.mirrored);
  EXPECT_TRUE(b.mirrored);
  EXPECT_NEAR(a.l2_raw, b.l2_raw, 1e-12);
  EXPECT_NEAR(a.linf_raw, b.linf_raw, 1e-12);
  EXPECT_EQ(b.flipped, 0u);
}

TEST(Stretch, CylinderUnrolled) {
  // u = angle / 2pi, v = z / H over a cylinder of radius R: every triangle is a flat piece of
  // the chord polygon, so S_s is a chord of length 2 R sin(dtheta / 2) per du = 1 / n and S_t
  // the axis over dv, orthogonal to it.
  const double R = 3.0, H = 5.0;
  const int n = 24, nz = 7;
  const Mapped m = grid_patch(n, nz, [&](double u, double v) {
    const double t = 2 * std::numbers::pi * u;
    return Vec3{R * std::cos(t), R * std::sin(t), H * v};
  });
  const double ss = 2 * R * std::sin(std::numbers::pi / n) * n;
  const Stretch s = sander_stretch(m.p, m.uv, m.tris);
  EXPECT_NEAR(s.l2_raw, std::sqrt((ss * ss + H * H) / 2), 1e-9);
  EXPECT_NEAR(s.linf_raw, std::max(ss, H), 1e-9);
  EXPECT_NEAR(s.l2, std::sqrt((ss * ss + H * H) / (2 * ss * H)), 1e-9);
  EXPECT_EQ(s.flipped, 0u);
}

TEST(Stretch, FlippedTrianglesAreCountedAndLeftOut) {
  Mapped m = grid_patch(4, 4, [](double u, double v) { return Vec3{u, v, 0}; });
  const std::size_t all = m.tris.size();
  // Fold one interior vertex over its neighbours: the triangles around it reverse.
  m.uv[6 + 5] = {0.5, 0.2};  // vertex (1, 2) -> far below its row
  const Stretch s = sander_stretch(m.p, m.uv, m.tris);
  EXPECT_GT(s.flipped, 0u);
  EXPECT_EQ(s.flipped + s.triangles, all);
  EXPECT_FALSE(s.mirrored);
}

// Sander et al. give a flipped triangle infinite stretch: the median that counts them so sits
// higher than the one that leaves them out, by their share of the area, and equals it without
// flips.  The surface stretches more and more along u and v (x = u + u^2, y = v + v^2 / 2), so
// every triangle has its own stretch and any weight added at the top moves the median up.
TEST(Stretch, TheMedianWithFlipsCountedAsInfiniteSitsHigher) {
  Mapped m = grid_patch(20, 4, [](double u, double v) {
    return Vec3{u + u * u, v + 0.5 * v * v, 0};
  });
  const Stretch plain = sander_stretch(m.p, m.uv, m.tris);
  EXPECT_EQ(plain.flipped, 0u);
  EXPECT_EQ(plain.flipped_area_fraction, 0.0);
  EXPECT_DOUBLE_EQ(plain.l2_median_flips_infinite, plain.l2_median);
  // Fold four interior vertices below their rows: the triangles around them reverse (about a
  // tenth of the area, at low stretch).
  for (const auto& [i, j] : {std::pair(2, 1), std::pair(2, 3), std::pair(5, 2), std::pair(8, 2)})
    m.uv[std::size_t(i + 21 * j)] = {double(i) / 20, -0.3};
  const Stretch folded = sander_stretch(m.p, m.uv, m.tris);
  ASSERT_GT(folded.flipped, 0u);
  double flipped_area = 0, all_area = 0;
  for (const auto& f : m.tris) {
    const Vec3 &a = m.p[std::size_t(f[0])], &b = m.p[std::size_t(f[1])],
               &c = m.p[std::size_t(f[2])];
    const double area =
        0.5 * std::abs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    all_area += area;
    const Vec2 &p = m.uv[std::size_t(f[0])], &q = m.uv[std::size_t(f[1])],
               &r = m.uv[std::size_t(f[2])];
    if ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]) <= 0) flipped_area += area;
  }
  EXPECT_NEAR(folded.flipped_area_fraction, flipped_area / all_area, 1e-12);
  EXPECT_GT(folded.flipped_area_fraction, 0.0);
  EXPECT_GT(folded.l2_median_flips_infinite, folded.l2_median);
}

TEST(Stretch, DegenerateSurfaceTrianglesAreSkipped) {
  Mapped m = grid_patch(2, 2, [](double u, double v) { return Vec3{u, v, 0}; });
  m.p.push_back({0, 0, 0});
  m.uv.push_back({0.5, 0.5});
  m.tris.push_back({0, 0, std::int32_t(m.p.size() - 1)});
  const Stretch s = sander_stretch(m.p, m.uv, m.tris);
  EXPECT_EQ(s.degenerate, 1u);
  EXPECT_NEAR(s.l2_raw, 1.0, 1e-9);
}

// The per-triangle figures a mesh is coloured by: the area-weighted root mean square of the
// finite ones is the mesh's L2, a flipped triangle is +infinity and a skipped one NaN.  The
// surface stretches more towards (1, 1), so a wrong triangle order or scale shows.
TEST(Stretch, PerTriangleValuesAddUpToTheMeshsL2) {
  Mapped m = grid_patch(12, 10, [](double u, double v) {
    return Vec3{u + u * u, v + 0.5 * v * v, 0.3 * u * v};
  });
  for (const auto& [i, j] : {std::pair(3, 4), std::pair(8, 6)})
    m.uv[std::size_t(i + 13 * j)] = {double(i) / 12, -0.2};  // folds: flipped triangles
  std::vector<bool> use(m.tris.size(), true);
  use[0] = use[50] = false;
  std::vector<float> per;
  const Stretch s = sander_stretch(m.p, m.uv, m.tris, &use, &per);
  ASSERT_EQ(per.size(), m.tris.size());
  ASSERT_GT(s.flipped, 0u);
  EXPECT_TRUE(std::isnan(per[0]) && std::isnan(per[50]));
  std::size_t inf = 0, finite = 0;
  double sum = 0, area = 0, lo = 1e300, hi = 0;
  for (std::size_t t = 0; t < per.size(); ++t) {
    if (std::isinf(per[t])) ++inf;
    if (!std::isfinite(per[t])) continue;
    ++finite;
    const Vec3 &a = m.p[std::size_t(m.tris[t][0])], &b = m.p[std::size_t(m.tris[t][1])],
               &c = m.p[std::size_t(m.tris[t][2])];
    const Vec3 e{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, f{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const Vec3 n{e[1] * f[2] - e[2] * f[1], e[2] * f[0] - e[0] * f[2], e[0] * f[1] - e[1] * f[0]};
    const double a3 = 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    sum += a3 * double(per[t]) * double(per[t]);
    area += a3;
    lo = std::min(lo, double(per[t]));
    hi = std::max(hi, double(per[t]));
  }
  EXPECT_EQ(inf, s.flipped);
  EXPECT_EQ(finite, s.triangles);
  EXPECT_NEAR(std::sqrt(sum / area), s.l2, 1e-5 * s.l2);
  EXPECT_GT(hi, 1.5 * lo);  // the values differ: each triangle has its own
  // Without the output the figures are the same.
  const Stretch plain = sander_stretch(m.p, m.uv, m.tris, &use);
  EXPECT_EQ(plain.l2, s.l2);
  EXPECT_EQ(plain.flipped, s.flipped);
}

}  // namespace
}  // namespace strata::eval
