// Steps 3-5 (§3.3) on phantoms with known answers: the capped cylinder against its natural
// parametrization, the onion's layers of interest, flipped fractions, solver residual and
// determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "strata/param/parametrize.h"
#include "strata/param/pipeline.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/phantom.h"
#include "strata/volume/topology.h"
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

// The onion with its middle shell and core as layers of interest: each layer's shell sits at its
// w, w grows from the core out, and the <u, v> of the nested layers are synchronized: an inner
// shell voxel has the uv of the outer-surface voxel on the same ray from the centre.
TEST(Parametrize, OnionLayersSitAtTheirWAndAreSynchronized) {
  nlohmann::json facts;
  const Phantom ph = make_phantom(PhantomKind::onion, {.size = 48});
  const Volume vol{ph.volume};
  const Mask outer = classify(vol, parse_spec("iso:500"));
  const SkeletonResult s = curve_skeleton(outer);
  const Cut cut = volumetric_cut(outer, s.tree);
  std::vector<LayerOfInterest> layers{{"iso:1500", classify(vol, parse_spec("iso:1500")), {}},
                                      {"iso:2500", classify(vol, parse_spec("iso:2500")), 0.3}};
  const ParamVolume p = parametrize(outer, s.tree, cut, layers);
  ASSERT_EQ(p.layers.size(), 2u);
  EXPECT_FALSE(p.layers[0].user_w);
  EXPECT_TRUE(p.layers[1].user_w);
  EXPECT_DOUBLE_EQ(p.layers[1].w, 0.3);
  // d_f / d_o of concentric spheres around a point skeleton is the radius ratio 0.30 / 0.42.
  EXPECT_NEAR(p.layers[0].w, 0.30 / 0.42, 0.05);
  EXPECT_LT(p.quality.relative_residual, 1e-8);
  EXPECT_LE(p.quality.flipped_fraction, 0.005);
  // The flips near each surface: the bands around the three surfaces cover the band around all
  // of them (they overlap where shells lie within 4 voxels), each lies inside it.
  const ParamQuality& q = p.quality;
  std::size_t bands = q.near_outer_voxels;
  EXPECT_GT(q.near_outer_voxels, 0u);
  EXPECT_LE(q.near_outer_voxels, q.near_surface_voxels);
  EXPECT_LE(q.flipped_near_outer, 0.01);
  for (const auto& l : p.layers) {
    EXPECT_GT(l.near_voxels, 0u) << l.name;
    EXPECT_LE(l.near_voxels, q.near_surface_voxels) << l.name;
    EXPECT_LE(l.flipped_near, 0.01) << l.name;
    bands += l.near_voxels;
  }
  EXPECT_GE(bands, q.near_surface_voxels);
  // The core's shell is a smaller sphere than the middle one: fewer voxels near it (the outer
  // surface's band has one side in the object, a shell's two).
  EXPECT_LT(p.layers[1].near_voxels, p.layers[0].near_voxels);
  const Geometry& g = p.geom;
  const auto centre = ph.facts["layers"][0]["center"].get<std::vector<double>>();
  // Outer-surface voxels by direction, to look up the ray's outer uv.
  const Mask surf = outer_surface(outer);
  std::vector<std::pair<Vec3, std::size_t>> dirs;
  for (std::size_t n = 0; n < surf.data.size(); ++n)
    if (surf.data[n]) {
      const Index3 v = g.unlinear(n);
      Vec3 d{static_cast<double>(v[0]) - centre[0], static_cast<double>(v[1]) - centre[1],
             static_cast<double>(v[2]) - centre[2]};
      const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      dirs.push_back({{d[0] / l, d[1] / l, d[2] / l}, n});
    }
  for (std::size_t li = 0; li < layers.size(); ++li) {
    Mask region = layers[li].region;
    std::vector<double> err;
    for (std::int64_t k = 1; k + 1 < g.dims[2]; ++k)
      for (std::int64_t j = 1; j + 1 < g.dims[1]; ++j)
        for (std::int64_t i = 1; i + 1 < g.dims[0]; ++i) {
          const std::size_t n = g.linear(i, j, k);
          if (!region.data[n]) continue;
          const bool shell =
              !region.data[n - 1] || !region.data[n + 1] || !region.data[g.linear(i, j - 1, k)] ||
              !region.data[g.linear(i, j + 1, k)] || !region.data[g.linear(i, j, k - 1)] ||
              !region.data[g.linear(i, j, k + 1)];
          if (!shell) continue;
          EXPECT_FLOAT_EQ(p.w[n], static_cast<float>(p.layers[li].w));
          Vec3 d{static_cast<double>(i) - centre[0], static_cast<double>(j) - centre[1],
                 static_cast<double>(k) - centre[2]};
          const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
          std::size_t best = 0;
          double best_dot = -2;
          for (const auto& [e, m] : dirs) {
            const double c = (e[0] * d[0] + e[1] * d[1] + e[2] * d[2]) / l;
            if (c > best_dot) best_dot = c, best = m;
          }
          // uv distance, with u periodic across the seam (single seam path: u = 0 and 1 meet).
          const double du = circular(p.u[n] - p.u[best]), dv = std::abs(p.v[n] - p.v[best]);
          err.push_back(std::hypot(du, dv));
        }
    ASSERT_GT(err.size(), 50u);
    std::sort(err.begin(), err.end());
    const double med = err[err.size() / 2], p90 = err[err.size() * 9 / 10];
    std::printf(
        "layer %s: w %.3f, uv vs outer on the same ray: median %.4f p90 %.4f, coverage %.2f\n",
        layers[li].name.c_str(), p.layers[li].w, med, p90, p.layers[li].uv_coverage);
    // Measured (median, p90): the middle shell 0.018 0.046 with the uniform surface map, 0.023
    // 0.065 with step 3's stretch reweighting (the default), 0.020 0.055 with the seam's jump
    // across the cut (session 16); the core 0.048 0.097, 0.050 0.107 and 0.034 0.074:
    // the reweighted surface map is less harmonic, so the interior's harmonic relaxation follows
    // the radial projection a little less closely.
    EXPECT_LT(med, 0.06);
    EXPECT_LT(p90, 0.12);
  }
  // w grows outward: the core's shell below the middle shell below the surface.
  EXPECT_LT(p.layers[1].w, p.layers[0].w);
  EXPECT_GT(p.quality.w_monotone_fraction, 0.9);
}

// Beside the seam u runs on at its own rate.  Held at their seam side's uv (the paper's
// reading), the voxels next to a staircase cut sheet sat two or three in a row at the same u, a
// band where a texture stood still; with the seam's jump on the springs across the cut, face
// neighbours with the very same u are as rare there as anywhere (measured on the 48^3 sphere:
// 2460 such pairs held, 24 with the jump).
TEST(Parametrize, TheSeamsJumpLeavesNoBandOfStillUBesideTheCut) {
  ParamOptions held;
  held.hold_cut_uv = true;
  std::size_t ties[2] = {0, 0};
  for (const bool jump : {false, true}) {
    const Pipeline r = run(PhantomKind::sphere, 48, jump ? ParamOptions{} : held);
    const ParamVolume& p = r.param;
    const Geometry& g = p.geom;
    for (std::int64_t k = 0; k + 1 < g.dims[2]; ++k)
      for (std::int64_t j = 0; j + 1 < g.dims[1]; ++j)
        for (std::int64_t i = 0; i + 1 < g.dims[0]; ++i) {
          const std::size_t n = g.linear(i, j, k);
          if (!p.valid[n]) continue;
          for (const std::size_t o :
               {g.linear(i + 1, j, k), g.linear(i, j + 1, k), g.linear(i, j, k + 1)}) {
            if (!p.valid[o]) continue;
            ties[jump] += p.u[n] == p.u[o] ? 1 : 0;
          }
        }
    std::printf("%s: %zu face neighbours with the same u, residual %g, flipped %g\n",
                jump ? "jump" : "held", ties[jump], p.quality.relative_residual,
                p.quality.flipped_fraction);
    EXPECT_LT(p.quality.relative_residual, 1e-7);
    EXPECT_LE(p.quality.flipped_fraction, 0.005);
  }
  EXPECT_GT(ties[0], 500u);
  EXPECT_LT(10 * ties[1], ties[0]);
}

// The bound on fold-overs: at most 0.5 % of the voxels (outside 2-voxel bands around the
// skeleton and the cut) have a uvw Jacobian of the wrong sign.
TEST(Parametrize, FlippedFractionOnThePhantoms) {
  for (PhantomKind kind :
       {PhantomKind::sphere, PhantomKind::cylinder, PhantomKind::hand, PhantomKind::tooth}) {
    // The hand's fingers are ~6 voxels thick at 48^3: nearly every voxel is in a band there.
    const Pipeline r = run(kind, kind == PhantomKind::hand ? 96 : 48);
    const auto& q = r.param.quality;
    std::printf("%s: flipped %.5f of %zu voxels, residual %.2e, w monotone %.3f, coverage %.2f\n",
                std::string(to_string(kind)).c_str(), q.flipped_fraction, q.jacobian_voxels,
                q.relative_residual, q.w_monotone_fraction, q.outer_uv_coverage);
    EXPECT_GT(q.jacobian_voxels, 500u) << to_string(kind);
    EXPECT_LE(q.flipped_fraction, 0.005) << to_string(kind);
    EXPECT_LT(q.relative_residual, 1e-8) << to_string(kind);
    EXPECT_EQ(q.islands, 0u) << to_string(kind);
    for (std::size_t n = 0; n < r.param.valid.size(); ++n) {
      ASSERT_EQ(r.param.valid[n], r.mask.data[n]);
      if (!r.param.valid[n]) continue;
      for (float x : {r.param.u[n], r.param.v[n], r.param.w[n]}) {
        ASSERT_GE(x, 0.f);
        ASSERT_LE(x, 1.f);
      }
    }
  }
}

TEST(Parametrize, Deterministic) {
  const Pipeline a = run(PhantomKind::hand, 40), b = run(PhantomKind::hand, 40);
  EXPECT_EQ(a.param.u, b.param.u);
  EXPECT_EQ(a.param.v, b.param.v);
  EXPECT_EQ(a.param.w, b.param.w);
}

TEST(Parametrize, RejectsBadLayers) {
  const Pipeline r = run(PhantomKind::sphere, 32);
  Mask empty = r.mask;
  std::fill(empty.data.begin(), empty.data.end(), 0);
  EXPECT_THROW(parametrize(r.mask, r.skeleton.tree, r.cut, {{"empty", empty, {}}}), InputError);
  EXPECT_THROW(parametrize(r.mask, r.skeleton.tree, r.cut, {{"w", r.mask, 1.5}}), InputError);
  Mask other;
  other.geom.dims = {8, 8, 8};
  other.data.assign(512, 1);
  EXPECT_THROW(parametrize(r.mask, r.skeleton.tree, r.cut, {{"grid", other, {}}}), InputError);
}

namespace {

/// An ellipsoid (semi-axes a, b, b along x, y, z) centred in its grid.
Mask ellipsoid(int a, int b) {
  Geometry g;
  g.dims = {2 * a + 5, 2 * b + 5, 2 * b + 5};
  Mask m(g, 0);
  const double cx = a + 2, c = b + 2;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const double x = (static_cast<double>(i) - cx) / a, y = (static_cast<double>(j) - c) / b,
                     z = (static_cast<double>(k) - c) / b;
        m.data[g.linear(i, j, k)] = x * x + y * y + z * z <= 1.0;
      }
  return m;
}

}  // namespace

// §5.1: an elongated object whose innermost layer is a small ball off its middle.  The outer
// object's skeleton runs outside the ball (a warning says so); computed from the layer, it
// stays inside, and the layer still sits at its w.
TEST(Parametrize, SkeletonFromTheInnermostLayer) {
  const Mask outer = ellipsoid(22, 9);
  Mask ball = outer;
  const double cx = 24 + 12, c = 11;  // off the middle, where the outer skeleton is
  for (std::size_t n = 0; n < ball.data.size(); ++n) {
    const Index3 v = ball.geom.unlinear(n);
    const double dx = static_cast<double>(v[0]) - cx, dy = static_cast<double>(v[1]) - c,
                 dz = static_cast<double>(v[2]) - c;
    ball.data[n] = dx * dx + dy * dy + dz * dz <= 25.0;
  }
  const std::vector<LayerOfInterest> layers{{"ball", ball, 0.4}};
  const PipelineResult plain = parametrize_volume(outer, layers);
  EXPECT_GT(plain.skeleton_outside_innermost, 0.3);
  // The skeleton's warning, and the ball's uv covering a corner of the square (seen from a
  // skeleton outside it): both true of this map.
  ASSERT_EQ(plain.warnings.size(), 2u);
  EXPECT_NE(plain.warnings[0].find("--skeleton-from-layer"), std::string::npos);
  EXPECT_NE(plain.warnings[1].find("the uv of layer ball covers"), std::string::npos);
  const PipelineResult inner = parametrize_volume(outer, layers, {.skeleton_from_layer = true});
  EXPECT_EQ(inner.skeleton_source, "ball");
  EXPECT_LE(inner.skeleton_outside_innermost, 0.02);
  EXPECT_TRUE(inner.warnings.empty());
  EXPECT_LT(inner.param.quality.relative_residual, 1e-8);
  EXPECT_DOUBLE_EQ(inner.param.layers[0].w, 0.4);
  EXPECT_THROW(parametrize_volume(outer, {}, {.skeleton_from_layer = true}), InputError);

  // A layer that is a shell, a ball's opened on one side (as a skull open at the foramen
  // magnum): the skeleton runs outside it too, but the warning does not
  // send the user to --skeleton-from-layer, which would compute the skeleton in the shell.
  Mask shell = outer;
  for (std::size_t n = 0; n < shell.data.size(); ++n) {
    const Index3 v = shell.geom.unlinear(n);
    const double dx = static_cast<double>(v[0]) - 24, dy = static_cast<double>(v[1]) - c,
                 dz = static_cast<double>(v[2]) - c;
    const double r2 = dx * dx + dy * dy + dz * dz;
    shell.data[n] = outer.data[n] && r2 >= 30 && r2 <= 42 && dz < 1;
  }
  const PipelineResult open = parametrize_volume(outer, {{"shell", shell, 0.5}});
  EXPECT_GT(open.skeleton_outside_innermost, 0.3);
  // (and its uv covers part of the square: a little less than a half shell; measured 0.57 of it
  // with dz < 3, where the held cut of before session 16 gave less than half)
  // The shell's is a note (nothing to do about it), the coverage a warning.
  ASSERT_EQ(open.warnings.size(), 1u) << open.warnings[0] << " | " << open.warnings.back();
  EXPECT_NE(open.warnings[0].find("the uv of layer shell covers"), std::string::npos);
  ASSERT_EQ(open.notes.size(), 1u);
  EXPECT_NE(open.notes[0].find("the layer is a shell"), std::string::npos) << open.notes[0];
  EXPECT_EQ(open.notes[0].find("--skeleton-from-layer"), std::string::npos);
  EXPECT_TRUE(plain.notes.empty());
}

TEST(Pipeline, QualityFarFromTheScansIsAWarningThatSaysWhatItMeans) {
  // The real runs (the sphere above, the scans' figures in docs/param.md) give none; a map with
  // many flipped voxels or a layer whose uv covers a corner of the square gives one each.
  const PipelineResult good = parametrize_volume(ellipsoid(16, 8), {});
  EXPECT_TRUE(quality_warnings(good.param).empty());
  ParamVolume bad = good.param;
  bad.quality.flipped_fraction = 0.29;
  bad.quality.flipped_near_surfaces = 0.04;
  bad.quality.outer_uv_coverage = 0.9;
  bad.layers.push_back({.name = "iso:750", .w = 0.9, .uv_coverage = 0.3});
  bad.layers.push_back({.name = "iso:900", .w = 0.7, .uv_coverage = 0.8});
  const auto w = quality_warnings(bad);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].rfind("29 % of the voxels' uvw frames are flipped (4 % within 2 voxels", 0), 0u)
      << w[0];
  EXPECT_NE(w[0].find("flipped.nrrd"), std::string::npos) << w[0];
  // It says near which surface (the layers' figures are 0 here).
  EXPECT_NE(w[0].find("the outer surface "), std::string::npos) << w[0];
  EXPECT_NE(w[0].find(", iso:750 0 %, iso:900 0 %"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("layer iso:750 covers 30 %"), std::string::npos) << w[1];
  bad.quality.flipped_fraction = 0.08;  // at the limit: no warning
  EXPECT_EQ(quality_warnings(bad).size(), 1u);
  // What it suggests is what the run has not done.
  bad.quality.flipped_fraction = 0.2;
  const std::string plain = quality_warnings(bad)[0];
  EXPECT_NE(plain.find("try another --skeleton-open"), std::string::npos) << plain;
  EXPECT_NE(plain.find("--skeleton-from-layer"), std::string::npos) << plain;
  const std::string searched =
      quality_warnings(bad, {.searched_open = true, .skeleton_open = 4})[0];
  EXPECT_NE(searched.find("a larger --skeleton-open than the 4 that auto chose"), std::string::npos)
      << searched;
  const std::string shell = quality_warnings(bad, {.inner_is_shell = true})[0];
  EXPECT_EQ(shell.find("--skeleton-from-layer"), std::string::npos) << shell;
  const std::string from = quality_warnings(bad, {.skeleton_from_layer = true})[0];
  EXPECT_NE(from.find("without --skeleton-from-layer"), std::string::npos) << from;
  EXPECT_EQ(from.find("try --skeleton-from-layer"), std::string::npos) << from;
  EXPECT_EQ(from.find(", --skeleton-from-layer"), std::string::npos) << from;
}

TEST(Pipeline, OpeningSearchKeepsTheLeastFoldedWhenNoneMeetsTheLimit) {
  // A limit no map meets: every radius is tried until an opening removes the object (the
  // ellipsoid's half axis is 8), the least folded is used, with a warning, and its result is
  // the same as asking for that radius.
  const Mask m = ellipsoid(16, 8);
  PipelineOptions opt;
  opt.search_open = true;
  opt.fold_limit = -1;
  opt.open_radii = {0, 2, 12, 16};
  const PipelineResult r = parametrize_volume(m, {}, opt);
  ASSERT_EQ(r.opening_tries.size(), 3u);  // 16 is not tried after 12 removed the object
  EXPECT_TRUE(r.opening_tries[0].failure.empty()) << r.opening_tries[0].failure;
  EXPECT_TRUE(r.opening_tries[1].failure.empty()) << r.opening_tries[1].failure;
  EXPECT_EQ(r.opening_tries[2].failure, "skeleton: opening by 12 voxels removes the whole object");
  const int least = r.opening_tries[0].outer_folded <= r.opening_tries[1].outer_folded ? 0 : 2;
  EXPECT_EQ(r.skeleton_open, least);
  EXPECT_NEAR(r.param.quality.outer_folded,
              std::min(r.opening_tries[0].outer_folded, r.opening_tries[1].outer_folded), 0);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("radius " + std::to_string(least) + ", the least folded"),
            std::string::npos)
      << r.warnings[0];
  PipelineOptions fixed;
  fixed.skeleton.open_radius = least;
  const PipelineResult f = parametrize_volume(m, {}, fixed);
  EXPECT_TRUE(f.opening_tries.empty());
  EXPECT_EQ(f.param.u, r.param.u);
  EXPECT_EQ(f.param.w, r.param.w);
  // The ellipsoid's own map meets the default limit at radius 0: one try, no warning.
  PipelineOptions plain;
  plain.search_open = true;
  const PipelineResult p = parametrize_volume(m, {}, plain);
  ASSERT_EQ(p.opening_tries.size(), 1u);
  EXPECT_LE(p.opening_tries[0].outer_folded, plain.fold_limit);
  EXPECT_TRUE(p.warnings.empty());
}

TEST(Pipeline, OpeningSearchDoesNotRetryABadOptionOrACancel) {
  const Mask m = ellipsoid(16, 8);
  PipelineOptions opt;
  opt.search_open = true;
  opt.param.boundary.virtual_layers = -1;
  try {
    parametrize_volume(m, {}, opt);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("virtual_layers"), std::string::npos) << e.what();
  }
  // A cancel from the callback is the caller's, not a radius's failure, even one worded as a
  // failure the search would try past.
  int calls = 0;
  opt.param.boundary.virtual_layers = 1;
  try {
    parametrize_volume(m, {}, opt, [&](std::string_view stage, double) {
      ++calls;
      if (stage == "skeleton-open 0: seam tree")
        throw InputError("seam tree", "cannot connect seam nodes: cancelled");
    });
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "seam tree: cannot connect seam nodes: cancelled");
  }
  EXPECT_GT(calls, 0);
}

// The mixed cubic law (relax.h) in the <u, v> relaxation: still a valid map.  Its IRLS does not
// converge here (measured: the nonlinear residual stays at 0.25-0.37 from 0 to 40 steps, since u
// winds once around the skeleton within a voxel or two and those springs' weights swing by
// 100x between steps), so the report must say so rather than claim convergence.
TEST(Parametrize, CubicSpringsGiveAValidMap) {
  ParamOptions opt;
  opt.relax.law = SpringLaw::cubic;
  const Pipeline r = run(PhantomKind::sphere, 40, opt);
  EXPECT_LE(r.param.quality.flipped_fraction, 0.005);
  EXPECT_EQ(r.param.quality.islands, 0u);
  EXPECT_TRUE(std::isfinite(r.param.quality.relative_residual));
  EXPECT_GT(r.param.quality.relative_residual, 1e-8);
  ParamOptions held;  // the cubic law holds the cut's uv: compare with Hooke holding it too
  held.hold_cut_uv = true;
  const Pipeline h = run(PhantomKind::sphere, 40, held);
  EXPECT_NE(r.param.u, h.param.u);  // the law changed the map
  EXPECT_EQ(r.param.w, h.param.w);  // w is always Hooke
}

// The library's entry point refuses what it cannot parametrize, as the CLI does: a torus (one
// handle), a sphere with a cavity, a mask whose data does not fill its grid.
TEST(Pipeline, RefusesAnOuterObjectThatIsNotGenusZero) {
  const Mask torus =
      classify(Volume{make_phantom(PhantomKind::torus, {.size = 32, .torus_closure = 1}).volume},
               parse_spec("iso:500"));
  ASSERT_EQ(analyze_topology(torus).handles, 1);
  try {
    parametrize_volume(torus, {});
    ADD_FAILURE() << "a torus was parametrized";
  } catch (const InputError& e) {
    EXPECT_EQ(e.subject(), "outer object");
    EXPECT_NE(e.reason().find("genus 1"), std::string::npos) << e.what();
  }
  Mask hollow = ellipsoid(16, 8);
  const std::int64_t c = hollow.dims()[0] / 2;
  hollow(c, hollow.dims()[1] / 2, hollow.dims()[2] / 2) = 0;
  EXPECT_THROW(parametrize_volume(hollow, {}), InputError);
  Mask short_data = ellipsoid(16, 8);
  short_data.data.pop_back();
  EXPECT_THROW(parametrize_volume(short_data, {}), InputError);
  EXPECT_THROW(analyze_topology(short_data), InputError);
  // A caller that has checked may skip the check (the CLI does): then the torus gets past it,
  // and fails later or gives a poor map.
  try {
    parametrize_volume(torus, {}, {.check_genus0 = false});
  } catch (const InputError& e) {
    EXPECT_NE(e.subject(), "outer object") << e.what();
  }
}

// Progress: every stage the header lists, in its order, each ending at 1; the calls never
// overlap with worker threads in relax and the field (a regression test of the property; the
// wrapper that guarantees it, serialized, is tested on its own below); a callback that throws
// cancels, and the exception reaches the caller.
TEST(Pipeline, ProgressNamesEveryStageNeverOverlapsAndCancelsByThrowing) {
  const Mask m = ellipsoid(16, 8);
  std::atomic<int> inside{0};
  bool overlapped = false;
  std::vector<std::string> stages;
  std::map<std::string, double> last;
  PipelineOptions opt;
  opt.param.relax.threads = 4;
  opt.skeleton.threads = 4;
  parametrize_volume(m, {}, opt, [&](std::string_view stage, double f) {
    if (inside.fetch_add(1) != 0) overlapped = true;
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // widen any overlap
    const std::string s(stage);
    if (stages.empty() || stages.back() != s) stages.push_back(s);
    last[s] = f;
    inside.fetch_sub(1);
  });
  EXPECT_FALSE(overlapped);
  const std::vector<std::string> expected = {
      "potential field", "critical points", "pathlines",   "skeleton tree", "seam tree",
      "cut geometry",    "cut lattice",     "boundary uv", "relax",         "quality"};
  EXPECT_EQ(stages, expected);
  for (const auto& [s, f] : last) EXPECT_EQ(f, 1.0) << s;

  struct Cancelled {};
  for (const std::string at : {"pathlines", "relax"}) {
    bool reached = false;
    EXPECT_THROW(parametrize_volume(m, {}, opt,
                                    [&](std::string_view stage, double f) {
                                      if (stage == at && f > 0) {
                                        reached = true;
                                        throw Cancelled{};
                                      }
                                    }),
                 Cancelled)
        << at;
    EXPECT_TRUE(reached) << at;
  }
}

// strata::serialized: four threads calling one callback at once never enter it together, and
// every call arrives.
TEST(Progress, SerializedCallsNeverOverlap) {
  std::atomic<int> inside{0};
  std::atomic<bool> overlapped{false};
  int calls = 0;  // not atomic: only safe if the calls are serialized (ASan/TSan would see it)
  const ProgressFn f = serialized([&](std::string_view, double) {
    if (inside.fetch_add(1) != 0) overlapped = true;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
    ++calls;
    inside.fetch_sub(1);
  });
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      for (int i = 0; i < 100; ++i) f("relax", 0.5);
    });
  for (auto& t : threads) t.join();
  EXPECT_FALSE(overlapped);
  EXPECT_EQ(calls, 400);
  EXPECT_FALSE(serialized({}));  // empty stays empty
}
