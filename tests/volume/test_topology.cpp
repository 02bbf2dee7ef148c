// Topology check: the parametrization needs a genus-0 object (one component, no cavity, no
// handle), so these shapes pin down b0, b2, b1 and the Euler characteristic.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <tuple>

#include "strata/util/error.h"
#include "strata/volume/topology.h"
#include "volume/shapes.h"

using namespace strata;
using namespace strata::test;

namespace {

Mask block_with_two_holes() {
  return shape(32, [](double x, double y, double z) {
    const bool box = std::abs(x) <= 11 && std::abs(y) <= 6 && std::abs(z) <= 4;
    const bool hole1 = (x - 5) * (x - 5) + y * y <= 6.25;
    const bool hole2 = (x + 5) * (x + 5) + y * y <= 6.25;
    return box && !hole1 && !hole2;
  });
}

// V - E + F - C by listing every cell of the doubled lattice (cell (a, b, c), coordinates in
// [0, 2n]; odd coordinate = the cell spans that axis) and asking the voxels around it.
long long brute_euler(const Mask& m) {
  const auto [nx, ny, nz] = m.dims();
  long long chi = 0;
  for (std::int64_t c = 0; c <= 2 * nz; ++c)
    for (std::int64_t b = 0; b <= 2 * ny; ++b)
      for (std::int64_t a = 0; a <= 2 * nx; ++a) {
        bool present = false;
        // Voxel i's cube spans doubled coordinates [2i, 2i + 2].
        for (std::int64_t k = (c - 1) / 2 - 1; k <= c / 2; ++k)
          for (std::int64_t j = (b - 1) / 2 - 1; j <= b / 2; ++j)
            for (std::int64_t i = (a - 1) / 2 - 1; i <= a / 2; ++i)
              if (2 * i <= a && a <= 2 * i + 2 && 2 * j <= b && b <= 2 * j + 2 && 2 * k <= c &&
                  c <= 2 * k + 2 && m.at_or(i, j, k, 0))
                present = true;
        if (!present) continue;
        const int dim = static_cast<int>(a % 2 + b % 2 + c % 2);
        chi += (dim % 2 == 0) ? 1 : -1;
      }
  return chi;
}

}  // namespace

TEST(Topology, SolidSphereIsGenus0) {
  const Topology t = analyze_topology(sphere(32, 10));
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.cavities, 0);
  EXPECT_EQ(t.handles, 0);
  EXPECT_EQ(t.euler, 1);
  ASSERT_EQ(t.component_sizes.size(), 1u);
  EXPECT_EQ(t.component_sizes[0], count(sphere(32, 10)));
  EXPECT_TRUE(t.genus0());
}

TEST(Topology, TorusHasOneHandle) {
  const Topology t = analyze_topology(torus(32, 10, 4));
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.cavities, 0);
  EXPECT_EQ(t.handles, 1);
  EXPECT_EQ(t.euler, 0);
  EXPECT_FALSE(t.genus0());
}

TEST(Topology, TwoSpheresAreTwoComponents) {
  const Mask m = shape(32, [](double x, double y, double z) {
    return in_ball(x - 8, y, z, 5) || in_ball(x + 8, y, z, 4);
  });
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.components, 2);
  EXPECT_EQ(t.handles, 0);
  EXPECT_EQ(t.euler, 2);
  ASSERT_EQ(t.component_sizes.size(), 2u);
  // Scan order (x fastest, z slowest): the radius-5 ball reaches the lowest z, so it is first.
  EXPECT_GT(t.component_sizes[0], t.component_sizes[1]);
}

TEST(Topology, HollowSphereHasOneCavity) {
  const Mask m = shape(32, [](double x, double y, double z) {
    return in_ball(x, y, z, 10) && !in_ball(x, y, z, 6);
  });
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.cavities, 1);
  EXPECT_EQ(t.handles, 0);
  EXPECT_EQ(t.euler, 2);
}

TEST(Topology, BlockWithTwoThroughHolesHasTwoHandles) {
  const Topology t = analyze_topology(block_with_two_holes());
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.cavities, 0);
  EXPECT_EQ(t.handles, 2);
  EXPECT_EQ(t.euler, -1);
}

TEST(Topology, SingleVoxel) {
  Mask m(cube_geom(3), 0);
  m(1, 1, 1) = 1;
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.euler, 1);
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.handles, 0);
}

TEST(Topology, VoxelsTouchingAtACornerAreOneComponent) {
  Mask m(cube_geom(3), 0);
  m(0, 0, 0) = 1;
  m(1, 1, 1) = 1;
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.components, 1);  // 26-connectivity: closed cubes share a vertex
  EXPECT_EQ(t.euler, 1);       // V 15 - E 24 + F 12 - C 2
  EXPECT_EQ(t.handles, 0);
}

TEST(Topology, DiagonalRingOfFourVoxelsHasOneHandle) {
  // Four voxels around an empty centre, touching only along edges: the closed squares form a
  // loop, and the centre is background 6-connected to the outside (consistent 26/6 pair).
  Geometry g;
  g.dims = {3, 3, 1};
  Mask m(g, 0);
  m(1, 0, 0) = m(0, 1, 0) = m(2, 1, 0) = m(1, 2, 0) = 1;
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.cavities, 0);
  EXPECT_EQ(t.handles, 1);
  EXPECT_EQ(t.euler, 0);
}

TEST(Topology, EmptyMask) {
  const Topology t = analyze_topology(Mask(cube_geom(4), 0));
  EXPECT_EQ(t.components, 0);
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.handles, 0);
}

TEST(Topology, EulerMatchesCellListingOnRandomMasks) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    Geometry g;
    g.dims = {5 + trial % 3, 4 + trial % 4, 3 + trial % 5};
    Mask m(g, 0);
    std::bernoulli_distribution bit(0.2 + 0.03 * trial);
    for (auto& v : m.data) v = bit(rng);
    EXPECT_EQ(euler_characteristic(m), brute_euler(m)) << "trial " << trial;
  }
}

TEST(Topology, RequireGenus0ExplainsTheProblem) {
  EXPECT_NO_THROW(require_genus0(analyze_topology(sphere(32, 10)), "outer mask"));
  try {
    require_genus0(analyze_topology(torus(32, 10, 4)), "outer mask");
    FAIL() << "torus accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("outer mask: "), std::string::npos) << what;
    EXPECT_NE(what.find("genus 1"), std::string::npos) << what;
    EXPECT_NE(what.find("--close 2"), std::string::npos) << what;
  }
  // After a --close that did not remove the handle, the hint asks for one twice as large.
  try {
    require_genus0(analyze_topology(torus(32, 10, 4)), "outer mask", 6);
    FAIL() << "torus accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.reason().find("--close 12 (twice 6)"), std::string::npos) << e.reason();
  }
  auto reason = [](const Mask& m) {
    try {
      require_genus0(analyze_topology(m), "x");
    } catch (const InputError& e) {
      return e.reason();
    }
    return std::string("accepted");
  };
  const Mask two = shape(32, [](double x, double y, double z) {
    return in_ball(x - 8, y, z, 5) || in_ball(x + 8, y, z, 4);
  });
  EXPECT_NE(reason(two).find("2 components"), std::string::npos) << reason(two);
  EXPECT_NE(reason(two).find("--largest"), std::string::npos) << reason(two);
  const Mask shell = shape(32, [](double x, double y, double z) {
    return in_ball(x, y, z, 10) && !in_ball(x, y, z, 6);
  });
  EXPECT_NE(reason(shell).find("1 cavity"), std::string::npos) << reason(shell);
  EXPECT_NE(reason(shell).find("--fill-cavities"), std::string::npos) << reason(shell);
  EXPECT_NE(reason(block_with_two_holes()).find("genus 2"), std::string::npos);
  EXPECT_NE(reason(Mask(cube_geom(4), 0)).find("empty"), std::string::npos);
}
