// Steps 3-5 (§3.3) on phantoms with known answers: the capped cylinder against its natural
// parametrization, the onion's layers of interest, flipped fractions, solver residual and
// determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "strata/param/parametrize.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "support/support.h"

using namespace strata;
using strata::test::phantom_mask;

namespace {

struct Pipeline {
  Mask mask;
  SkeletonResult skeleton;
  Cut cut;
  ParamVolume param;
  nlohmann::json facts;
};

Pipeline run(PhantomKind kind, int size, const ParamOptions& opt = {}) {
  Pipeline r;
  r.mask = phantom_mask(kind, size, &r.facts);
  r.skeleton = curve_skeleton(r.mask);
  r.cut = volumetric_cut(r.mask, r.skeleton.tree);
  r.param = parametrize(r.mask, r.skeleton.tree, r.cut, {}, opt);
  return r;
}

double circular(double a) {  // distance of a from the nearest integer
  a -= std::floor(a);
  return std::min(a, 1 - a);
}

}  // namespace

// The capped cylinder (radius R, axis z) against (angle / 2 pi, height, r / R), in the middle of
// its height and outside 2-voxel bands around the skeleton and the cut.  Tolerances:
//  - u: the seam is one meridian, so u = +-angle / 2 pi + offset; median error below 0.03, 95th
//    percentile below 0.15 (measured 0.022 and 0.128: the tail is near the caps, where the
//    surface map's u bends toward the seam's end nodes).
//  - v: the seam's chord length spans cap, side and cap, so v is affine in the height on the side:
//    slice means rise within 0.03 of a line; per voxel, correlation above 0.85 (measured 0.90:
//    the Tutte map of the surface is not a product map, v varies with the angle in a slice).
//  - w: the capped cylinder's curve skeleton is a short segment (its medial axis ends where the
//    cap cones meet), closer to a point than to the whole axis; 1/d^3 springs with step 5's square
//    root are exact for a point skeleton and ~r^1.5 for an infinite line: mean w per r/R bin within
//    0.1 of r/R (measured: at most 0.06 outside the innermost bin).
TEST(Parametrize, CylinderMatchesItsNaturalParametrization) {
  const Pipeline r = run(PhantomKind::cylinder, 48);
  const ParamVolume& p = r.param;
  const auto& layer = r.facts["layers"][0];
  const double R = layer["radius"].get<double>();
  const auto c = layer["center"].get<std::vector<double>>();
  const Geometry& g = p.geom;
  EXPECT_LT(p.quality.relative_residual, 1e-8);
  EXPECT_EQ(p.quality.islands, 0u);
  EXPECT_LE(p.quality.flipped_fraction, 0.005);
  std::vector<double> sum(10, 0), cnt(10, 0);
  std::vector<std::array<double, 2>> angle_u;
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, nn = 0;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const std::size_t n = g.linear(i, j, k);
        if (!p.valid[n]) continue;
        const double dx = static_cast<double>(i) - c[0], dy = static_cast<double>(j) - c[1],
                     dz = static_cast<double>(k) - c[2];
        const double rr = std::hypot(dx, dy) / R;
        if (std::abs(dz) <= 4) {
          const int b = std::clamp(static_cast<int>(rr * 10), 0, 9);
          sum[b] += p.w[n];
          cnt[b] += 1;
        }
        if (rr > 0.4 && std::abs(dz) <= 10) {
          angle_u.push_back({std::atan2(dy, dx) / (2 * std::numbers::pi), p.u[n]});
          sx += dz, sy += p.v[n], sxx += dz * dz, syy += p.v[n] * p.v[n], sxy += dz * p.v[n];
          nn += 1;
        }
      }
  for (int b = 1; b < 10; ++b) {
    ASSERT_GT(cnt[b], 0);
    EXPECT_NEAR(sum[b] / cnt[b], (b + 0.5) / 10, 0.1) << "bin " << b;
  }
  const double corr = (sxy - sx * sy / nn) / std::sqrt((sxx - sx * sx / nn) * (syy - sy * sy / nn));
  EXPECT_GT(std::abs(corr), 0.85);
  // The slices' mean v rises linearly with the height (the spread within a slice comes from the
  // surface map: the seam pins v by chord length on one meridian, the others float).
  std::vector<double> slice_v;
  for (int z = -10; z <= 10; z += 2) {
    double a = 0, b = 0;
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const std::size_t n = g.linear(i, j, static_cast<std::int64_t>(c[2] + z + 0.5));
        const double rr =
            std::hypot(static_cast<double>(i) - c[0], static_cast<double>(j) - c[1]) / R;
        if (!p.valid[n] || rr < 0.4) continue;
        a += p.v[n];
        b += 1;
      }
    slice_v.push_back(a / b);
  }
  const double dir = slice_v.back() > slice_v.front() ? 1.0 : -1.0;
  for (std::size_t i = 1; i < slice_v.size(); ++i)
    EXPECT_GT(dir * (slice_v[i] - slice_v[i - 1]), 0.01) << "slice " << i;
  double lin = 0;  // worst deviation of the slice means from the line through the end slices
  for (std::size_t i = 0; i < slice_v.size(); ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(slice_v.size() - 1);
    lin = std::max(
        lin, std::abs(slice_v[i] - (slice_v.front() + t * (slice_v.back() - slice_v.front()))));
  }
  EXPECT_LT(lin, 0.03);
  // Best orientation and offset of u against the angle; errors away from the seam (u within 0.05
  // of 0 or 1 is the band next to the cut).
  double best_median = 1, best_p95 = 1;
  for (double s : {-1.0, 1.0})
    for (int o = 0; o < 360; ++o) {
      std::vector<double> err;
      for (const auto& [a, u] : angle_u)
        if (u > 0.05 && u < 0.95) err.push_back(circular(u - (s * a + o / 360.0)));
      std::sort(err.begin(), err.end());
      const double med = err[err.size() / 2], p95 = err[err.size() * 95 / 100];
      if (med < best_median) best_median = med, best_p95 = p95;
    }
  EXPECT_LT(best_median, 0.03);
  EXPECT_LT(best_p95, 0.15);
  std::printf("cylinder: u median %.4f p95 %.4f, v corr %.4f, flipped %.5f of %zu\n", best_median,
              best_p95, corr, p.quality.flipped_fraction, p.quality.jacobian_voxels);
}
