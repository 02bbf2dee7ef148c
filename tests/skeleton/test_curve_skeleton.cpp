// Step 1 end to end on phantoms with known answers and on the real scans.
#include <gtest/gtest.h>

#include <cmath>

#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "strata/volume/morphology.h"
#include "strata/volume/phantom.h"
#include "support/support.h"

using namespace strata;
using strata::test::phantom_mask;

namespace {

Vec3 vec(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

double dist(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

Vec3 as_vec(const Index3& v) { return {double(v[0]), double(v[1]), double(v[2])}; }

/// Every tree voxel lies inside the object, and branch voxels are centred: the distance to the
/// background is at least `ratio` of the largest distance in the cross-section through the voxel
/// normal to the branch (a disc of radius depth + 2).  Voxels within 3 voxels of a fork are not
/// judged: there the cross-section is not defined.
void expect_inside_and_centred(const SkeletonTree& t, const Mask& m, double ratio) {
  const Grid<float> dt = depth_in(m);
  auto depth = [&](const Vec3& p) {
    return dt.at_or(std::llround(p[0]), std::llround(p[1]), std::llround(p[2]), 0.0f);
  };
  for (const auto& v : t.all_voxels())
    ASSERT_TRUE(m.at_or(v[0], v[1], v[2], 0)) << "skeleton voxel outside the object";
  std::size_t bad = 0, judged = 0;
  for (const auto& br : t.branches) {
    const auto& vx = br.voxels;
    const int n = static_cast<int>(vx.size());
    for (int i = 0; i < n; ++i) {
      if ((t.nodes[br.a].is_fork() && i < 3) || (t.nodes[br.b].is_fork() && i > n - 4)) continue;
      const Vec3 p0 = as_vec(vx[std::max(0, i - 2)]), p1 = as_vec(vx[std::min(n - 1, i + 2)]);
      Vec3 tan{p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
      const double tl = std::sqrt(tan[0] * tan[0] + tan[1] * tan[1] + tan[2] * tan[2]);
      if (tl == 0) continue;
      for (auto& c : tan) c /= tl;
      // Two unit vectors spanning the plane normal to the tangent.
      Vec3 e1 = std::abs(tan[0]) < 0.9 ? Vec3{0, -tan[2], tan[1]} : Vec3{-tan[2], 0, tan[0]};
      const double l1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
      for (auto& c : e1) c /= l1;
      const Vec3 e2{tan[1] * e1[2] - tan[2] * e1[1], tan[2] * e1[0] - tan[0] * e1[2],
                    tan[0] * e1[1] - tan[1] * e1[0]};
      const Vec3 c = as_vec(vx[i]);
      const double here = depth(c), r = here + 2;
      double best = here;
      for (double a = -r; a <= r; a += 0.5)
        for (double b = -r; b <= r; b += 0.5)
          if (a * a + b * b <= r * r)
            best = std::max(
                best, double(depth({c[0] + a * e1[0] + b * e2[0], c[1] + a * e1[1] + b * e2[1],
                                    c[2] + a * e1[2] + b * e2[2]})));
      ++judged;
      if (here < ratio * best) {
        ++bad;
        ADD_FAILURE() << "voxel (" << vx[i][0] << "," << vx[i][1] << "," << vx[i][2] << ") depth "
                      << here << " but " << best << " in its cross-section";
      }
    }
  }
  EXPECT_GT(judged, 0u);
  EXPECT_EQ(bad, 0u) << "of " << judged << " judged skeleton voxels are not centred";
}

bool same_tree(const SkeletonTree& a, const SkeletonTree& b) {
  if (a.nodes.size() != b.nodes.size() || a.branches.size() != b.branches.size()) return false;
  for (std::size_t n = 0; n < a.nodes.size(); ++n)
    if (a.nodes[n].voxel != b.nodes[n].voxel) return false;
  for (std::size_t n = 0; n < a.branches.size(); ++n)
    if (a.branches[n].voxels != b.branches[n].voxels) return false;
  return true;
}

}  // namespace

TEST(CurveSkeleton, SphereIsOneNodeAtTheCentre) {
  nlohmann::json facts;
  const Mask m = phantom_mask(PhantomKind::sphere, 40, &facts);
  const SkeletonResult r = curve_skeleton(m);
  ASSERT_EQ(r.tree.nodes.size(), 1u);
  EXPECT_TRUE(r.tree.branches.empty());
  EXPECT_LT(dist(as_vec(r.tree.nodes[0].voxel), vec(facts["layers"][0]["center"])), 1.5);
  EXPECT_GE(r.sinks, 1u);
}

TEST(CurveSkeleton, CappedCylinderIsOneSegmentOnTheAxis) {
  nlohmann::json facts;
  const Mask m = phantom_mask(PhantomKind::cylinder, 48, &facts);
  const SkeletonResult r = curve_skeleton(m);
  ASSERT_TRUE(r.tree.is_tree());
  ASSERT_EQ(r.tree.branches.size(), 1u) << r.tree.nodes.size() << " nodes";
  const auto& e = facts["expected_skeleton"];
  const Vec3 a = vec(e["axis_endpoints"][0]), b = vec(e["axis_endpoints"][1]);
  const double len = dist(a, b), radius = facts["layers"][0]["radius"].get<double>();
  const Vec3 u{(b[0] - a[0]) / len, (b[1] - a[1]) / len, (b[2] - a[2]) / len};
  const auto& vx = r.tree.branches[0].voxels;
  ASSERT_GE(vx.size(), 4u);
  const std::size_t skip = vx.size() / 10;
  for (std::size_t i = 0; i < vx.size(); ++i) {
    const Vec3 p = as_vec(vx[i]);
    const double t = (p[0] - a[0]) * u[0] + (p[1] - a[1]) * u[1] + (p[2] - a[2]) * u[2];
    const Vec3 foot{a[0] + t * u[0], a[1] + t * u[1], a[2] + t * u[2]};
    // The segment's inner 80 % lies within 1 voxel of the axis ...
    if (i >= skip && i + skip < vx.size()) {
      EXPECT_LE(dist(p, foot), 1.0) << "off the axis at t=" << t;
    }
    // ... and the whole segment within the medial part of the axis (a flat cap's medial set is a
    // cone, so the curve skeleton ends about one radius before each cap).
    EXPECT_GE(t, radius - 2.0);
    EXPECT_LE(t, len - radius + 2.0);
  }
  expect_inside_and_centred(r.tree, m, 0.7);
}

TEST(CurveSkeleton, HandIsATreeWithALeafPerFingerAndTheWrist) {
  nlohmann::json facts;
  const Mask m = phantom_mask(PhantomKind::hand, 64, &facts);
  const SkeletonResult r = curve_skeleton(m);
  ASSERT_TRUE(r.tree.is_tree());
  const auto& expected = facts["expected_skeleton"]["leaf_points"];
  ASSERT_EQ(expected.size(), 6u);
  EXPECT_EQ(r.tree.leaves(), 6u);
  // Each finger (and the wrist) holds exactly one leaf: the nearest expected leaf point of every
  // leaf is a different one.
  std::vector<int> hits(expected.size(), 0);
  for (const auto& n : r.tree.nodes) {
    if (!n.is_leaf()) continue;
    std::size_t best = 0;
    for (std::size_t e = 1; e < expected.size(); ++e)
      if (dist(as_vec(n.voxel), vec(expected[e])) < dist(as_vec(n.voxel), vec(expected[best])))
        best = e;
    hits[best]++;
  }
  for (std::size_t e = 0; e < expected.size(); ++e) EXPECT_EQ(hits[e], 1) << "leaf point " << e;
  expect_inside_and_centred(r.tree, m, 0.7);
}

TEST(CurveSkeleton, OnionHasTheTreeOfItsOuterSphere) {
  const Mask onion = phantom_mask(PhantomKind::onion, 40);
  const Mask sphere = phantom_mask(PhantomKind::sphere, 40);
  const SkeletonResult a = curve_skeleton(onion), b = curve_skeleton(sphere);
  EXPECT_EQ(a.tree.nodes.size(), b.tree.nodes.size());
  EXPECT_EQ(a.tree.branches.size(), b.tree.branches.size());
  ASSERT_FALSE(a.tree.nodes.empty());
  EXPECT_LT(dist(as_vec(a.tree.nodes[0].voxel), as_vec(b.tree.nodes[0].voxel)), 1.5);
}

TEST(CurveSkeleton, ToothPhantomIsACentredTree) {
  const Mask m = phantom_mask(PhantomKind::tooth, 64);
  const SkeletonResult r = curve_skeleton(m);
  EXPECT_TRUE(r.tree.is_tree());
  EXPECT_GE(r.tree.leaves(), 2u);
  expect_inside_and_centred(r.tree, m, 0.7);
}

TEST(CurveSkeleton, DeterministicAcrossRunsAndThreadCounts) {
  const Mask m = phantom_mask(PhantomKind::hand, 48);
  const SkeletonResult a = curve_skeleton(m), b = curve_skeleton(m);
  EXPECT_TRUE(same_tree(a.tree, b.tree));
  EXPECT_EQ(a.critical.size(), b.critical.size());
  const SkeletonResult one = curve_skeleton(m, {.threads = 1}),
                       two = curve_skeleton(m, {.threads = 2});
  EXPECT_TRUE(same_tree(one.tree, two.tree));
  EXPECT_TRUE(same_tree(one.tree, a.tree));
}

TEST(CurveSkeleton, BadOptionsAreInputErrors) {
  const Mask m = phantom_mask(PhantomKind::sphere, 24);
  EXPECT_THROW(curve_skeleton(m, {.order = 0}), InputError);
  EXPECT_THROW(curve_skeleton(m, {.order = 11}), InputError);
  EXPECT_THROW(curve_skeleton(m, {.divergence_percent = 120}), InputError);
  EXPECT_THROW(curve_skeleton(m, {.max_bytes = 1024}), InputError);
}

TEST(CurveSkeleton, ToothCtIsATreeInsideTheObject) {
  STRATA_REQUIRE_SHARED_DATA();
  const Volume v = read_volume(strata::test::shared_data() / "tooth-ct/tooth.nhdr");
  Mask m = clean_mask(classify(v, parse_spec("iso:500")), {.largest = true, .fill_cavities = true});
  const SkeletonResult r = curve_skeleton(m);
  EXPECT_TRUE(r.tree.is_tree());
  for (const auto& x : r.tree.all_voxels()) ASSERT_TRUE(m.at_or(x[0], x[1], x[2], 0));
  RecordProperty("nodes", static_cast<int>(r.tree.nodes.size()));
  std::printf("tooth CT: %zu nodes, %zu leaves, %zu forks, %.2f s\n", r.tree.nodes.size(),
              r.tree.leaves(), r.tree.forks(), r.seconds());
}

TEST(CurveSkeleton, CraniumHeadMaskIsATreeInsideTheObject) {
  STRATA_REQUIRE_SHARED_DATA();
  const Volume v = read_volume(strata::test::shared_data() / "cranium-ct/cranium.nhdr");
  // The skin envelope (InVesalius: -142 HU and up); closing by 3 voxels seals the nostrils and
  // ear canals, which otherwise make handles.
  Mask m = clean_mask(classify(v, parse_spec("iso:-142")),
                      {.largest = true, .fill_cavities = true, .close_radius = 3});
  const SkeletonResult r = curve_skeleton(m);
  EXPECT_TRUE(r.tree.is_tree());
  EXPECT_GE(r.tree.nodes.size(), 2u);
  for (const auto& x : r.tree.all_voxels()) ASSERT_TRUE(m.at_or(x[0], x[1], x[2], 0));
  std::printf("cranium head mask: %zu nodes, %zu leaves, %zu forks, %.2f s\n", r.tree.nodes.size(),
              r.tree.leaves(), r.tree.forks(), r.seconds());
}
