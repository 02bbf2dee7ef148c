// Fig. 18's delta profile and Fig. 17's harmonic w.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "strata/eval/plot.h"
#include "strata/eval/volume_metrics.h"
#include "strata/render/analytic_uvw.h"
#include "strata/volume/phantom.h"

namespace strata::eval {
namespace {

TEST(DeltaProfile, NaturalCylinderFollowsTheAnalyticLaw) {
  // u = angle / 2pi, v = z / H, w = r / R.  A unit step along x or y at radius r changes u by
  // |sin| or |cos| of the angle over 2 pi r (mean 2 / pi), a step along z changes v by 1 / H, so
  // the mean over the three axes is 2 / (3 pi^2 r) + 1 / (3 H); over a bin of w (voxels spread in
  // proportion to r) the mean of 1 / r is 1 / (R w_centre).  With the axial part taken off, the
  // profile times w is the same constant 2 / (3 pi^2 R) over the whole range (within 15 %: the
  // lattice samples the angle of each thin ring unevenly).
  const PhantomOptions po{.size = 64};
  const Phantom ph = make_phantom(PhantomKind::cylinder, po);
  const double R = ph.facts["layers"][0]["radius"].get<double>();
  const double H = ph.facts["layers"][0]["height"].get<double>();
  const DeltaProfile d = delta_profile(render::analytic_uvw(PhantomKind::cylinder, po), 10);
  ASSERT_EQ(d.mean.size(), 10u);
  EXPECT_GT(d.seam_pairs, 0u);  // the pairs across angle 0 are left out
  const double constant = 2 / (3 * std::numbers::pi * std::numbers::pi * R);
  int checked = 0;
  for (std::size_t b = 0; b < d.mean.size(); ++b) {
    const double w = d.w_center[b];
    if (w < 0.2 || w > 0.95) continue;  // the axis (few voxels, finite steps) and the rim
    ASSERT_GT(d.count[b], 100u);
    const double rescaled = (d.mean[b] - 1 / (3 * H)) * w;
    EXPECT_NEAR(rescaled, constant, 0.15 * constant) << "bin " << b << " w " << w;
    ++checked;
  }
  EXPECT_GE(checked, 7);
  // So the raw profile of this natural parametrization is far from constant over w: the angular
  // u changes fastest near the axis (bins 2 and 8: w = 0.25 and 0.85).
  EXPECT_GT(d.mean[2] / d.mean[8], 2.0);
}

TEST(DeltaProfile, ScalesWithTheSpacing) {
  const PhantomOptions po{.size = 32};
  render::UvwVolume uvw = render::analytic_uvw(PhantomKind::cylinder, po);
  const DeltaProfile a = delta_profile(uvw, 10);
  uvw.geom.spacing = {2, 2, 2};
  const DeltaProfile b = delta_profile(uvw, 10);
  for (std::size_t i = 0; i < a.mean.size(); ++i) EXPECT_NEAR(b.mean[i], a.mean[i] / 2, 1e-12);
}

/// A ball of radius r, valid inside, w = 0 at its centre voxel only.
render::UvwVolume ball_uvw(int r) {
  const Mask m = centred_ball(r);
  render::UvwVolume u;
  u.geom = m.geom;
  u.data.assign(m.data.size(), {0, 0, 1, 0});
  for (std::size_t n = 0; n < m.data.size(); ++n)
    if (m.data[n]) u.data[n][3] = 1;
  const std::int64_t c = m.geom.dims[0] / 2;
  u.data[m.geom.linear(c, c, c)][2] = 0;
  return u;
}

TEST(HarmonicW, PointSkeletonInABall) {
  const int r = 10;
  const render::UvwVolume uvw = ball_uvw(r);
  const HarmonicW h = harmonic_w(uvw);
  EXPECT_EQ(h.skeleton_voxels, 1u);
  EXPECT_GT(h.surface_voxels, 100u);
  EXPECT_LT(h.relative_residual, 1e-6);
  const Index3& n = uvw.geom.dims;
  const std::int64_t c = n[0] / 2;
  EXPECT_EQ(h.w[uvw.geom.linear(c, c, c)], 0.0f);
  // Maximum principle, and w grows with the distance from the centre (shell means).
  std::vector<double> sum(r + 2, 0), cnt(r + 2, 0);
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const float w = h.w[uvw.geom.linear(i, j, k)];
        if (uvw(i, j, k)[3] < 0.5f) {
          EXPECT_TRUE(std::isnan(w));
          continue;
        }
        EXPECT_GE(w, 0.0f);
        EXPECT_LE(w, 1.0f);
        const double d =
            std::sqrt(double((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c)));
        sum[std::size_t(d)] += w;
        ++cnt[std::size_t(d)];
      }
  for (int s = 2; s < r; ++s) EXPECT_GT(sum[s] / cnt[s], sum[s - 1] / cnt[s - 1]) << s;
  // Harmonic about a point: w rises steeply near the centre (1 - r0 / d shape), so more than half
  // the shell of radius r / 2 is above 0.5, unlike the linear w = d / R.
  EXPECT_GT(sum[r / 2] / cnt[r / 2], 0.6);
}

TEST(WHistogram, CountsEveryValidVoxelOnce) {
  const std::vector<float> w{0.0f, 0.05f, 0.5f, 0.999f, 1.0f, 0.3f};
  const std::vector<bool> valid{true, true, true, true, true, false};
  const auto h = w_histogram(w, valid, 10);
  ASSERT_EQ(h.size(), 10u);
  EXPECT_EQ(h[0], 2u);
  EXPECT_EQ(h[5], 1u);
  EXPECT_EQ(h[9], 2u);  // w = 1 in the last bin
  EXPECT_EQ(h[3], 0u);  // the invalid voxel is not counted
}

TEST(CubeCoverage, CountsTheCellsReached) {
  render::UvwVolume u;
  u.geom.dims = {4, 1, 1};
  u.data = {{0.05f, 0.05f, 0.05f, 1},
            {0.06f, 0.04f, 0.95f, 1},
            {0.55f, 0.55f, 1.0f, 1},
            {0.9f, 0.9f, 0.9f, 0}};
  const CubeCoverage c = cube_coverage(u, 10);
  EXPECT_DOUBLE_EQ(c.uvw,
                   3.0 / 1000);  // w = 1 falls in the last cell; the invalid voxel counts not
  EXPECT_DOUBLE_EQ(c.uv, 2.0 / 100);
  // The natural cylinder reaches the whole uv square.
  EXPECT_DOUBLE_EQ(cube_coverage(render::analytic_uvw(PhantomKind::cylinder, {.size = 32})).uv,
                   1.0);
}

TEST(Plot, AxisTopsAreShortNumbers) {
  EXPECT_DOUBLE_EQ(nice_ceiling(0.6066), 0.8);
  EXPECT_DOUBLE_EQ(nice_ceiling(0.98), 1.0);
  EXPECT_DOUBLE_EQ(nice_ceiling(1.0), 1.0);
  EXPECT_DOUBLE_EQ(nice_ceiling(1.3), 1.5);
  EXPECT_DOUBLE_EQ(nice_ceiling(0.0213), 0.025);
  EXPECT_DOUBLE_EQ(nice_ceiling(0), 1.0);
  for (double v = 0.011; v < 300; v *= 1.37) {
    EXPECT_GE(nice_ceiling(v), v);
    EXPECT_LE(nice_ceiling(v), 1.34 * v);  // 1.5 -> 2, 3 -> 4, 6 -> 8: the widest steps
  }
}

TEST(Plot, TheLegendStaysOffTheCurves) {
  // A curve high across the whole plot (under both top corners' legend) and one rising through
  // the bottom left: the legend goes to the bottom right, the one corner no curve crosses; every
  // pixel of both curves stays in its colour (a legend box over them would whiten them).
  const Series high{{0, 0.5, 1}, {0.93, 0.93, 0.93}, {}, Rgb{30, 30, 200}, "high"};
  const Series rise{{0, 1}, {0.1, 0.5}, {}, Rgb{200, 30, 30}, "rising"};
  const PlotText text{"t", "x", "y"};
  const render::Image img = line_plot({high, rise}, 0, 1, 0, 1, text, 560, 380);
  const PlotArea a = plot_area(text, 560, 380);
  const double pw = a.right - a.left, ph = a.bottom - a.top;
  int on_high = 0, on_rise = 0, n = 0;
  for (int x = a.left + 4; x < a.right - 4; ++x, ++n) {
    const double f = (x - a.left) / pw;
    const std::uint8_t* p = img.at(x, int(std::lround(a.bottom - 0.93 * ph)));
    on_high += p[2] > 150 && p[0] < 100 ? 1 : 0;
    const std::uint8_t* q = img.at(x, int(std::lround(a.bottom - (0.1 + 0.4 * f) * ph)));
    on_rise += q[0] > 150 && q[2] < 100 ? 1 : 0;
  }
  EXPECT_GT(on_high, n * 95 / 100);
  EXPECT_GT(on_rise, n * 95 / 100);
  // The legend's words (dark ink) are in the bottom right quarter of the area.
  auto ink = [&](int x0, int y0, int x1, int y1) {
    int k = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const std::uint8_t* p = img.at(x, y);
        k += p[0] < 90 && p[1] < 90 && p[2] < 90 ? 1 : 0;
      }
    return k;
  };
  const int mx = (a.left + a.right) / 2, my = (a.top + a.bottom) / 2;
  EXPECT_GT(ink(mx, my, a.right - 2, a.bottom - 2), 30);
  EXPECT_EQ(ink(a.left + 2, a.top + 2, a.right - 2, my), 0);
}

// Fig. 17's slices keep the scan's proportions: a CT of 3 mm slices under 1 mm pixels is three
// times as tall as its voxel count says (the cranium's slice was drawn 2.4:1 for 1.5:1), and a
// colour bar says what the colours mean.
TEST(Plot, ASliceKeepsThePhysicalProportionsAndHasAColourBar) {
  const Index3 dims{40, 30, 20};
  std::vector<float> field(std::size_t(dims[0] * dims[1] * dims[2]));
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i)
        field[std::size_t(i + dims[0] * (j + dims[1] * k))] = float(k) / float(dims[2] - 1);
  // Across y: x (40 voxels of 1 mm) to the right, z (20 of 3 mm) up: 40 by 60 mm.
  const render::Image img = slice_image(field, dims, {1, 1, 3}, 1, 15, "w", 300);
  const int slice_h = img.height - 34;
  EXPECT_EQ(slice_h, 300);
  EXPECT_EQ(img.width, 200);
  // z runs up: the top row is w = 1 (blue), the bottom one w = 0 (red).
  EXPECT_GT(img.at(100, 1)[2], img.at(100, 1)[0]);
  EXPECT_GT(img.at(100, slice_h - 2)[0], img.at(100, slice_h - 2)[2]);
  // Each voxel is a block 15 pixels tall: rows 0 and 14 hold the same voxel, 15 the next.
  EXPECT_EQ(img.at(100, 0)[1], img.at(100, 14)[1]);
  EXPECT_NE(img.at(100, 0)[1], img.at(100, 16)[1]);
  // The bar below: red at its left end, blue at its right.
  const std::uint8_t* left = img.at(img.width / 6 + 1, slice_h + 8);
  const std::uint8_t* right = img.at(img.width - img.width / 6 - 2, slice_h + 8);
  EXPECT_GT(left[0], left[2] + 100);
  EXPECT_GT(right[2], right[0] + 100);
}

}  // namespace
}  // namespace strata::eval
