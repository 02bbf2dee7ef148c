// Step 2 end to end: skeleton tree -> seam tree -> cut geometry -> cut lattice, on phantoms with
// known answers and on the real scans.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "strata/cut/volumetric_cut.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "strata/volume/phantom.h"
#include "support/support.h"

using namespace strata;
using strata::test::phantom_mask;

namespace {

/// The invariants every cut must satisfy.
void expect_valid_cut(const Mask& m, const SkeletonTree& skel, const Cut& c) {
  const Mask surface = outer_surface(m);
  std::string why;
  EXPECT_TRUE(seam_is_isomorphic(c.seam, skel, m, &why)) << why;
  // Every seam voxel on the outer surface; no seam voxel used by two paths (shared end nodes
  // excepted).
  std::set<Index3> nodes(c.seam.nodes.begin(), c.seam.nodes.end());
  std::set<Index3> used;
  for (const auto& p : c.seam.paths)
    for (const auto& v : p.voxels) {
      EXPECT_TRUE(surface.at_or(v[0], v[1], v[2], 0)) << "seam voxel off the outer surface";
      if (!nodes.count(v)) {
        EXPECT_TRUE(used.insert(v).second) << "seam voxel used twice";
      }
    }
  // Every cut-triangle vertex lies on the skeleton tree or on the seam tree.
  std::set<Index3> skel_voxels, seam_voxels;
  for (const auto& v : skel.all_voxels()) skel_voxels.insert(v);
  for (const auto& n : skel.nodes) skel_voxels.insert(n.voxel);
  for (const auto& p : c.seam.paths) seam_voxels.insert(p.voxels.begin(), p.voxels.end());
  for (const auto& x : c.geometry.vertices) {
    const Index3 v{std::llround(x[0]), std::llround(x[1]), std::llround(x[2])};
    EXPECT_TRUE(skel_voxels.count(v) || seam_voxels.count(v))
        << "cut vertex (" << v[0] << "," << v[1] << "," << v[2] << ") on neither tree";
  }
  EXPECT_GT(c.geometry.triangles.size(), 0u);
  // The cut opens the object without splitting it.
  int pieces = 0;
  lattice_components(c.lattice, &pieces);
  EXPECT_EQ(pieces, 1);
  EXPECT_GT(c.lattice.springs_cut, 0u);
  EXPECT_LT(c.lattice.springs_cut, c.lattice.springs_total / 4);
}

}  // namespace

class CutOfPhantom : public ::testing::TestWithParam<std::pair<PhantomKind, int>> {};

TEST_P(CutOfPhantom, SatisfiesTheCutInvariants) {
  const auto [kind, size] = GetParam();
  const Mask m = phantom_mask(kind, size);
  const SkeletonResult s = curve_skeleton(m);
  const Cut c = volumetric_cut(m, s.tree);
  expect_valid_cut(m, s.tree, c);
  EXPECT_EQ(c.seam.nodes.size(), s.tree.branches.empty() ? 2u : s.tree.nodes.size());
}

INSTANTIATE_TEST_SUITE_P(
    Phantoms, CutOfPhantom,
    ::testing::Values(std::pair{PhantomKind::sphere, 40}, std::pair{PhantomKind::cylinder, 48},
                      std::pair{PhantomKind::hand, 64}, std::pair{PhantomKind::tooth, 64}),
    [](const auto& param_info) { return std::string(to_string(param_info.param.first)); });

TEST(VolumetricCut, RingsAroundTheCylinderAxisAreCutExactlyOnce) {
  nlohmann::json facts;
  const Mask m = phantom_mask(PhantomKind::cylinder, 48, &facts);
  const SkeletonResult s = curve_skeleton(m);
  ASSERT_EQ(s.tree.branches.size(), 1u);
  const Cut c = volumetric_cut(m, s.tree);
  const auto& br = s.tree.branches[0].voxels;
  std::set<std::array<std::int32_t, 2>> kept(c.lattice.springs.begin(), c.lattice.springs.end());
  // Rings in planes z = const through the middle of the skeleton segment, around its voxel.
  const Index3 mid = br[br.size() / 2];
  for (int rho : {3, 6, 9}) {
    // A digital circle: 8-connected in the plane, each step an 18-neighbourhood spring.
    std::vector<Index3> ring;
    const int steps = 8 * rho;
    for (int s2 = 0; s2 < steps; ++s2) {
      const double t = 2 * M_PI * s2 / steps;
      const Index3 v{mid[0] + std::lround(rho * std::cos(t)),
                     mid[1] + std::lround(rho * std::sin(t)), mid[2]};
      if (ring.empty() || ring.back() != v) ring.push_back(v);
    }
    if (ring.front() == ring.back()) ring.pop_back();
    int cut = 0;
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Index3 a = ring[i], b = ring[(i + 1) % ring.size()];
      ASSERT_LE(std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]), 2);
      const auto ma = c.lattice.mass_of_voxel[m.geom.linear(a[0], a[1], a[2])];
      const auto mb = c.lattice.mass_of_voxel[m.geom.linear(b[0], b[1], b[2])];
      ASSERT_GE(ma, 0);
      ASSERT_GE(mb, 0);
      cut += !kept.count({std::min(ma, mb), std::max(ma, mb)});
    }
    EXPECT_EQ(cut, 1) << "ring of radius " << rho;
  }
}

TEST(VolumetricCut, DeterministicForTheSameInput) {
  const Mask m = phantom_mask(PhantomKind::hand, 48);
  const SkeletonResult s = curve_skeleton(m);
  const Cut a = volumetric_cut(m, s.tree), b = volumetric_cut(m, s.tree);
  EXPECT_EQ(a.seam.nodes, b.seam.nodes);
  ASSERT_EQ(a.seam.paths.size(), b.seam.paths.size());
  for (std::size_t i = 0; i < a.seam.paths.size(); ++i)
    EXPECT_EQ(a.seam.paths[i].voxels, b.seam.paths[i].voxels);
  EXPECT_EQ(a.geometry.triangles, b.geometry.triangles);
  EXPECT_EQ(a.lattice.springs, b.lattice.springs);
}

TEST(VolumetricCut, ToothCtAndCraniumHeadMask) {
  STRATA_REQUIRE_SHARED_DATA();
  auto check = [](const char* name, const Mask& m, const SkeletonOptions& so) {
    const SkeletonResult s = curve_skeleton(m, so);
    const Cut c = volumetric_cut(m, s.tree);
    expect_valid_cut(m, s.tree, c);
    std::printf(
        "%s cut: %zu seam nodes, seam %.1f voxels, %zu triangles, %zu of %zu springs cut, %.2f s\n",
        name, c.seam.nodes.size(), c.seam.length, c.geometry.triangles.size(),
        c.lattice.springs_cut, c.lattice.springs_total, c.seconds());
  };
  const Volume tooth = read_volume(strata::test::shared_data() / "tooth-ct/tooth.nhdr");
  check(
      "tooth CT",
      clean_mask(classify(tooth, parse_spec("iso:500")), {.largest = true, .fill_cavities = true}),
      {});
  const Volume head = read_volume(strata::test::shared_data() / "cranium-ct/cranium.nhdr");
  // Closing by 6 voxels seals the airway's opening at the bottom of the scan (a deep narrow pit
  // whose walls the seam paths would otherwise crowd); the ears are flaps a few voxels thick,
  // and the skeleton of the mask opened by 6 voxels has no branch into them
  // (SkeletonOptions::open_radius).
  check("cranium head",
        clean_mask(classify(head, parse_spec("iso:-142")),
                   {.largest = true, .fill_cavities = true, .close_radius = 6}),
        {.open_radius = 6});
}
