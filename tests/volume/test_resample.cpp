// Grids over the same box (resample.h): the coarse grid of `strata parametrize --downsample`
// keeps the scan's box to the voxel corner, and the mask's majority vote keeps the object's
// volume and shape and its topology where the object is thicker than the coarse voxels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "strata/util/error.h"
#include "strata/volume/resample.h"
#include "strata/volume/topology.h"
#include "volume/shapes.h"

using namespace strata;
using namespace strata::test;

namespace {

/// An oblique, anisotropic grid: rotated 30 degrees about z, then 20 about x.
Geometry oblique(const Index3& dims) {
  Geometry g;
  g.dims = dims;
  g.spacing = {0.5, 0.7, 1.25};
  g.origin = {-40, 12.5, 100};
  const double a = std::numbers::pi / 6, b = std::numbers::pi / 9;
  const Mat3 rz{std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1};
  const Mat3 rx{1, 0, 0, 0, std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b)};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += rx[3 * r + k] * rz[3 * k + c];
      g.direction[3 * r + c] = s;
    }
  return g;
}

double distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

TEST(Resample, CoarseGridKeepsTheBoxCorners) {
  const Geometry g = oblique({101, 64, 37});
  const Geometry c = coarsened(g, 3);
  EXPECT_EQ(c.dims, (Index3{34, 21, 12}));  // round(101 / 3), round(64 / 3), round(37 / 3)
  // Every corner of the box, in the coarse grid's and the fine grid's index coordinates.
  for (int k = 0; k < 8; ++k) {
    Vec3 fi, ci;
    for (int a = 0; a < 3; ++a) {
      fi[a] = (k >> a & 1) ? double(g.dims[a]) - 0.5 : -0.5;
      ci[a] = (k >> a & 1) ? double(c.dims[a]) - 0.5 : -0.5;
    }
    EXPECT_LT(distance(g.index_to_world(fi), c.index_to_world(ci)), 1e-9) << "corner " << k;
  }
  // The centre of the box is the centre of both.
  const Vec3 mid_f = g.index_to_world({50, 31.5, 18}), mid_c = c.index_to_world({16.5, 10, 5.5});
  EXPECT_LT(distance(mid_f, mid_c), 1e-9);
  EXPECT_TRUE(same_box(g, c));
  EXPECT_TRUE(same_box(c, g));
  EXPECT_TRUE(coarsened(g, 1).same_grid(g, 1e-12));
  EXPECT_THROW(coarsened(g, 0), InputError);
}

TEST(Resample, SameBoxTellsOtherBoxesApart) {
  const Geometry g = oblique({40, 40, 40});
  Geometry shifted = coarsened(g, 2);
  shifted.origin[0] += 0.1 * shifted.spacing[0];
  EXPECT_FALSE(same_box(g, shifted));
  Geometry wider = coarsened(g, 2);
  wider.spacing[1] *= 1.01;
  EXPECT_FALSE(same_box(g, wider));
  Geometry turned = coarsened(g, 2);
  turned.direction = identity3();
  EXPECT_FALSE(same_box(g, turned));
  // The bench's old resampling kept voxel 0's centre, which moves the box by half a voxel.
  Geometry kept_origin = coarsened(g, 2);
  kept_origin.origin = g.origin;
  EXPECT_FALSE(same_box(g, kept_origin));
}

TEST(Resample, MajorityVoteKeepsABallsVolumeAndShape) {
  // A ball of radius 24.3 voxels on 64^3, halved: the coarse mask is the ball of radius 12.15
  // coarse voxels up to the voxels its surface cuts.
  const std::int64_t n = 64;
  const double r = 24.3;
  const Mask fine = sphere(n, r);
  const Mask coarse = downsample_mask(fine, coarsened(fine.geom, 2));
  ASSERT_EQ(coarse.dims(), (Index3{32, 32, 32}));
  const double exact = 4.0 / 3.0 * std::numbers::pi * std::pow(r / 2, 3);
  EXPECT_NEAR(double(count(coarse)), exact, 0.03 * exact);
  // Voxel by voxel: only voxels within a coarse voxel of the surface may differ from the
  // analytic ball sampled on the coarse grid (centres of coarse voxels at fine (2i + 0.5)).
  std::size_t wrong = 0, near_surface_wrong = 0;
  for (std::int64_t k = 0; k < 32; ++k)
    for (std::int64_t j = 0; j < 32; ++j)
      for (std::int64_t i = 0; i < 32; ++i) {
        const double c = (double(n) - 1) / 2;
        const double x = 2.0 * double(i) + 0.5 - c, y = 2.0 * double(j) + 0.5 - c,
                     z = 2.0 * double(k) + 0.5 - c;
        const bool inside = in_ball(x, y, z, r);
        if ((coarse(i, j, k) != 0) == inside) continue;
        ++wrong;
        near_surface_wrong += std::abs(std::sqrt(x * x + y * y + z * z) - r) <= 2.0 ? 1 : 0;
      }
  EXPECT_EQ(wrong, near_surface_wrong) << "a voxel away from the surface changed";
  EXPECT_LT(wrong, 200u);
  EXPECT_TRUE(analyze_topology(coarse).genus0());
}

TEST(Resample, UnevenFactorAndIdentity) {
  // 65 voxels per side by 2 gives 33 (rounded half away): fine voxels are shared out by where
  // their centres fall, every coarse voxel gets some, and a full mask stays full.
  Mask full(cube_geom(65), 1);
  const Mask c = downsample_mask(full, coarsened(full.geom, 2));
  ASSERT_EQ(c.dims(), (Index3{33, 33, 33}));
  EXPECT_EQ(count(c), c.size());
  const Mask ball = sphere(40, 15);
  EXPECT_EQ(downsample_mask(ball, ball.geom).data, ball.data);
  // A grid over another box, or finer than the mask, is refused.
  Geometry other = coarsened(ball.geom, 2);
  other.origin[2] += 3;
  EXPECT_THROW(downsample_mask(ball, other), InputError);
  EXPECT_THROW(downsample_mask(ball, regridded(ball.geom, {41, 40, 40})), InputError);
}

TEST(Resample, TorusKeepsItsHandleWhenThickEnough) {
  // Downsampling must not change the topology of an object thicker than the coarse voxels:
  // a torus with a tube of radius 8 voxels, halved, still has one handle.
  const Mask t = torus(64, 18, 8);
  const Topology fine = analyze_topology(t);
  ASSERT_EQ(fine.handles, 1);
  const Topology coarse = analyze_topology(downsample_mask(t, coarsened(t.geom, 2)));
  EXPECT_EQ(coarse.components, 1);
  EXPECT_EQ(coarse.handles, 1);
}

TEST(Resample, TrilinearKeepsLinearFieldsAndAveragesPairs) {
  // A linear field is reproduced exactly at the coarse voxel centres (they lie inside the fine
  // grid's centres, so nothing is clamped); by 2, each coarse voxel is its 8 voxels' mean.
  Grid<float> v(oblique({20, 14, 9}), 0.0f);
  for (std::int64_t k = 0; k < 9; ++k)
    for (std::int64_t j = 0; j < 14; ++j)
      for (std::int64_t i = 0; i < 20; ++i) v(i, j, k) = float(3 * i - 2 * j + 5 * k + 7);
  for (const int factor : {2, 3}) {
    const Geometry to = coarsened(v.geom, factor);
    const Grid<float> r = resample_trilinear(v, to);
    for (std::int64_t k = 0; k < to.dims[2]; ++k)
      for (std::int64_t j = 0; j < to.dims[1]; ++j)
        for (std::int64_t i = 0; i < to.dims[0]; ++i) {
          // The coarse centre in fine index coordinates, through the world.
          const Vec3 x =
              v.geom.world_to_index(to.index_to_world({double(i), double(j), double(k)}));
          ASSERT_NEAR(r(i, j, k), 3 * x[0] - 2 * x[1] + 5 * x[2] + 7, 1e-3) << factor;
        }
  }
  Grid<float> noise(cube_geom(8), 0.0f);
  for (std::size_t n = 0; n < noise.size(); ++n) noise.data[n] = float((n * 7919) % 101);
  const Grid<float> half = resample_trilinear(noise, coarsened(noise.geom, 2));
  double mean = 0;
  for (int c = 0; c < 8; ++c) mean += noise(2 + (c & 1), 4 + (c >> 1 & 1), 6 + (c >> 2 & 1));
  EXPECT_NEAR(half(1, 2, 3), mean / 8, 1e-4);
  Geometry other = coarsened(noise.geom, 2);
  other.origin[1] -= 1;
  EXPECT_THROW(resample_trilinear(noise, other), InputError);
}

namespace {

/// The mask of a world-space ball on grid g: inside where the voxel centre is.
Mask world_ball(const Geometry& g, const Vec3& c, double r) {
  Mask m(g, 0);
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i)
        m(i, j, k) = distance(g.index_to_world({double(i), double(j), double(k)}), c) <= r;
  return m;
}

}  // namespace

TEST(Resample, AMaskOnItsOwnGridMeetsTheScanByPosition) {
  // A segmentation saved cropped to its extent, or with another origin, lies on its own grid;
  // moved onto the scan's grid by world position it is the same object there.
  const Geometry scan = oblique({60, 50, 40});
  const Vec3 c = scan.index_to_world({31.3, 22.8, 19.6});
  const Mask truth = world_ball(scan, c, 9.0);

  // Same grid: the mask itself.
  EXPECT_EQ(resample_mask_nearest(truth, scan).data, truth.data);

  // Cropped to voxels [12, 52) x [9, 37) x [11, 29) of the scan, around the ball: exact.
  Geometry crop = scan;
  crop.dims = {40, 28, 18};
  crop.origin = scan.index_to_world({12, 9, 11});
  const Mask cropped = world_ball(crop, c, 9.0);
  const Mask back = resample_mask_nearest(cropped, scan);
  EXPECT_EQ(back.data, truth.data);
  EXPECT_TRUE(back.geom.same_grid(scan));
  // Taking the crop's voxels as the scan's (what happened before) would be another object.
  Mask shifted(scan, 0);
  for (std::int64_t k = 0; k < 18; ++k)
    for (std::int64_t j = 0; j < 28; ++j)
      for (std::int64_t i = 0; i < 40; ++i) shifted(i, j, k) = cropped(i, j, k);
  EXPECT_NE(shifted.data, truth.data);

  // A grid 0.3 voxel off along each axis: every scan voxel's nearest is the one of the same
  // index; 0.7 off, the one before it (a rounding half a voxel off would swap the two).
  for (const double off : {0.3, 0.7}) {
    Geometry g = scan;
    g.origin = scan.index_to_world({off, off, off});
    Mask data_on_g = truth;
    data_on_g.geom = g;
    const Mask r = resample_mask_nearest(data_on_g, scan);
    const std::int64_t d = off < 0.5 ? 0 : 1;
    std::size_t wrong = 0;
    for (std::int64_t k = 0; k < 40; ++k)
      for (std::int64_t j = 0; j < 50; ++j)
        for (std::int64_t i = 0; i < 60; ++i) {
          const bool want = i >= d && j >= d && k >= d && truth(i - d, j - d, k - d);
          wrong += (r(i, j, k) != 0) != want ? 1 : 0;
        }
    EXPECT_EQ(wrong, 0u) << "offset " << off;
  }

  // Twice as fine, with the first axis flipped (another direction): the ball again, except where
  // the surface passes between a scan voxel's centre and the nearest fine one (a quarter of a
  // scan voxel away along each axis).
  Geometry fine = scan;
  fine.dims = {120, 100, 80};
  for (int a = 0; a < 3; ++a) fine.spacing[a] = scan.spacing[a] / 2;
  for (int r = 0; r < 3; ++r) fine.direction[3 * r] = -scan.direction[3 * r];
  // Its index 0 on the scan's last voxel corner along the flipped axis.
  fine.origin = scan.index_to_world({59.75, -0.25, -0.25});
  const Mask moved = resample_mask_nearest(world_ball(fine, c, 9.0), scan);
  std::size_t differ = 0, off_surface = 0, inside = 0;
  // Half a fine voxel's diagonal: 0.38 (a mapping one fine voxel off would leave it).
  const double reach = 0.5 * std::sqrt(0.25 * 0.25 + 0.35 * 0.35 + 0.625 * 0.625) + 1e-9;
  for (std::int64_t k = 0; k < 40; ++k)
    for (std::int64_t j = 0; j < 50; ++j)
      for (std::int64_t i = 0; i < 60; ++i) {
        inside += truth(i, j, k);
        if (moved(i, j, k) == truth(i, j, k)) continue;
        ++differ;
        const double d = distance(scan.index_to_world({double(i), double(j), double(k)}), c);
        if (std::abs(d - 9.0) > reach) ++off_surface;
      }
  EXPECT_EQ(off_surface, 0u);
  EXPECT_LT(double(differ), 0.1 * double(inside)) << differ << " of " << inside;
  EXPECT_GT(inside, 1000u);

  // A mask elsewhere in space leaves nothing.
  Geometry far = crop;
  far.origin = scan.index_to_world({500, 0, 0});
  const Mask none =
      resample_mask_nearest(world_ball(far, far.index_to_world({12, 15, 12}), 5), scan);
  EXPECT_EQ(std::count(none.data.begin(), none.data.end(), 1), 0);
}
