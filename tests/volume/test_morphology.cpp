// Morphology and distance transforms: mask cleaning before the genus-0 check, and the distance
// field later stages (skeleton, boundary-aware distances) reuse.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "strata/volume/morphology.h"
#include "strata/volume/topology.h"
#include "volume/shapes.h"

using namespace strata;
using namespace strata::test;

namespace {

Mask random_mask(const Index3& dims, double p, unsigned seed) {
  Geometry g;
  g.dims = dims;
  Mask m(g, 0);
  std::mt19937 rng(seed);
  std::bernoulli_distribution bit(p);
  for (auto& v : m.data) v = bit(rng);
  return m;
}

// Minimum squared distance from (i, j, k) to a voxel where pred holds (brute force).
template <class Pred>
double brute_sq(const Mask& m, std::int64_t i, std::int64_t j, std::int64_t k, Pred pred) {
  double best = std::numeric_limits<double>::infinity();
  const auto [nx, ny, nz] = m.dims();
  for (std::int64_t c = 0; c < nz; ++c)
    for (std::int64_t b = 0; b < ny; ++b)
      for (std::int64_t a = 0; a < nx; ++a)
        if (pred(m(a, b, c)))
          best = std::min(best, double((a - i) * (a - i) + (b - j) * (b - j) + (c - k) * (c - k)));
  return best;
}

std::size_t ball_points(int r) {
  std::size_t n = 0;
  for (int c = -r; c <= r; ++c)
    for (int b = -r; b <= r; ++b)
      for (int a = -r; a <= r; ++a) n += a * a + b * b + c * c <= r * r;
  return n;
}

Mask box(std::int64_t n, Index3 lo, Index3 hi) {
  Mask m(cube_geom(n), 0);
  for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
    for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
      for (std::int64_t i = lo[0]; i <= hi[0]; ++i) m(i, j, k) = 1;
  return m;
}

Mask unite(Mask a, const Mask& b) {
  for (std::size_t n = 0; n < a.size(); ++n) a.data[n] = a.data[n] || b.data[n];
  return a;
}

}  // namespace

TEST(Morphology, SquaredEdtEqualsBruteForce) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const Mask m = random_mask({9, 7, 8}, 0.03 * seed, seed);
    const Grid<float> sq = squared_distance_to_mask(m);
    const Grid<float> d = distance_to_mask(m);
    for (std::int64_t k = 0; k < 8; ++k)
      for (std::int64_t j = 0; j < 7; ++j)
        for (std::int64_t i = 0; i < 9; ++i) {
          const double want = brute_sq(m, i, j, k, [](std::uint8_t v) { return v != 0; });
          ASSERT_EQ(double(sq(i, j, k)), want) << i << "," << j << "," << k << " seed " << seed;
          ASSERT_EQ(d(i, j, k), std::sqrt(float(want)));
        }
  }
}

TEST(Morphology, DistanceToEmptyMaskIsInfinite) {
  const Grid<float> d = distance_to_mask(Mask(cube_geom(3), 0));
  for (float x : d.data) EXPECT_TRUE(std::isinf(x));
}

TEST(Morphology, SignedDistanceCountsTheOutsideAsBackground) {
  const Mask m = random_mask({6, 7, 5}, 0.6, 11);
  const Grid<float> s = signed_distance(m);
  const auto [nx, ny, nz] = m.dims();
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        if (!m(i, j, k)) {
          EXPECT_EQ(s(i, j, k), std::sqrt(float(brute_sq(m, i, j, k, [](auto v) { return v; }))));
          continue;
        }
        const std::int64_t edge = 1 + std::min({i, j, k, nx - 1 - i, ny - 1 - j, nz - 1 - k});
        const double want =
            std::min(double(edge * edge), brute_sq(m, i, j, k, [](auto v) { return v == 0; }));
        EXPECT_EQ(s(i, j, k), -std::sqrt(float(want))) << i << "," << j << "," << k;
      }
}

TEST(Morphology, DilatedVoxelIsTheDigitalBall) {
  Mask m(cube_geom(21), 0);
  m(10, 10, 10) = 1;
  EXPECT_EQ(count(dilate(m, 2)), 33u);
  EXPECT_EQ(count(dilate(m, 1)), 7u);
  EXPECT_EQ(count(dilate(m, 7)), ball_points(7));
  EXPECT_EQ(count(dilate(m, 0)), 1u);
}

TEST(Morphology, ErodeEqualsBruteForceAndErodesAtTheBorder) {
  const Mask m = random_mask({8, 8, 8}, 0.85, 5);
  for (int r : {1, 2}) {
    const Mask e = erode(m, r);
    for (std::int64_t k = 0; k < 8; ++k)
      for (std::int64_t j = 0; j < 8; ++j)
        for (std::int64_t i = 0; i < 8; ++i) {
          bool keep = true;
          for (int c = -r; c <= r; ++c)
            for (int b = -r; b <= r; ++b)
              for (int a = -r; a <= r; ++a)
                if (a * a + b * b + c * c <= r * r && !m.at_or(i + a, j + b, k + c, 0))
                  keep = false;
          ASSERT_EQ(e(i, j, k) != 0, keep) << i << "," << j << "," << k << " r " << r;
        }
  }
  const Mask full(cube_geom(5), 1);
  EXPECT_EQ(count(erode(full, 1)), 27u);  // the border layer goes: outside is background
}

TEST(Morphology, CloseFillsAGapBetweenBlocks) {
  // Two 9x9x9 blocks two voxels apart along x (gap x = 13, 14).
  const Mask m = unite(box(32, {4, 8, 8}, {12, 16, 16}), box(32, {15, 8, 8}, {23, 16, 16}));
  EXPECT_EQ(analyze_topology(m).components, 2);
  const Mask c = close(m, 2);
  // The gap's interior is filled; its rim (y or z on the block faces) stays notched, since the
  // digital ball cannot reach into a corner that deep.  Nothing grows outside the blocks' hull.
  const Mask interior = box(32, {13, 9, 9}, {14, 15, 15});
  const Mask hull = box(32, {4, 8, 8}, {23, 16, 16});
  for (std::size_t n = 0; n < m.size(); ++n) {
    ASSERT_TRUE(!interior.data[n] || c.data[n]) << n;
    ASSERT_TRUE(!m.data[n] || c.data[n]) << n;
    ASSERT_TRUE(!c.data[n] || hull.data[n]) << n;
  }
  EXPECT_EQ(analyze_topology(c).components, 1);
  // A gap wider than the ball's diameter stays open.
  const Mask far = unite(box(32, {2, 8, 8}, {10, 16, 16}), box(32, {16, 8, 8}, {24, 16, 16}));
  EXPECT_EQ(close(far, 2).data, far.data);
}

TEST(Morphology, CloseNeverRemovesVoxelsAtTheBorder) {
  const Mask full(cube_geom(6), 1);
  EXPECT_EQ(close(full, 2).data, full.data);
  const Mask m = random_mask({7, 6, 5}, 0.5, 3);
  const Mask c = close(m, 2);
  for (std::size_t n = 0; n < m.size(); ++n) ASSERT_TRUE(!m.data[n] || c.data[n]) << n;
}

TEST(Morphology, OpenRemovesAThinSpur) {
  Mask m = box(32, {6, 6, 6}, {18, 18, 18});
  for (std::int64_t i = 19; i <= 27; ++i) m(i, 12, 12) = 1;  // 1-voxel spur
  const Mask o = open(m, 2);
  // The spur's first voxel can stay (a ball inside the block reaches it); the rest goes.
  for (std::int64_t i = 20; i <= 27; ++i) EXPECT_FALSE(o(i, 12, 12)) << i;
  EXPECT_TRUE(o(12, 12, 12));
  EXPECT_TRUE(o(18, 12, 12));  // face centre of the block survives
  for (std::size_t n = 0; n < m.size(); ++n)
    ASSERT_TRUE(!o.data[n] || m.data[n]);  // anti-extensive
}

TEST(Morphology, FillCavitiesFillsAShell) {
  const Mask shell = shape(32, [](double x, double y, double z) {
    return in_ball(x, y, z, 10) && !in_ball(x, y, z, 6);
  });
  EXPECT_EQ(fill_cavities(shell).data, sphere(32, 10).data);
  const Mask t = torus(32, 10, 4);
  EXPECT_EQ(fill_cavities(t).data, t.data);  // the hole reaches the outside
}

TEST(Morphology, LargestComponentKeepsTheBiggerSphere) {
  const Mask big = shape(32, [](double x, double y, double z) { return in_ball(x + 8, y, z, 6); });
  const Mask small =
      shape(32, [](double x, double y, double z) { return in_ball(x - 9, y, z, 4); });
  EXPECT_EQ(largest_component(unite(big, small)).data, big.data);
  EXPECT_EQ(count(largest_component(Mask(cube_geom(4), 0))), 0u);
}

TEST(Morphology, ClosingACShapeCreatesAHandle) {
  // A torus cut by a 2-voxel slot is genus 0 ("C"); closing bridges the slot into an "O".
  const Mask c_shape = shape(32, [](double x, double y, double z) {
    return in_torus(x, y, z, 10, 4) && !(std::abs(x) < 1 && y > 0);
  });
  const Topology before = analyze_topology(c_shape);
  EXPECT_TRUE(before.genus0()) << before.handles;
  const Topology after = analyze_topology(close(c_shape, 2));
  EXPECT_EQ(after.components, 1);
  EXPECT_EQ(after.handles, 1);
}

TEST(Morphology, ClosingATinyHoleMakesATorusGenus0) {
  // Ring radius 5, tube radius 4: the hole is a 2x2-voxel channel along z.
  const Mask t = torus(32, 5, 4);
  EXPECT_EQ(analyze_topology(t).handles, 1);
  const Topology closed = analyze_topology(close(t, 2));
  EXPECT_TRUE(closed.genus0()) << closed.components << " " << closed.cavities << " "
                               << closed.handles;
}

TEST(Morphology, LabelsAreDeterministicAndInScanOrder) {
  const Mask m = random_mask({20, 18, 16}, 0.25, 9);
  const Labeling a = label_components(m, 6), b = label_components(m, 6);
  EXPECT_EQ(a.labels.data, b.labels.data);
  EXPECT_EQ(a.sizes, b.sizes);
  ASSERT_GT(a.count(), 10);
  std::int32_t next = 1;  // first occurrences appear as 1, 2, 3, ...
  std::size_t total = 0;
  for (std::size_t n = 0; n < m.size(); ++n) {
    EXPECT_EQ(a.labels.data[n] != 0, m.data[n] != 0);
    if (a.labels.data[n] == next) ++next;
    ASSERT_LT(a.labels.data[n], next) << n;
  }
  for (auto s : a.sizes) total += s;
  EXPECT_EQ(total, count(m));
  EXPECT_LE(label_components(m, 26).count(), label_components(m, 18).count());
  EXPECT_LE(label_components(m, 18).count(), a.count());
}

TEST(Morphology, ConnectivityOfCornerNeighbours) {
  Mask m(cube_geom(3), 0);
  m(0, 0, 0) = m(1, 1, 1) = 1;
  EXPECT_EQ(label_components(m, 6).count(), 2);
  EXPECT_EQ(label_components(m, 18).count(), 2);
  EXPECT_EQ(label_components(m, 26).count(), 1);
  EXPECT_THROW(label_components(m, 8), std::invalid_argument);
}
