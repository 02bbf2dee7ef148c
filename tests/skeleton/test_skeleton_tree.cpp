// The skeleton tree (step 1c, algorithms.md §3.4): synthetic pathlines in a box mask.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>

#include "strata/skeleton/skeleton_tree.h"
#include "strata/util/error.h"
#include "support/support.h"

using namespace strata;

namespace {

/// A 40^3 grid whose mask is the box [3, 35]^3 (deepest voxel: (19, 19, 19)).
Mask box_mask() {
  Geometry g;
  g.dims = {40, 40, 40};
  Mask m(g, 0);
  for (std::int64_t k = 3; k <= 35; ++k)
    for (std::int64_t j = 3; j <= 35; ++j)
      for (std::int64_t i = 3; i <= 35; ++i) m(i, j, k) = 1;
  return m;
}

/// Points every 0.5 voxel from a to b (a pathline as the tracer would give it).
SkeletonSegment seg(const Vec3& a, const Vec3& b) {
  SkeletonSegment s;
  const double len = std::sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                               (b[2] - a[2]) * (b[2] - a[2]));
  const int n = std::max(1, static_cast<int>(std::ceil(len / 0.5)));
  for (int s_ = 0; s_ <= n; ++s_) {
    const double t = s_ / static_cast<double>(n);
    s.points.push_back(
        {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])});
  }
  return s;
}

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

bool adjacent26(const Index3& a, const Index3& b) {
  const auto d0 = std::abs(a[0] - b[0]), d1 = std::abs(a[1] - b[1]), d2 = std::abs(a[2] - b[2]);
  return std::max({d0, d1, d2}) == 1;
}

bool near(const Index3& a, const Index3& b, std::int64_t tol = 1) {
  return std::abs(a[0] - b[0]) <= tol && std::abs(a[1] - b[1]) <= tol &&
         std::abs(a[2] - b[2]) <= tol;
}

/// Structural invariants every tree must satisfy.
void expect_valid(const SkeletonTree& t, const Mask& m) {
  EXPECT_TRUE(t.is_tree());
  for (const SkeletonBranch& b : t.branches) {
    ASSERT_GE(b.voxels.size(), 2u);
    EXPECT_EQ(b.voxels.front(), t.nodes[b.a].voxel);
    EXPECT_EQ(b.voxels.back(), t.nodes[b.b].voxel);
    for (std::size_t i = 0; i + 1 < b.voxels.size(); ++i)
      EXPECT_TRUE(adjacent26(b.voxels[i], b.voxels[i + 1])) << "branch not 26-connected at " << i;
    for (const Index3& v : b.voxels) EXPECT_EQ(m.at_or(v[0], v[1], v[2], 0), 1);
    EXPECT_NEAR(std::sqrt(dot(b.dir_a, b.dir_a)), 1.0, 1e-9);
    EXPECT_NEAR(std::sqrt(dot(b.dir_b, b.dir_b)), 1.0, 1e-9);
  }
  for (const SkeletonNode& n : t.nodes) EXPECT_NE(n.branches.size(), 2u) << "degree-2 node";
}

const SkeletonNode* node_near(const SkeletonTree& t, const Index3& v, std::int64_t tol = 1) {
  for (const SkeletonNode& n : t.nodes)
    if (near(n.voxel, v, tol)) return &n;
  return nullptr;
}

}  // namespace

TEST(SkeletonTree, StraightSegmentIsOneBranchWithOutwardEndDirections) {
  const Mask m = box_mask();
  const SkeletonTree t = build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20})}, {}, m);
  expect_valid(t, m);
  ASSERT_EQ(t.branches.size(), 1u);
  EXPECT_EQ(t.leaves(), 2u);
  EXPECT_EQ(t.forks(), 0u);
  const SkeletonBranch& b = t.branches[0];
  EXPECT_EQ(b.voxels.size(), 25u);
  const Vec3 out_a = t.nodes[b.a].voxel[0] < 20 ? Vec3{-1, 0, 0} : Vec3{1, 0, 0};
  EXPECT_GT(dot(b.dir_a, out_a), 0.9);
  EXPECT_GT(dot(b.dir_b, Vec3{-out_a[0], 0, 0}), 0.9);
}

TEST(SkeletonTree, ThreeSegmentsMeetingAtAPointGiveOneFork) {
  const Mask m = box_mask();
  const SkeletonTree t =
      build_skeleton_tree({seg({20, 20, 20}, {34, 20, 20}), seg({20, 20, 20}, {10, 30, 20}),
                           seg({20, 20, 20}, {10, 10, 20})},
                          {}, m);
  expect_valid(t, m);
  EXPECT_EQ(t.forks(), 1u);
  EXPECT_EQ(t.leaves(), 3u);
  EXPECT_EQ(t.branches.size(), 3u);
  const SkeletonNode* fork = node_near(t, {20, 20, 20});
  ASSERT_NE(fork, nullptr);
  EXPECT_TRUE(fork->is_fork());
  // Leaf directions point away from the fork.
  for (const SkeletonBranch& b : t.branches) {
    const bool a_leaf = t.nodes[b.a].is_leaf();
    const Index3 leaf = a_leaf ? t.nodes[b.a].voxel : t.nodes[b.b].voxel;
    const Vec3 d = a_leaf ? b.dir_a : b.dir_b;
    Vec3 away{double(leaf[0] - 20), double(leaf[1] - 20), double(leaf[2] - 20)};
    const double len = std::sqrt(dot(away, away));
    for (double& c : away) c /= len;
    EXPECT_GT(dot(d, away), 0.9);
  }
}

TEST(SkeletonTree, TwoPathlinesBetweenTheSamePointsGiveNoCycle) {
  const Mask m = box_mask();
  SkeletonSegment arc;
  for (int s = 0; s <= 80; ++s) {
    const double t = s / 80.0;
    arc.points.push_back({10 + 20 * t, 20 + 7 * std::sin(std::numbers::pi * t), 20});
  }
  const SkeletonTree t = build_skeleton_tree({seg({10, 20, 20}, {30, 20, 20}), arc}, {}, m);
  expect_valid(t, m);
  EXPECT_EQ(t.nodes.size(), t.branches.size() + 1);
  EXPECT_EQ(t.forks(), 0u);
  EXPECT_EQ(t.branches.size(), 1u);

  // The same loop with a tail and a second arm: still a tree.
  const SkeletonTree t2 =
      build_skeleton_tree({seg({10, 20, 20}, {30, 20, 20}), arc, seg({30, 20, 20}, {34, 20, 30}),
                           seg({10, 20, 20}, {5, 20, 8})},
                          {}, m);
  expect_valid(t2, m);
  EXPECT_EQ(t2.nodes.size(), t2.branches.size() + 1);
  // No voxel is used by two branches except at their common node.
  std::vector<Index3> inner;
  for (const SkeletonBranch& b : t2.branches)
    inner.insert(inner.end(), b.voxels.begin() + 1, b.voxels.end() - 1);
  std::sort(inner.begin(), inner.end());
  EXPECT_EQ(std::adjacent_find(inner.begin(), inner.end()), inner.end());
}

TEST(SkeletonTree, SegmentTouchingTheMiddleOfAnotherSplitsIt) {
  const Mask m = box_mask();
  const SkeletonTree t =
      build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20}), seg({20, 21, 20}, {20, 34, 20})}, {}, m);
  expect_valid(t, m);
  EXPECT_EQ(t.forks(), 1u);
  EXPECT_EQ(t.leaves(), 3u);
  const SkeletonNode* fork = node_near(t, {20, 20, 20}, 0);
  ASSERT_NE(fork, nullptr);
  EXPECT_EQ(fork->branches.size(), 3u);
}

TEST(SkeletonTree, GapBetweenSegmentsIsBridged) {
  const Mask m = box_mask();
  const SkeletonTree t =
      build_skeleton_tree({seg({5, 20, 20}, {15, 20, 20}), seg({19, 20, 20}, {35, 20, 20})}, {}, m);
  expect_valid(t, m);
  ASSERT_EQ(t.branches.size(), 1u);
  EXPECT_EQ(t.branches[0].voxels.size(), 31u);  // x = 5 .. 35
  EXPECT_EQ(t.leaves(), 2u);
}

TEST(SkeletonTree, CriticalPointOffTheSegmentsIsConnected) {
  const Mask m = box_mask();
  const SkeletonTree t =
      build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20})}, {{20, 30, 20}, {12, 20.4, 20}}, m);
  expect_valid(t, m);
  EXPECT_EQ(t.forks(), 1u);  // the point on the segment adds nothing
  EXPECT_EQ(t.leaves(), 3u);
  ASSERT_NE(node_near(t, {20, 30, 20}, 0), nullptr);
}

TEST(SkeletonTree, ShortSpurIsPrunedLongBranchKept) {
  const Mask m = box_mask();
  const SkeletonTree spur =
      build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20}), seg({20, 21, 20}, {20, 22, 20})}, {}, m);
  expect_valid(spur, m);
  ASSERT_EQ(spur.branches.size(), 1u);
  EXPECT_EQ(spur.forks(), 0u);
  EXPECT_EQ(spur.branches[0].voxels.size(), 25u);  // merged back into one branch

  const SkeletonTree kept =
      build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20}), seg({20, 21, 20}, {20, 30, 20})}, {}, m);
  expect_valid(kept, m);
  EXPECT_EQ(kept.forks(), 1u);
  EXPECT_EQ(kept.branches.size(), 3u);

  // Pruning never removes the last branch.
  const SkeletonTree tiny = build_skeleton_tree({seg({20, 20, 20}, {22, 20, 20})}, {}, m);
  expect_valid(tiny, m);
  EXPECT_EQ(tiny.branches.size(), 1u);

  // A star of short spurs keeps one branch (two spurs merged through the former fork).
  const SkeletonTree star =
      build_skeleton_tree({seg({20, 20, 20}, {22, 20, 20}), seg({20, 21, 20}, {20, 22, 20}),
                           seg({19, 20, 20}, {18, 20, 20})},
                          {}, m, TreeOptions{10, 1.5});
  expect_valid(star, m);
  EXPECT_EQ(star.branches.size(), 1u);
}

TEST(SkeletonTree, OnlyCriticalPointsGiveOneNode) {
  const Mask m = box_mask();
  const SkeletonTree t = build_skeleton_tree({}, {{12, 12, 12}, {19, 18, 19}, {0, 0, 0}}, m);
  EXPECT_TRUE(t.is_tree());
  ASSERT_EQ(t.nodes.size(), 1u);
  EXPECT_TRUE(t.branches.empty());
  EXPECT_EQ(t.nodes[0].voxel, (Index3{19, 18, 19}));
  EXPECT_EQ(t.leaves(), 0u);
  EXPECT_EQ(t.forks(), 0u);
  EXPECT_EQ(t.all_voxels(), (std::vector<Index3>{{19, 18, 19}}));
}

TEST(SkeletonTree, EmptyInputGivesTheDeepestVoxel) {
  const Mask m = box_mask();
  const SkeletonTree t = build_skeleton_tree({}, {}, m);
  ASSERT_EQ(t.nodes.size(), 1u);
  EXPECT_EQ(t.nodes[0].voxel, (Index3{19, 19, 19}));
  // Critical points outside the mask and segments entirely outside count as nothing.
  const SkeletonTree o = build_skeleton_tree(
      {seg({0, 0, 0}, {0, 0, 30}), seg({-50, 5, 5}, {-10, 5, 5})}, {{1, 1, 1}}, m);
  ASSERT_EQ(o.nodes.size(), 1u);
  EXPECT_EQ(o.nodes[0].voxel, (Index3{19, 19, 19}));
}

TEST(SkeletonTree, EmptyMaskIsAnInputError) {
  Geometry g;
  g.dims = {5, 5, 5};
  EXPECT_THROW(build_skeleton_tree({}, {}, Mask(g, 0)), InputError);
}

TEST(SkeletonTree, SegmentLeavingTheMaskIsClipped) {
  const Mask m = box_mask();
  const SkeletonTree t = build_skeleton_tree({seg({20, 20, 20}, {20, 20, 39.4})}, {}, m);
  expect_valid(t, m);
  ASSERT_EQ(t.branches.size(), 1u);
  EXPECT_EQ(t.branches[0].voxels.size(), 16u);  // z = 20 .. 35
}

TEST(SkeletonTree, ConnectorFollowsTheMaskAroundACorner) {
  // An L: the straight line between the two arms' closest voxels cuts the corner outside.
  Geometry g;
  g.dims = {40, 40, 40};
  Mask m(g, 0);
  for (std::int64_t k = 15; k <= 25; ++k)
    for (std::int64_t j = 3; j <= 35; ++j)
      for (std::int64_t i = 3; i <= 35; ++i) m(i, j, k) = (i <= 12 || j <= 12) ? 1 : 0;
  const SkeletonTree t =
      build_skeleton_tree({seg({8, 30, 20}, {8, 18, 20}), seg({18, 8, 20}, {32, 8, 20})}, {}, m);
  expect_valid(t, m);
  ASSERT_EQ(t.branches.size(), 1u);
  EXPECT_EQ(t.leaves(), 2u);
  EXPECT_GE(t.branches[0].voxels.size(), 13u + 15u + 10u);  // both arms and the bridge
}

namespace {

std::vector<SkeletonSegment> messy_input() {
  SkeletonSegment arc;
  for (int s = 0; s <= 60; ++s) {
    const double t = s / 60.0;
    arc.points.push_back({10 + 20 * t, 20 - 6 * std::sin(std::numbers::pi * t), 20 + 3 * t});
  }
  return {seg({10, 20, 20}, {30, 20, 23}),     arc,
          seg({20, 20.2, 21.5}, {20, 33, 28}), seg({30, 20, 23}, {34, 30, 23}),
          seg({33, 32, 23}, {33, 34, 36}),     seg({10, 20, 20}, {4, 5, 20}),
          seg({12, 24, 20}, {13, 26, 20}),     seg({25, 8, 30}, {28, 6, 33})};
}

}  // namespace

TEST(SkeletonTree, InvariantsOnAMessyInput) {
  const Mask m = box_mask();
  const SkeletonTree t = build_skeleton_tree(messy_input(), {{30, 30, 10}, {8, 30, 30}}, m);
  expect_valid(t, m);
  EXPECT_GE(t.forks(), 2u);
  // The critical points away from the segments became leaves of the tree.
  const std::vector<Index3> all = t.all_voxels();
  for (const Index3& c : std::vector<Index3>{{30, 30, 10}, {8, 30, 30}})
    EXPECT_TRUE(std::any_of(all.begin(), all.end(), [&](const Index3& v) { return v == c; }));
}

TEST(SkeletonTree, DeterministicAndOrderIndependent) {
  const Mask m = box_mask();
  std::vector<SkeletonSegment> in = messy_input();
  const std::vector<Vec3> crit{{30, 30, 10}, {8, 30, 30}};
  const SkeletonTree a = build_skeleton_tree(in, crit, m);
  const SkeletonTree b = build_skeleton_tree(in, crit, m);
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  ASSERT_EQ(a.branches.size(), b.branches.size());
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    EXPECT_EQ(a.nodes[i].voxel, b.nodes[i].voxel);
    EXPECT_EQ(a.nodes[i].branches, b.nodes[i].branches);
  }
  for (std::size_t i = 0; i < a.branches.size(); ++i) {
    EXPECT_EQ(a.branches[i].voxels, b.branches[i].voxels);
    EXPECT_EQ(a.branches[i].dir_a, b.branches[i].dir_a);
    EXPECT_EQ(a.branches[i].dir_b, b.branches[i].dir_b);
  }
  std::reverse(in.begin(), in.end());
  const SkeletonTree r = build_skeleton_tree(in, {crit[1], crit[0]}, m);
  expect_valid(r, m);
  EXPECT_EQ(r.nodes.size(), a.nodes.size());
  EXPECT_EQ(r.leaves(), a.leaves());
  EXPECT_EQ(r.forks(), a.forks());
}

TEST(SkeletonTree, IsTreeRejectsBrokenTrees) {
  const Mask m = box_mask();
  SkeletonTree t =
      build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20}), seg({20, 21, 20}, {20, 30, 20})}, {}, m);
  ASSERT_TRUE(t.is_tree());
  SkeletonTree bad = t;
  bad.branches[0].voxels.back()[0] += 1;  // end voxel is not the node's
  EXPECT_FALSE(bad.is_tree());
  bad = t;
  bad.branches.push_back(bad.branches[0]);  // a second edge between the same nodes
  EXPECT_FALSE(bad.is_tree());
  EXPECT_FALSE(SkeletonTree{}.is_tree());
}

namespace {

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

std::string attr(const std::string& s, const std::string& name) {
  std::smatch mm;
  if (!std::regex_search(s, mm, std::regex(name + "=\"([^\"]*)\""))) return "";
  return mm[1];
}

}  // namespace

TEST(SkeletonTree, WritesVtkPolyData) {
  Mask m = box_mask();
  m.geom.spacing = {2, 1, 1};
  m.geom.origin = {10, 0, 0};
  const SkeletonTree t =
      build_skeleton_tree({seg({8, 20, 20}, {32, 20, 20}), seg({20, 21, 20}, {20, 30, 20})}, {}, m);
  ASSERT_EQ(t.branches.size(), 3u);
  std::size_t points = t.nodes.size();
  for (const SkeletonBranch& b : t.branches) points += b.voxels.size() - 2;

  test::ScratchDir dir;
  const auto path = dir / "tree.vtp";
  write_skeleton_vtp(path, t);
  const std::string s = test::read_file(path);
  EXPECT_NE(s.find("<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\""),
            std::string::npos);
  EXPECT_EQ(attr(s, "NumberOfPoints"), std::to_string(points));
  EXPECT_EQ(attr(s, "NumberOfLines"), "3");
  EXPECT_EQ(attr(s, "NumberOfVerts"), std::to_string(t.nodes.size()));
  EXPECT_EQ(count(s, "<DataArray"), count(s, "</DataArray>"));
  EXPECT_EQ(count(s, "Name=\"connectivity\""), 2);
  EXPECT_EQ(count(s, "Name=\"offsets\""), 2);
  EXPECT_EQ(count(s, "Name=\"node_degree\""), 1);
  EXPECT_EQ(count(s, "<Piece"), 1);
  EXPECT_EQ(count(s, "</VTKFile>"), 1);

  // The points block: 3 numbers per point, world coordinates (x = 10 + 2 i).
  const auto p0 = s.find("NumberOfComponents=\"3\"");
  ASSERT_NE(p0, std::string::npos);
  const auto b0 = s.find('>', p0) + 1, e0 = s.find("</DataArray>", b0);
  std::istringstream in(s.substr(b0, e0 - b0));
  std::vector<double> xyz;
  for (double v; in >> v;) xyz.push_back(v);
  ASSERT_EQ(xyz.size(), 3 * points);
  double min_x = 1e9, max_x = -1e9;
  for (std::size_t i = 0; i < xyz.size(); i += 3) {
    min_x = std::min(min_x, xyz[i]);
    max_x = std::max(max_x, xyz[i]);
  }
  EXPECT_DOUBLE_EQ(min_x, 10 + 2 * 8);
  EXPECT_DOUBLE_EQ(max_x, 10 + 2 * 32);

  // The last lines offset is the connectivity size: every branch listed with all its voxels.
  std::size_t conn = 0;
  for (const SkeletonBranch& b : t.branches) conn += b.voxels.size();
  EXPECT_NE(s.find(" " + std::to_string(conn) + "\n        </DataArray>\n      </Lines>"),
            std::string::npos);

  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1) << "temporary file left behind";
}

TEST(SkeletonTree, SingleNodeVtp) {
  const Mask m = box_mask();
  const SkeletonTree t = build_skeleton_tree({}, {}, m);
  test::ScratchDir dir;
  write_skeleton_vtp(dir / "one.vtp", t);
  const std::string s = test::read_file(dir / "one.vtp");
  EXPECT_EQ(attr(s, "NumberOfPoints"), "1");
  EXPECT_EQ(attr(s, "NumberOfLines"), "0");
  EXPECT_EQ(attr(s, "NumberOfVerts"), "1");
}
