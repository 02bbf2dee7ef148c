#include <gtest/gtest.h>

#include <cmath>

#include "strata/util/error.h"
#include "strata/volume/grid.h"

using namespace strata;

TEST(Grid, IndexWorldRoundTripWithRotatedDirections) {
  Geometry g;
  g.dims = {10, 20, 30};
  g.spacing = {0.5, 2.0, 1.5};
  g.origin = {-3, 4, 7};
  const double c = std::cos(0.3), s = std::sin(0.3);
  g.direction = {c, -s, 0, s, c, 0, 0, 0, 1};
  const Vec3 ijk{1.25, 7.5, 3.0};
  const Vec3 w = g.index_to_world(ijk);
  const Vec3 back = g.world_to_index(w);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(back[a], ijk[a], 1e-12);
  // Axis 1 of length 7.5 voxels * 2 mm runs along (-s, c, 0).
  EXPECT_NEAR(w[0], -3 + c * 0.5 * 1.25 - s * 2.0 * 7.5, 1e-12);
  EXPECT_NEAR(w[2], 7 + 1.5 * 3.0, 1e-12);
}

TEST(Grid, LinearIndexIsXFastest) {
  Geometry g;
  g.dims = {4, 5, 6};
  Grid<int> grid(g, 0);
  grid(3, 2, 1) = 42;
  EXPECT_EQ(grid.data[3 + 4 * (2 + 5 * 1)], 42);
  EXPECT_EQ(g.unlinear(g.linear(3, 2, 1)), (Index3{3, 2, 1}));
  EXPECT_EQ(grid.at_or(-1, 0, 0, 7), 7);
}

TEST(Grid, VoxelCountRejectsOverflowAndNonPositive) {
  EXPECT_EQ(checked_voxel_count({2, 3, 4}), 24u);
  EXPECT_THROW(checked_voxel_count({1LL << 31, 1LL << 31, 1LL << 31}), InputError);
  EXPECT_THROW(checked_voxel_count({1LL << 30, 1LL << 30, 4}, 8), InputError);
  EXPECT_THROW(checked_voxel_count({0, 3, 4}), InputError);
  EXPECT_THROW(checked_voxel_count({-2, 3, 4}), InputError);
}

TEST(Grid, VolumeVariantReportsTypeAndValues) {
  Geometry g;
  g.dims = {2, 2, 2};
  Volume v = make_volume(VoxelType::i16, g);
  std::get<Grid<std::int16_t>>(v.grid).data[5] = -1024;
  EXPECT_EQ(v.type(), VoxelType::i16);
  EXPECT_EQ(v.size(), 8u);
  EXPECT_EQ(v.value(5), -1024.0);
  EXPECT_EQ(bytes_of(VoxelType::f64), 8u);
  EXPECT_EQ(to_string(VoxelType::u16), "uint16");
}
