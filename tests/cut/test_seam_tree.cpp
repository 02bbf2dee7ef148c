// Step 2a: the seam tree on phantoms (structure, placement of the seam nodes), the penalty terms
// on a box, and the failure when a path would have to cross the seam tree.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "strata/cut/seam_tree.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/phantom.h"

using namespace strata;

namespace {

struct Case {
  Mask mask;
  SkeletonTree tree;
  nlohmann::json facts;
};

/// Mask and skeleton tree of a phantom, computed once per test program.
const Case& phantom_case(PhantomKind kind, int size) {
  static std::map<std::pair<PhantomKind, int>, Case> cache;
  auto it = cache.find({kind, size});
  if (it == cache.end()) {
    const Phantom p = make_phantom(kind, {.size = size});
    Case c;
    c.mask = classify(Volume{p.volume}, parse_spec("iso:500"));
    c.tree = curve_skeleton(c.mask).tree;
    c.facts = p.facts;
    it = cache.emplace(std::pair{kind, size}, std::move(c)).first;
  }
  return it->second;
}

Vec3 sub(const Index3& a, const Index3& b) {
  return {double(a[0] - b[0]), double(a[1] - b[1]), double(a[2] - b[2])};
}
double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
double angle_deg(const Vec3& a, const Vec3& b) {
  const double c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (norm(a) * norm(b));
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

bool on_surface(const Mask& surf, const Index3& v) { return surf.at_or(v[0], v[1], v[2], 0) != 0; }

/// The properties every seam tree has, checked directly (not only through seam_is_isomorphic).
void expect_valid(const SeamTree& seam, const SkeletonTree& tree, const Mask& mask) {
  std::string why;
  EXPECT_TRUE(seam_is_isomorphic(seam, tree, mask, &why)) << why;
  const Mask surf = outer_surface(mask);
  std::set<Index3> nodes(seam.nodes.begin(), seam.nodes.end());
  EXPECT_EQ(nodes.size(), seam.nodes.size()) << "seam nodes must be distinct";
  for (const auto& n : seam.nodes) EXPECT_TRUE(on_surface(surf, n));
  std::map<Index3, int> uses;
  double length = 0;
  for (std::size_t pi = 0; pi < seam.paths.size(); ++pi) {
    const auto& p = seam.paths[pi];
    ASSERT_GE(p.voxels.size(), 2u);
    EXPECT_EQ(p.voxels.front(), seam.nodes[p.a]);
    EXPECT_EQ(p.voxels.back(), seam.nodes[p.b]);
    if (!tree.branches.empty()) {
      EXPECT_EQ(p.a, tree.branches[pi].a);
      EXPECT_EQ(p.b, tree.branches[pi].b);
    }
    for (std::size_t k = 0; k < p.voxels.size(); ++k) {
      const Index3& v = p.voxels[k];
      EXPECT_TRUE(on_surface(surf, v)) << "path " << pi << " leaves the outer surface";
      ++uses[v];
      if (k > 0) {
        const Vec3 d = sub(v, p.voxels[k - 1]);
        const double cheb = std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])});
        EXPECT_EQ(cheb, 1.0) << "path " << pi << " is not 26-connected at step " << k;
        length += norm(d);
      }
    }
  }
  for (const auto& [v, n] : uses) {
    if (n > 1) {
      EXPECT_TRUE(nodes.count(v)) << "voxel used by " << n << " paths is no seam node";
    }
  }
  EXPECT_NEAR(seam.length, length, 1e-9);
}

/// Leaves whose seam node is more than `max_deg` off the extension of the branch, or more than
/// one voxel away from the extended line (the leaves of the phantoms' thin parts lie 1-2 voxels
/// under the surface, where the voxel grid allows only coarse angles).
std::vector<int> leaves_off_direction(const SeamTree& seam, const SkeletonTree& tree,
                                      double max_deg) {
  std::vector<int> bad;
  for (std::size_t u = 0; u < tree.nodes.size(); ++u) {
    if (!tree.nodes[u].is_leaf()) continue;
    const SkeletonBranch& br = tree.branches[tree.nodes[u].branches[0]];
    const Vec3 dir = br.a == static_cast<int>(u) ? br.dir_a : br.dir_b;
    const double a = angle_deg(dir, sub(seam.nodes[u], tree.nodes[u].voxel));
    const Vec3 v = sub(seam.nodes[u], tree.nodes[u].voxel);
    const double along = v[0] * dir[0] + v[1] * dir[1] + v[2] * dir[2];
    const double off = std::sqrt(std::max(0.0, norm(v) * norm(v) - along * along));
    if (a > max_deg || off > 1.0) bad.push_back(static_cast<int>(u));
  }
  return bad;
}

/// A box of object voxels [lo, hi]^3 in a grid of n^3.
Mask box_mask(int n, int lo, int hi) {
  Geometry g;
  g.dims = {n, n, n};
  Mask m(g, 0);
  for (int k = lo; k <= hi; ++k)
    for (int j = lo; j <= hi; ++j)
      for (int i = lo; i <= hi; ++i) m(i, j, k) = 1;
  return m;
}

SkeletonBranch straight_branch(int a, int b, const Index3& from, const Index3& to) {
  SkeletonBranch br;
  br.a = a;
  br.b = b;
  const Vec3 d = sub(to, from);
  const double l = norm(d);
  const std::int64_t n =
      static_cast<std::int64_t>(std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])}));
  for (std::int64_t s = 0; s <= n; ++s)
    br.voxels.push_back({from[0] + std::llround(double(s) * d[0] / double(n)),
                         from[1] + std::llround(double(s) * d[1] / double(n)),
                         from[2] + std::llround(double(s) * d[2] / double(n))});
  br.dir_a = {-d[0] / l, -d[1] / l, -d[2] / l};
  br.dir_b = {d[0] / l, d[1] / l, d[2] / l};
  return br;
}

}  // namespace

TEST(SeamTree, OuterSurfaceOfBox) {
  const Mask m = box_mask(12, 2, 9);
  const Mask s = outer_surface(m);
  std::size_t count = 0;
  for (auto v : s.data) count += v;
  EXPECT_EQ(count, 8u * 8 * 8 - 6u * 6 * 6);
  EXPECT_TRUE(s(2, 5, 5));
  EXPECT_FALSE(s(3, 5, 5));
  EXPECT_FALSE(s(0, 0, 0));
  // Outside the grid counts as background.
  const Mask full = box_mask(4, 0, 3);
  EXPECT_TRUE(outer_surface(full)(0, 1, 1));
  EXPECT_FALSE(outer_surface(full)(1, 1, 1));
}

TEST(SeamTree, PenaltyTermsOnBox) {
  const Mask m = box_mask(48, 8, 40);
  const Index3 face{40, 24, 24}, edge{40, 24, 40}, corner{40, 40, 40};
  EXPECT_NEAR(surface_flatness(m, face), 1.0, 0.05);
  EXPECT_LT(surface_flatness(m, edge), 0.15);
  EXPECT_LT(surface_flatness(m, corner), 0.15);
  EXPECT_NEAR(surface_visibility(m, face), 9.0 / 26, 1e-12);
  EXPECT_NEAR(surface_visibility(m, edge), 15.0 / 26, 1e-12);
  EXPECT_NEAR(surface_visibility(m, corner), 19.0 / 26, 1e-12);
  // A crease (inner corner of an L) is darker and curved: less visible than a plane.
  Mask l = box_mask(48, 8, 40);
  for (int k = 25; k <= 40; ++k)
    for (int j = 8; j <= 40; ++j)
      for (int i = 25; i <= 40; ++i) l(i, j, k) = 0;
  const Index3 crease{24, 24, 25};              // along the concave edge
  EXPECT_LT(surface_flatness(l, crease), 0.6);  // f ~ 0.6: concave
  EXPECT_LT(surface_visibility(l, crease), 9.0 / 26);
}

TEST(SeamTree, CurvatureWeightMakesThePathFollowAnEdge) {
  // Two seam nodes near the edge x = z = 40 of a box, on adjacent faces, 10 apart along y and
  // 6 from the edge: the shortest path crosses the edge once; a high curvature weight makes the
  // path run along the (flatness 0) edge instead of across the (flatness 1) faces.
  const Mask m = box_mask(48, 8, 40);
  SkeletonTree t;
  t.geom = m.geom;
  // Leaves at depth 4 under the two faces: their rays exit at (34, 15, 40) and (40, 25, 34).
  t.nodes = {{{34, 15, 36}, {0}}, {{36, 25, 34}, {0}}};
  t.branches = {straight_branch(0, 1, {34, 15, 36}, {36, 25, 34})};
  t.branches[0].dir_a = {0, 0, 1};
  t.branches[0].dir_b = {1, 0, 0};
  const auto edge_voxels = [](const SeamTree& s) {
    int n = 0;
    for (const auto& v : s.paths[0].voxels) n += (v[0] == 40 && v[2] == 40);
    return n;
  };
  const SeamTree straight = seam_tree(m, t, {.curvature_weight = 0, .visibility_weight = 0});
  const SeamTree along = seam_tree(m, t, {.curvature_weight = 8, .visibility_weight = 0});
  expect_valid(straight, t, m);
  expect_valid(along, t, m);
  EXPECT_EQ(straight.nodes[0], (Index3{34, 15, 40}));
  EXPECT_EQ(straight.nodes[1], (Index3{40, 25, 34}));
  EXPECT_EQ(along.nodes, straight.nodes);
  EXPECT_LE(edge_voxels(straight), 2);
  EXPECT_GE(edge_voxels(along), 8);
  EXPECT_GT(along.length, straight.length);
}

TEST(SeamTree, Sphere) {
  const Case& c = phantom_case(PhantomKind::sphere, 40);
  ASSERT_TRUE(c.tree.branches.empty());
  const SeamTree s = seam_tree(c.mask, c.tree);
  EXPECT_TRUE(s.single_node);
  ASSERT_EQ(s.nodes.size(), 2u);
  ASSERT_EQ(s.paths.size(), 1u);
  expect_valid(s, c.tree, c.mask);
  const Index3 centre = c.tree.nodes[0].voxel;
  EXPECT_GT(angle_deg(sub(s.nodes[0], centre), sub(s.nodes[1], centre)), 150.0);
  // Half the circumference at least (the path goes around the sphere).
  const double r = c.facts["layers"][0]["radius"].get<double>();
  EXPECT_GT(s.length, 0.9 * M_PI * r);
}

TEST(SeamTree, Cylinder) {
  const Case& c = phantom_case(PhantomKind::cylinder, 48);
  ASSERT_GE(c.tree.leaves(), 2u);
  const SeamTree s = seam_tree(c.mask, c.tree);
  EXPECT_FALSE(s.single_node);
  expect_valid(s, c.tree, c.mask);
  EXPECT_TRUE(leaves_off_direction(s, c.tree, 35.0).empty());
}

/// Mean of the seam paths' voxels.
Vec3 seam_centroid(const SeamTree& s) {
  Vec3 m{0, 0, 0};
  std::size_t n = 0;
  for (const auto& p : s.paths)
    for (const auto& v : p.voxels) {
      for (int a = 0; a < 3; ++a) m[std::size_t(a)] += double(v[std::size_t(a)]);
      ++n;
    }
  for (auto& x : m) x /= double(std::max<std::size_t>(n, 1));
  return m;
}

/// The centroid of a mask's voxels.
Vec3 mask_centroid(const Mask& m) {
  Vec3 c{0, 0, 0};
  std::size_t n = 0;
  for (std::int64_t k = 0; k < m.geom.dims[2]; ++k)
    for (std::int64_t j = 0; j < m.geom.dims[1]; ++j)
      for (std::int64_t i = 0; i < m.geom.dims[0]; ++i)
        if (m(i, j, k)) {
          c[0] += double(i), c[1] += double(j), c[2] += double(k);
          ++n;
        }
  for (auto& x : c) x /= double(std::max<std::size_t>(n, 1));
  return c;
}

// A preferred seam side (the back of a head, where nobody looks) moves the seam there.  On the
// sphere (one skeleton node: its poles go to the side's equator) the seam runs down the side
// asked for, for both signs of two axes; on the hand the forks' seam nodes move to the palm's
// side asked for.  Every result is a valid seam tree.
TEST(SeamTree, APreferredSideTakesTheSeamThere) {
  const Case& sphere = phantom_case(PhantomKind::sphere, 40);
  const Vec3 centre = mask_centroid(sphere.mask);
  const double r = sphere.facts["layers"][0]["radius"].get<double>();
  for (const int axis : {0, 1})
    for (const double sign : {1.0, -1.0}) {
      SeamOptions opt;
      opt.side[std::size_t(axis)] = sign;
      const SeamTree s = seam_tree(sphere.mask, sphere.tree, opt);
      expect_valid(s, sphere.tree, sphere.mask);
      const double off = sign * (seam_centroid(s)[std::size_t(axis)] - centre[std::size_t(axis)]);
      EXPECT_GT(off, 0.4 * r) << "axis " << axis << " sign " << sign;
    }
  // The hand: its palm lies across z; the mean z of the forks' seam nodes follows the side.
  const Case& hand = phantom_case(PhantomKind::hand, 64);
  auto forks_z = [&](double sign) {
    SeamOptions opt;
    opt.side = {0, 0, sign};
    const SeamTree s = seam_tree(hand.mask, hand.tree, opt);
    expect_valid(s, hand.tree, hand.mask);
    double z = 0;
    int n = 0;
    for (std::size_t i = 0; i < hand.tree.nodes.size(); ++i)
      if (!hand.tree.nodes[i].is_leaf()) {
        z += double(s.nodes[i][2]);
        ++n;
      }
    return z / std::max(1, n);
  };
  const Vec3 hc = mask_centroid(hand.mask);
  EXPECT_GT(forks_z(1), hc[2] + 1);
  EXPECT_LT(forks_z(-1), hc[2] - 1);
  SeamOptions bad;
  bad.side = {std::nan(""), 0, 0};
  EXPECT_THROW(seam_tree(sphere.mask, sphere.tree, bad), InputError);
}

TEST(SeamTree, Hand) {
  const Case& c = phantom_case(PhantomKind::hand, 64);
  ASSERT_GE(c.tree.leaves(), 6u);
  const SeamTree s = seam_tree(c.mask, c.tree);
  expect_valid(s, c.tree, c.mask);
  const std::vector<int> bad = leaves_off_direction(s, c.tree, 35.0);
  EXPECT_TRUE(bad.empty()) << bad.size() << " leaves off their branch direction, first node "
                           << (bad.empty() ? -1 : bad[0]);
  // Deterministic.
  const SeamTree again = seam_tree(c.mask, c.tree);
  EXPECT_EQ(again.nodes, s.nodes);
  ASSERT_EQ(again.paths.size(), s.paths.size());
  for (std::size_t i = 0; i < s.paths.size(); ++i)
    EXPECT_EQ(again.paths[i].voxels, s.paths[i].voxels);
  // Another start leaf: still a valid seam tree.
  int other = -1;
  for (std::size_t u = c.tree.nodes.size(); u-- > 0;)
    if (c.tree.nodes[u].is_leaf()) {
      other = static_cast<int>(u);
      break;
    }
  const SeamTree s2 = seam_tree(c.mask, c.tree, {.start_leaf = other});
  expect_valid(s2, c.tree, c.mask);
}

TEST(SeamTree, Tooth) {
  const Case& c = phantom_case(PhantomKind::tooth, 64);
  ASSERT_GE(c.tree.branches.size(), 1u);
  const SeamTree s = seam_tree(c.mask, c.tree);
  expect_valid(s, c.tree, c.mask);
  EXPECT_TRUE(leaves_off_direction(s, c.tree, 35.0).empty());
}

TEST(SeamTree, ModifiedSeamFailsTheCheck) {
  const Case& c = phantom_case(PhantomKind::cylinder, 48);
  const SeamTree s = seam_tree(c.mask, c.tree);
  std::string why;
  SeamTree broken = s;
  auto& pv = broken.paths[0].voxels;
  ASSERT_GE(pv.size(), 6u);
  pv.erase(pv.begin() + 1, pv.begin() + 5);
  EXPECT_FALSE(seam_is_isomorphic(broken, c.tree, c.mask, &why));
  EXPECT_NE(why.find("26-connected"), std::string::npos) << why;
  broken = s;
  broken.nodes[0] = c.tree.nodes[0].voxel;  // inside, not on the surface
  EXPECT_FALSE(seam_is_isomorphic(broken, c.tree, c.mask, &why));
  broken = s;
  broken.paths.pop_back();
  EXPECT_FALSE(seam_is_isomorphic(broken, c.tree, c.mask, &why));
}

TEST(SeamTree, PathThatMustCrossTheSeamTreeThrows) {
  // A one-voxel-thick "T" (every voxel is on the surface): the fork's seam node lands on the left
  // arm next to the first seam node, so the paths to the right and the upper arm both need the
  // left arm and the crossing: the second of them cannot be traced.
  Geometry g;
  g.dims = {21, 21, 11};
  Mask m(g, 0);
  for (int i = 2; i <= 18; ++i) m(i, 10, 5) = 1;
  for (int j = 10; j <= 18; ++j) m(10, j, 5) = 1;
  SkeletonTree t;
  t.geom = g;
  t.nodes = {{{2, 10, 5}, {0}}, {{10, 10, 5}, {0, 1, 2}}, {{18, 10, 5}, {1}}, {{10, 18, 5}, {2}}};
  t.branches = {straight_branch(0, 1, {2, 10, 5}, {10, 10, 5}),
                straight_branch(1, 2, {10, 10, 5}, {18, 10, 5}),
                straight_branch(1, 3, {10, 10, 5}, {10, 18, 5})};
  ASSERT_TRUE(t.is_tree());
  try {
    // Weight 1 puts the fork's seam node next to the first one (the crowding SeamOptions warns of).
    (void)seam_tree(m, t, {.fork_previous_weight = 1.0});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.subject(), "seam tree");
    EXPECT_NE(std::string(e.what()).find("without crossing the seam tree"), std::string::npos)
        << e.what();
  }
}

TEST(SeamTree, BadInput) {
  const Mask m = box_mask(16, 4, 11);
  SkeletonTree t;
  t.geom = m.geom;
  t.nodes = {{{8, 8, 8}, {}}};
  EXPECT_NO_THROW((void)seam_tree(m, t));
  EXPECT_THROW((void)seam_tree(m, t, {.curvature_weight = -1}), InputError);
  SkeletonTree outside = t;
  outside.nodes[0].voxel = {1, 1, 1};
  EXPECT_THROW((void)seam_tree(m, outside), InputError);
  EXPECT_THROW((void)seam_tree(Mask(m.geom, 0), t), InputError);
  SkeletonTree two;
  two.geom = m.geom;
  two.nodes = {{{6, 8, 8}, {0}}, {{10, 8, 8}, {0}}};
  two.branches = {straight_branch(0, 1, {6, 8, 8}, {10, 8, 8})};
  EXPECT_THROW((void)seam_tree(m, two, {.start_leaf = 5}), InputError);
  EXPECT_NO_THROW((void)seam_tree(m, two, {.start_leaf = 1}));
}
