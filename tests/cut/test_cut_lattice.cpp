// The cut geometry (§3.2, Fig. 6: the two-cursor march) and the cut mass-spring lattice (§3.3):
// skeletons and seam trees built by hand on phantom masks (seam_tree() is not used here).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <unordered_set>

#include "strata/cut/cut_geometry.h"
#include "strata/cut/spring_lattice.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/phantom.h"
#include "support/support.h"

using namespace strata;
using strata::test::phantom_mask;

namespace {

Vec3 as_vec(const Index3& v) {
  return {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
}

bool inside(const Mask& m, const Index3& v) { return m.at_or(v[0], v[1], v[2], 0) != 0; }

bool on_outer_surface(const Mask& m, const Index3& v) {
  if (!inside(m, v)) return false;
  for (int ax = 0; ax < 3; ++ax)
    for (int s : {-1, 1}) {
      Index3 w = v;
      w[ax] += s;
      if (!inside(m, w)) return true;
    }
  return false;
}

std::int64_t cheb(const Index3& a, const Index3& b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

/// A hand-built cut case: mask, skeleton tree, seam tree.
struct Case {
  Mask mask;
  SkeletonTree skeleton;
  SeamTree seam;
  std::int64_t c = 0;           ///< axis voxel coordinate (x = y = c)
  std::int64_t z0 = 0, z1 = 0;  ///< skeleton ends (cylinder)
};

/// Capped cylinder, axis along z through (c, c): one skeleton branch on the axis from z0 to z1,
/// the seam on the outer surface at angle 0 (the +x side, row y = c) from z0 - 2 to z1 + 2 (so
/// the two polylines differ in length and the march ends with a fan at both ends).
Case cylinder_case(int size) {
  nlohmann::json facts;
  Case k;
  k.mask = phantom_mask(PhantomKind::cylinder, size, &facts);
  const double cc = facts["layers"][0]["center"][0].get<double>();
  k.c = static_cast<std::int64_t>(std::floor(cc));
  std::int64_t zlo = -1, zhi = -1;
  for (std::int64_t z = 0; z < k.mask.dims()[2]; ++z)
    if (k.mask(k.c, k.c, z)) {
      if (zlo < 0) zlo = z;
      zhi = z;
    }
  k.z0 = zlo + 4;
  k.z1 = zhi - 4;
  auto seam_voxel = [&](std::int64_t z) {
    std::int64_t x = k.c;
    while (k.mask.at_or(x + 1, k.c, z, 0)) ++x;
    return Index3{x, k.c, z};
  };
  k.skeleton.geom = k.mask.geom;
  k.skeleton.nodes = {{{k.c, k.c, k.z0}, {0}}, {{k.c, k.c, k.z1}, {0}}};
  SkeletonBranch br;
  br.a = 0;
  br.b = 1;
  for (std::int64_t z = k.z0; z <= k.z1; ++z) br.voxels.push_back({k.c, k.c, z});
  br.dir_a = {0, 0, -1};
  br.dir_b = {0, 0, 1};
  k.skeleton.branches = {br};
  SeamTree::Path path;
  path.a = 0;
  path.b = 1;
  for (std::int64_t z = k.z0 - 2; z <= k.z1 + 2; ++z) path.voxels.push_back(seam_voxel(z));
  k.seam.nodes = {path.voxels.front(), path.voxels.back()};
  k.seam.paths = {path};
  return k;
}

/// Sphere, single-node skeleton at the centre voxel, seam along the meridian in the plane y = c
/// on the +x side, from the top pole to the bottom pole: the outer-surface voxels of that slice
/// (object voxels with a background 4-neighbour in the slice) with x >= c, ordered by angle.
Case sphere_case(int size) {
  nlohmann::json facts;
  Case k;
  k.mask = phantom_mask(PhantomKind::sphere, size, &facts);
  const double cc = facts["layers"][0]["center"][0].get<double>();
  k.c = static_cast<std::int64_t>(std::floor(cc));
  const std::int64_t c = k.c;
  std::vector<std::pair<double, Index3>> chain;
  for (std::int64_t z = 0; z < k.mask.dims()[2]; ++z)
    for (std::int64_t x = c; x < k.mask.dims()[0]; ++x) {
      if (!k.mask(x, c, z)) continue;
      const bool boundary = !k.mask.at_or(x + 1, c, z, 0) || !k.mask.at_or(x - 1, c, z, 0) ||
                            !k.mask.at_or(x, c, z + 1, 0) || !k.mask.at_or(x, c, z - 1, 0);
      if (boundary)
        chain.push_back(
            {std::atan2(static_cast<double>(x - c), static_cast<double>(z - c)), Index3{x, c, z}});
    }
  std::sort(chain.begin(), chain.end());
  k.skeleton.geom = k.mask.geom;
  k.skeleton.nodes = {{{c, c, c}, {}}};
  SeamTree::Path path;
  path.a = 0;
  path.b = 1;
  for (const auto& [angle, v] : chain) path.voxels.push_back(v);
  k.seam.nodes = {path.voxels.front(), path.voxels.back()};
  k.seam.paths = {path};
  k.seam.single_node = true;
  return k;
}

/// A closed 8-connected digital circle in the plane through `centre` spanned by axes u and v.
std::vector<Index3> digital_circle(const Index3& centre, int u, int v, double rho) {
  std::vector<Index3> loop;
  const int n = static_cast<int>(std::ceil(64 * rho));
  for (int s = 0; s < n; ++s) {
    const double t = 2 * std::numbers::pi * (s + 0.5) / n;
    Index3 p = centre;
    p[u] += static_cast<std::int64_t>(std::lround(rho * std::cos(t)));
    p[v] += static_cast<std::int64_t>(std::lround(rho * std::sin(t)));
    if (loop.empty() || loop.back() != p) loop.push_back(p);
  }
  while (loop.size() > 1 && loop.back() == loop.front()) loop.pop_back();
  return loop;
}

std::uint64_t key(std::int32_t a, std::int32_t b) {
  return (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
         static_cast<std::uint32_t>(std::max(a, b));
}

std::unordered_set<std::uint64_t> kept_set(const SpringLattice& L) {
  std::unordered_set<std::uint64_t> s;
  s.reserve(L.springs.size() * 2);
  for (const auto& sp : L.springs) s.insert(key(sp[0], sp[1]));
  return s;
}

/// How many springs of the closed loop are removed.  Checks that the loop is a simple closed
/// chain of lattice springs inside the object.
int removed_on_loop(const SpringLattice& L, const std::unordered_set<std::uint64_t>& kept,
                    const std::vector<Index3>& loop) {
  EXPECT_GE(loop.size(), 4u);
  EXPECT_EQ(std::set<Index3>(loop.begin(), loop.end()).size(), loop.size()) << "not simple";
  int removed = 0;
  for (std::size_t n = 0; n < loop.size(); ++n) {
    const Index3& a = loop[n];
    const Index3& b = loop[(n + 1) % loop.size()];
    EXPECT_EQ(cheb(a, b), 1);
    const int nonzero = (a[0] != b[0]) + (a[1] != b[1]) + (a[2] != b[2]);
    EXPECT_LE(nonzero, 2) << "not an 18-neighbourhood spring";
    const std::int32_t ma = L.mass_of_voxel[L.geom.linear(a[0], a[1], a[2])];
    const std::int32_t mb = L.mass_of_voxel[L.geom.linear(b[0], b[1], b[2])];
    EXPECT_GE(ma, 0);
    EXPECT_GE(mb, 0);
    if (ma < 0 || mb < 0) continue;
    if (!kept.count(key(ma, mb))) ++removed;
  }
  return removed;
}

/// 18-neighbour pairs inside the mask, counted over all 18 offsets (each pair twice).
std::size_t count_pairs(const Mask& m) {
  std::size_t twice = 0;
  const Index3 d = m.dims();
  for (std::int64_t z = 0; z < d[2]; ++z)
    for (std::int64_t y = 0; y < d[1]; ++y)
      for (std::int64_t x = 0; x < d[0]; ++x) {
        if (!m(x, y, z)) continue;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int nz = (dx != 0) + (dy != 0) + (dz != 0);
              if (nz == 0 || nz == 3) continue;
              if (m.at_or(x + dx, y + dy, z + dz, 0)) ++twice;
            }
      }
  return twice / 2;
}

/// Edges of the triangle set: how often each undirected edge occurs, and whether every edge used
/// twice is used in opposite directions (consistent winding).
struct EdgeStats {
  std::size_t boundary = 0, interior = 0, over = 0;
  bool consistent = true;
};
EdgeStats edge_stats(const CutGeometry& cut) {
  std::map<std::pair<int, int>, std::vector<bool>> e;  // undirected -> list of "forward?"
  for (const auto& t : cut.triangles)
    for (int s = 0; s < 3; ++s) {
      const int a = t[s], b = t[(s + 1) % 3];
      e[{std::min(a, b), std::max(a, b)}].push_back(a < b);
    }
  EdgeStats st;
  for (const auto& [edge, dirs] : e) {
    if (dirs.size() == 1) ++st.boundary;
    if (dirs.size() == 2) {
      ++st.interior;
      if (dirs[0] == dirs[1]) st.consistent = false;
    }
    if (dirs.size() > 2) ++st.over;
  }
  return st;
}

SkeletonTree line_skeleton(const std::vector<Index3>& voxels) {
  SkeletonTree t;
  t.geom.dims = {16, 16, 16};
  t.nodes = {{voxels.front(), {0}}, {voxels.back(), {0}}};
  SkeletonBranch br;
  br.a = 0;
  br.b = 1;
  br.voxels = voxels;
  t.branches = {br};
  return t;
}

SeamTree line_seam(const std::vector<Index3>& voxels) {
  SeamTree s;
  s.nodes = {voxels.front(), voxels.back()};
  s.paths = {{0, 1, voxels}};
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Cut geometry

TEST(CutGeometry, CylinderStripOneTrianglePerMove) {
  const Case k = cylinder_case(48);
  const auto& kv = k.skeleton.branches[0].voxels;
  const auto& sv = k.seam.paths[0].voxels;
  for (const Index3& v : sv) ASSERT_TRUE(on_outer_surface(k.mask, v));
  ASSERT_GT(sv.size(), kv.size());
  const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
  EXPECT_EQ(cut.triangles.size(), (kv.size() - 1) + (sv.size() - 1));
  EXPECT_EQ(cut.triangle_branch.size(), cut.triangles.size());
  for (int b : cut.triangle_branch) EXPECT_EQ(b, 0);
  // Shared vertices: one per skeleton voxel and one per seam voxel.
  EXPECT_EQ(cut.vertices.size(), kv.size() + sv.size());
  ASSERT_EQ(cut.vertex_on_seam.size(), cut.vertices.size());
  const std::set<Index3> ks(kv.begin(), kv.end()), ss(sv.begin(), sv.end());
  for (const auto& t : cut.triangles) {
    int seam_vertices = 0;
    for (int c = 0; c < 3; ++c) {
      const Vec3& p = cut.vertices[t[c]];
      const Index3 v{std::lround(p[0]), std::lround(p[1]), std::lround(p[2])};
      if (cut.vertex_on_seam[t[c]]) {
        EXPECT_TRUE(ss.count(v));
        ++seam_vertices;
      } else {
        EXPECT_TRUE(ks.count(v));
      }
    }
    EXPECT_TRUE(seam_vertices == 1 || seam_vertices == 2);
  }
  // A strip: a disc whose boundary is both polylines plus the two end rungs, wound consistently.
  const EdgeStats st = edge_stats(cut);
  EXPECT_EQ(st.over, 0u);
  EXPECT_EQ(st.boundary, (kv.size() - 1) + (sv.size() - 1) + 2);
  EXPECT_TRUE(st.consistent);
}

TEST(CutGeometry, TieMovesTheSeamCursor) {
  // Both moves give squared distance 5: the seam cursor moves first.
  const CutGeometry cut =
      cut_geometry(line_skeleton({{0, 0, 0}, {0, 0, 1}}), line_seam({{2, 0, 0}, {2, 0, 1}}));
  ASSERT_EQ(cut.triangles.size(), 2u);
  const auto& t = cut.triangles[0];
  EXPECT_EQ(cut.vertex_on_seam[t[0]] + cut.vertex_on_seam[t[1]] + cut.vertex_on_seam[t[2]], 2);
  EXPECT_EQ(cut.vertices[t[0]], (Vec3{2, 0, 0}));
  EXPECT_EQ(cut.vertices[t[1]], (Vec3{2, 0, 1}));
  EXPECT_EQ(cut.vertices[t[2]], (Vec3{0, 0, 0}));
}

TEST(CutGeometry, ShorterDistanceMovesAndFanFinishes) {
  // Seam move: |(4,0,0)-(0,0,0)|^2 = 16; skeleton move: |(0,0,1)-(3,0,0)|^2 = 10: the skeleton
  // cursor moves first.
  const CutGeometry cut = cut_geometry(line_skeleton({{0, 0, 0}, {0, 0, 1}, {0, 0, 2}}),
                                       line_seam({{3, 0, 0}, {4, 0, 0}, {5, 0, 0}, {6, 0, 0}}));
  ASSERT_EQ(cut.triangles.size(), 2u + 3u);
  const auto& t0 = cut.triangles[0];
  EXPECT_EQ(cut.vertex_on_seam[t0[0]] + cut.vertex_on_seam[t0[1]] + cut.vertex_on_seam[t0[2]], 1);
  // The skeleton cursor finishes first (distances keep favouring it); the seam's remaining moves
  // are a fan around the skeleton's end voxel.
  const auto& last = cut.triangles.back();
  EXPECT_EQ(cut.vertices[last[2]], (Vec3{0, 0, 2}));
  EXPECT_EQ(cut.vertices[last[1]], (Vec3{6, 0, 0}));
  const EdgeStats st = edge_stats(cut);
  EXPECT_TRUE(st.consistent);
  EXPECT_EQ(st.boundary, 2u + 3u + 2u);
}

TEST(CutGeometry, DegenerateTrianglesSkipped) {
  // Skeleton and seam start on one line: the collinear moves give no triangle.
  const CutGeometry cut = cut_geometry(line_skeleton({{0, 0, 0}, {0, 0, 1}}),
                                       line_seam({{0, 0, 2}, {0, 0, 3}, {1, 0, 3}}));
  ASSERT_EQ(cut.triangles.size(), 1u);
  const auto& t = cut.triangles[0];
  EXPECT_EQ(cut.vertices[t[0]], (Vec3{0, 0, 3}));
  EXPECT_EQ(cut.vertices[t[1]], (Vec3{1, 0, 3}));
  EXPECT_EQ(cut.vertices[t[2]], (Vec3{0, 0, 1}));
}

TEST(CutGeometry, SingleNodeFan) {
  const Case k = sphere_case(48);
  const auto& sv = k.seam.paths[0].voxels;
  for (std::size_t n = 0; n < sv.size(); ++n) {
    ASSERT_TRUE(on_outer_surface(k.mask, sv[n]));
    if (n + 1 < sv.size()) {
      ASSERT_EQ(cheb(sv[n], sv[n + 1]), 1) << n;
    }
  }
  const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
  EXPECT_EQ(cut.triangles.size(), sv.size() - 1);
  EXPECT_EQ(cut.vertices.size(), sv.size() + 1);
  const Vec3 node = as_vec(k.skeleton.nodes[0].voxel);
  for (std::size_t t = 0; t < cut.triangles.size(); ++t) {
    EXPECT_EQ(cut.triangle_branch[t], -1);
    EXPECT_EQ(cut.vertices[cut.triangles[t][2]], node);
    EXPECT_FALSE(cut.vertex_on_seam[cut.triangles[t][2]]);
  }
  EXPECT_TRUE(edge_stats(cut).consistent);
}

TEST(CutGeometry, MismatchedSeamThrows) {
  SeamTree seam = line_seam({{2, 0, 0}, {2, 0, 1}});
  seam.paths.push_back(seam.paths[0]);
  EXPECT_THROW(cut_geometry(line_skeleton({{0, 0, 0}, {0, 0, 1}}), seam), InputError);
}

TEST(CutGeometry, PlyIsParsableAndAtomic) {
  const Case k = cylinder_case(48);
  const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
  test::ScratchDir dir;
  const auto path = dir / "cut.ply";
  write_cut_ply(path, cut);
  std::istringstream in(test::read_file(path));
  std::string line;
  std::size_t nv = 0, nf = 0;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "ply");
  while (std::getline(in, line) && line != "end_header") {
    std::sscanf(line.c_str(), "element vertex %zu", &nv);
    std::sscanf(line.c_str(), "element face %zu", &nf);
  }
  EXPECT_EQ(line, "end_header");
  EXPECT_EQ(nv, cut.vertices.size());
  EXPECT_EQ(nf, cut.triangles.size());
  for (std::size_t n = 0; n < nv; ++n) {
    ASSERT_TRUE(std::getline(in, line));
    std::istringstream ls(line);
    double x, y, z;
    int s;
    ASSERT_TRUE(ls >> x >> y >> z >> s) << line;
    const Vec3 w = cut.geom.index_to_world(cut.vertices[n]);
    EXPECT_DOUBLE_EQ(x, w[0]);
    EXPECT_DOUBLE_EQ(y, w[1]);
    EXPECT_DOUBLE_EQ(z, w[2]);
  }
  for (std::size_t n = 0; n < nf; ++n) {
    ASSERT_TRUE(std::getline(in, line));
    std::istringstream ls(line);
    int cnt, a, b, c, br;
    ASSERT_TRUE(ls >> cnt >> a >> b >> c >> br) << line;
    EXPECT_EQ(cnt, 3);
    EXPECT_EQ((std::array<int, 3>{a, b, c}), cut.triangles[n]);
  }
  EXPECT_FALSE(std::getline(in, line) && !line.empty());
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u) << "temporary file left behind";
}

// ---------------------------------------------------------------------------------------------
// Segment-triangle predicate

TEST(SegmentCrossesTriangle, InteriorMissAndSides) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};  // plane z = 0, normal +z
  EXPECT_TRUE(segment_crosses_triangle({0.5, 0.5, -1}, {0.5, 0.5, 1}, a, b, c));
  EXPECT_TRUE(segment_crosses_triangle({0.5, 0.5, 1}, {0.5, 0.5, -1}, a, b, c));
  EXPECT_TRUE(segment_crosses_triangle({0, 0, -1}, {1, 1, 1}, a, b, c));  // slanted
  EXPECT_FALSE(segment_crosses_triangle({3, 3, -1}, {3, 3, 1}, a, b, c));
  EXPECT_FALSE(segment_crosses_triangle({1.5, 1.5, -1}, {1.5, 1.5, 1}, a, b, c));  // past edge
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, 1}, {0.5, 0.5, 2}, a, b, c));   // one side
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, -2}, {0.5, 0.5, -1}, a, b, c));
  // Slanted segment whose endpoints are on opposite sides but whose plane point is outside.
  EXPECT_FALSE(segment_crosses_triangle({0, 0, -1}, {4, 4, 1}, a, b, c));
}

TEST(SegmentCrossesTriangle, SharedEdgeAndVertexLeaveNoGap) {
  // Two triangles of one strip, wound the same way (both normals +z).
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0}, d{2, 2, 0};
  auto t1 = [&](const Vec3& p, const Vec3& q) { return segment_crosses_triangle(p, q, a, b, c); };
  auto t2 = [&](const Vec3& p, const Vec3& q) { return segment_crosses_triangle(p, q, b, d, c); };
  // Through the shared edge b-c.
  EXPECT_TRUE(t1({1, 1, -1}, {1, 1, 1}) || t2({1, 1, -1}, {1, 1, 1}));
  EXPECT_TRUE(t1({1, 1, 1}, {1, 1, -1}) || t2({1, 1, 1}, {1, 1, -1}));
  // Through the shared vertex c, slanted.
  EXPECT_TRUE(t1({0, 1, -1}, {0, 3, 1}) || t2({0, 1, -1}, {0, 3, 1}));
  // Through the boundary edge a-b (closed triangle).
  EXPECT_TRUE(t1({1, 0, -1}, {1, 0, 1}));
  EXPECT_FALSE(t2({1, 0, -1}, {1, 0, 1}));
}

TEST(SegmentCrossesTriangle, EndpointOnPlaneCountsPositive) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};
  EXPECT_TRUE(segment_crosses_triangle({0.5, 0.5, 0}, {0.5, 0.5, -1}, a, b, c));
  EXPECT_TRUE(segment_crosses_triangle({0.5, 0.5, -1}, {0.5, 0.5, 0}, a, b, c));
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, 0}, {0.5, 0.5, 1}, a, b, c));
  // Flipping the winding flips which side is positive.
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, 0}, {0.5, 0.5, -1}, a, c, b));
  EXPECT_TRUE(segment_crosses_triangle({0.5, 0.5, 0}, {0.5, 0.5, 1}, a, c, b));
  // On the plane but outside the triangle.
  EXPECT_FALSE(segment_crosses_triangle({3, 3, 0}, {3, 3, -1}, a, b, c));
  // On a vertex of the triangle.
  EXPECT_TRUE(segment_crosses_triangle({0, 0, 0}, {0, 0, -1}, a, b, c));
}

TEST(SegmentCrossesTriangle, InPlaneAndDegenerate) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, 0}, {1, 0.5, 0}, a, b, c));
  EXPECT_FALSE(segment_crosses_triangle({-1, 0.5, 0}, {3, 0.5, 0}, a, b, c));
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, -1}, {0.5, 0.5, 1}, a, b, {4, 0, 0}));
  EXPECT_FALSE(segment_crosses_triangle({0.5, 0.5, -1}, {0.5, 0.5, 1}, a, a, c));
}

TEST(SegmentCrossesTriangle, AgreesWithParametricReferenceAwayFromTies) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> u(-6, 6);
  auto pt = [&] { return Vec3{u(rng) * 0.5, u(rng) * 0.5, u(rng) * 0.5}; };
  int compared = 0, crossing = 0;
  for (int it = 0; it < 200000; ++it) {
    const Vec3 p = pt(), q = pt(), a = pt(), b = pt(), c = pt();
    const Vec3 ab{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ac{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const Vec3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
                 ab[0] * ac[1] - ab[1] * ac[0]};
    auto side = [&](const Vec3& x) {
      return n[0] * (x[0] - a[0]) + n[1] * (x[1] - a[1]) + n[2] * (x[2] - a[2]);
    };
    const double sp = side(p), sq = side(q);
    const double nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    if (nn == 0 || sp == 0 || sq == 0) continue;  // ties are covered by the tests above
    bool ref = false;
    if ((sp < 0) != (sq < 0)) {
      const double t = sp / (sp - sq);
      const Vec3 x{p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])};
      // Barycentric coordinates by sub-triangle normals.
      auto bary = [&](const Vec3& o, const Vec3& e) {
        const Vec3 oe{e[0] - o[0], e[1] - o[1], e[2] - o[2]},
            ox{x[0] - o[0], x[1] - o[1], x[2] - o[2]};
        const Vec3 m{oe[1] * ox[2] - oe[2] * ox[1], oe[2] * ox[0] - oe[0] * ox[2],
                     oe[0] * ox[1] - oe[1] * ox[0]};
        return (m[0] * n[0] + m[1] * n[1] + m[2] * n[2]) / nn;
      };
      const double w0 = bary(a, b), w1 = bary(b, c), w2 = bary(c, a);
      if (std::min({std::abs(w0), std::abs(w1), std::abs(w2)}) < 1e-9) continue;
      ref = w0 > 0 && w1 > 0 && w2 > 0;
    }
    ++compared;
    crossing += ref;
    ASSERT_EQ(segment_crosses_triangle(p, q, a, b, c), ref) << it;
  }
  EXPECT_GT(compared, 100000);
  EXPECT_GT(crossing, 1000);
}

// ---------------------------------------------------------------------------------------------
// Cut lattice

TEST(SpringLattice, OffsetsAreHalfThe18Neighbourhood) {
  const auto& offs = spring_offsets();
  std::set<Index3> all;
  for (const Index3& o : offs) {
    const int nz = (o[0] != 0) + (o[1] != 0) + (o[2] != 0);
    EXPECT_TRUE(nz == 1 || nz == 2);
    const std::int64_t lead = o[0] != 0 ? o[0] : (o[1] != 0 ? o[1] : o[2]);
    EXPECT_EQ(lead, 1);
    all.insert(o);
    all.insert({-o[0], -o[1], -o[2]});
  }
  EXPECT_EQ(all.size(), 18u);
}

TEST(SpringLattice, UncutLatticeCountsAndComponents) {
  const Mask m = phantom_mask(PhantomKind::cylinder, 40);
  const SpringLattice L = cut_lattice(m, CutGeometry{});
  std::size_t inside_count = 0;
  for (auto v : m.data) inside_count += v != 0;
  EXPECT_EQ(L.masses.size(), inside_count);
  EXPECT_EQ(L.springs_total, count_pairs(m));
  EXPECT_EQ(L.springs.size(), L.springs_total);
  EXPECT_EQ(L.springs_cut, 0u);
  for (std::size_t n = 1; n < L.masses.size(); ++n)
    EXPECT_LT(m.geom.linear(L.masses[n - 1][0], L.masses[n - 1][1], L.masses[n - 1][2]),
              m.geom.linear(L.masses[n][0], L.masses[n][1], L.masses[n][2]));
  for (const auto& s : L.springs) {
    ASSERT_LT(s[0], s[1]);
    const int nz = (L.masses[s[0]][0] != L.masses[s[1]][0]) +
                   (L.masses[s[0]][1] != L.masses[s[1]][1]) +
                   (L.masses[s[0]][2] != L.masses[s[1]][2]);
    ASSERT_TRUE(nz == 1 || nz == 2);
    ASSERT_EQ(cheb(L.masses[s[0]], L.masses[s[1]]), 1);
  }
  int count = 0;
  const auto comp = lattice_components(L, &count);
  EXPECT_EQ(count, 1);
  EXPECT_EQ(comp.size(), L.masses.size());
}

TEST(SpringLattice, ComponentsOfTwoBlobs) {
  Geometry g;
  g.dims = {8, 4, 4};
  Mask m(g, 0);
  m(0, 0, 0) = m(1, 0, 0) = m(1, 1, 0) = 1;  // one blob
  m(5, 2, 2) = m(6, 3, 3) = 1;               // corner neighbours only: not 18-adjacent
  m(7, 0, 0) = 1;
  const SpringLattice L = cut_lattice(m, CutGeometry{});
  int count = 0;
  const auto comp = lattice_components(L, &count);
  EXPECT_EQ(count, 4);
  EXPECT_EQ(comp, (std::vector<std::int32_t>{0, 0, 1, 0, 2, 3}));  // scan order: (0,0,0),
  // (1,0,0), (7,0,0), (1,1,0), (5,2,2), (6,3,3)
}

TEST(SpringLattice, CylinderLoopsAroundTheAxisAreCutOnce) {
  const Case k = cylinder_case(48);
  const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
  const SpringLattice L = cut_lattice(k.mask, cut);
  const auto kept = kept_set(L);
  const std::int64_t mid = (k.z0 + k.z1) / 2;
  for (std::int64_t z : {k.z0 + 1, mid, k.z1 - 1})
    for (double rho : {3.0, 6.0, 9.0}) {
      const auto loop = digital_circle({k.c, k.c, z}, 0, 1, rho);
      EXPECT_EQ(removed_on_loop(L, kept, loop), 1) << "z " << z << " rho " << rho;
    }
  // Loops that do not go around the axis: one crossing the sheet twice, one missing it.
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c + 6, k.c, mid}, 0, 1, 2.0)), 2);
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c - 6, k.c, mid}, 0, 1, 2.0)), 0);
  // A loop lying in the sheet's plane is not cut.
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c + 6, k.c, mid}, 0, 2, 3.0)), 0);
  // A loop around the axis below the skeleton's lower end is not cut.
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c, k.c, k.z0 - 3}, 0, 1, 3.0)), 0);
}

TEST(SpringLattice, SphereSingleNodeLoops) {
  const Case k = sphere_case(48);
  const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
  const SpringLattice L = cut_lattice(k.mask, cut);
  const auto kept = kept_set(L);
  // The cut is the half disc x >= c in the plane y = c; its straight edge is the z axis through
  // the centre.  Horizontal circles around that axis cross it once.
  for (std::int64_t dz : {-6, 0, 6})
    for (double rho : {3.0, 6.0, 9.0})
      EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c, k.c, k.c + dz}, 0, 1, rho)), 1)
          << "dz " << dz << " rho " << rho;
  // Small circles that do not go around: away from the sheet, in its plane, or through it twice.
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c - 8, k.c, k.c}, 0, 1, 3.0)), 0);
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c + 8, k.c, k.c}, 0, 2, 3.0)), 0);
  EXPECT_EQ(removed_on_loop(L, kept, digital_circle({k.c + 8, k.c, k.c}, 0, 1, 3.0)), 2);
}

TEST(SpringLattice, CutLatticeStaysConnected) {
  for (const Case& k : {cylinder_case(48), sphere_case(48)}) {
    const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
    const SpringLattice L = cut_lattice(k.mask, cut);
    EXPECT_GT(L.springs_cut, 0u);
    EXPECT_EQ(L.springs_total, count_pairs(k.mask));
    EXPECT_EQ(L.springs.size() + L.springs_cut, L.springs_total);
    int count = 0;
    lattice_components(L, &count);
    EXPECT_EQ(count, 1);
  }
}

TEST(SpringLattice, BucketsMatchBruteForce) {
  for (const Case& k : {cylinder_case(48), sphere_case(48)}) {
    const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
    const SpringLattice L = cut_lattice(k.mask, cut);
    const SpringLattice full = cut_lattice(k.mask, CutGeometry{});
    const auto kept = kept_set(L);
    std::size_t brute_cut = 0;
    for (const auto& s : full.springs) {
      const Vec3 p = as_vec(full.masses[s[0]]), q = as_vec(full.masses[s[1]]);
      bool crosses = false;
      for (const auto& t : cut.triangles)
        if (segment_crosses_triangle(p, q, cut.vertices[t[0]], cut.vertices[t[1]],
                                     cut.vertices[t[2]])) {
          crosses = true;
          break;
        }
      brute_cut += crosses;
      EXPECT_EQ(kept.count(key(s[0], s[1])) == 0, crosses);
    }
    EXPECT_EQ(L.springs_cut, brute_cut);
  }
}

TEST(SpringLattice, Deterministic) {
  const Case k = cylinder_case(48);
  const CutGeometry c1 = cut_geometry(k.skeleton, k.seam), c2 = cut_geometry(k.skeleton, k.seam);
  EXPECT_EQ(c1.vertices, c2.vertices);
  EXPECT_EQ(c1.triangles, c2.triangles);
  EXPECT_EQ(c1.vertex_on_seam, c2.vertex_on_seam);
  const SpringLattice a = cut_lattice(k.mask, c1), b = cut_lattice(k.mask, c2);
  EXPECT_EQ(a.springs, b.springs);
  EXPECT_EQ(a.masses, b.masses);
  EXPECT_EQ(a.mass_of_voxel, b.mass_of_voxel);
  EXPECT_EQ(a.springs_cut, b.springs_cut);
}

TEST(SpringLattice, TimingCylinder128) {
  const Case k = cylinder_case(128);
  const CutGeometry cut = cut_geometry(k.skeleton, k.seam);
  const auto t0 = std::chrono::steady_clock::now();
  const SpringLattice L = cut_lattice(k.mask, cut);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("cut_lattice cylinder 128: %zu masses, %zu springs, %zu cut, %zu triangles: %.3f s\n",
              L.masses.size(), L.springs_total, L.springs_cut, cut.triangles.size(), s);
  EXPECT_GT(L.springs_cut, 0u);
  int count = 0;
  lattice_components(L, &count);
  EXPECT_EQ(count, 1);
}
