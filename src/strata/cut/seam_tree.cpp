// The seam tree (paper §3.2, "Seam-node placement" and "Seam-tree generation").
//
// Seam nodes.  The skeleton tree is walked breadth-first from the start leaf (opt.start_leaf, else
// the first leaf in node order; node 0 when the tree has no leaf).  Each skeleton node gets one
// seam node, an outer-surface voxel *visible* from it: the straight segment from the skeleton
// node's voxel centre to the candidate's centre, sampled every 0.25 voxel (rounded to voxels),
// stays inside the object.  "Previous seam node" is the seam node of the BFS parent.
//  * Leaf: march from the leaf voxel along the branch's outward end direction in 0.25-voxel steps
//    until the rounded position leaves the object (or the grid); the last sample inside (within
//    0.25 voxel of the boundary crossing) is the exit point e.  Candidates are the visible
//    outer-surface voxels within opt.leaf_radius (2.5) of e.  The first (start) leaf takes the one
//    nearest to e.  The other leaves take the one minimizing |s - e| + opt.leaf_previous_weight
//    (0.25) * |s - previous|: the exit point dominates, the previous seam node only breaks
//    near-ties toward a shorter seam (the paper's "connectivity with the previous seam-node"). When
//    no candidate within the radius is visible, every surface voxel is a candidate (same score).
//  * Fork and any other non-leaf node: the visible surface voxel minimizing
//    |s - node| + opt.fork_previous_weight (0.5) * |s - previous| (just |s - node| for a start
//    node without previous); see SeamOptions for why not 1.
//  * Single-node skeleton (no branch): s1 = the visible surface voxel nearest to the node; s2 =
//    the leaf rule applied to the ray from the node in the direction away from s1 (so the two
//    lie across from each other).
//  * Seam nodes are distinct: a candidate already taken is skipped (the next best is used).
//  All seam nodes are placed before any path is traced.
//
// Seam paths.  One Dijkstra shortest path per skeleton branch, in BFS order (from the parent's
// seam node to the child's), over the 26-connected graph of outer-surface voxels with edge weight
//
//     w(p, q) = |p - q| * (1 + alpha * flatness(q) + beta * visibility(q) + gamma * away(q)),
//
// alpha = opt.curvature_weight, beta = opt.visibility_weight (defaults 1, 1); gamma =
// opt.side_weight and away = (1 - cos) / 2 of the voxel's direction from the centroid against
// opt.side, the user's preferred seam side (0 without one).  The first two terms are in
// [0, 1], precomputed for every surface voxel:
//  * flatness: f = the fraction of object voxels among the voxels of the digital ball of radius
//    3 around the surface voxel (123 voxels; outside the grid is background), where outer-surface
//    voxels count one half (they straddle the boundary, so an axis-aligned or diagonal plane
//    gives f ~ 0.5 exactly instead of the 0.62 that the centre layer would add).  f ~ 0.5 is
//    flat, f > 0.5 concave (a crease), f < 0.5 convex (an edge, a tip).
//    flatness = 1 - min(1, |f - 0.5| / 0.25): 1 on a plane, 0 on a box edge (f ~ 0.25) or in a
//    right-angled crease (f ~ 0.75).  High curvature is cheap, so seams follow edges and creases.
//  * visibility (openness): the fraction of the 26 directions d in {-1,0,1}^3 \ {0} whose ray
//    from the voxel, stepping v + t d (t = 1, 2, ...: exact voxel centres), meets no object voxel
//    before it leaves the object's bounding box (or the grid, or 2x the object's size).  A voxel
//    on a plane sees 9/26, on a convex edge 15/26, in a crease fewer: exposed voxels are dear.
// A voxel used by an earlier path is blocked, and so is every seam node other than the path's own
// two ends (so a seam node never lies inside another path and the seam tree stays isomorphic to
// the skeleton tree).  Ties: the priority queue orders by (distance, voxel linear index), a node
// is relaxed only by a strictly shorter distance, candidates are sorted by (score, linear index):
// the result is deterministic.
#include "strata/cut/seam_tree.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <queue>
#include <string>
#include <utility>

#include "strata/util/error.h"
#include "strata/volume/vec3.h"

namespace strata {

namespace {

constexpr double kStep = 0.25;  // sampling step for visibility segments and leaf marching

Vec3 as_vec(const Index3& v) {
  return {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
}

Index3 round3(const Vec3& p) {
  return {std::llround(p[0]), std::llround(p[1]), std::llround(p[2])};
}

bool is_surface(const Mask& m, const Index3& v) {
  if (!inside(m, v)) return false;
  static constexpr int off[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                    {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  for (const auto& o : off)
    if (!m.at_or(v[0] + o[0], v[1] + o[1], v[2] + o[2], 0)) return true;
  return false;
}

/// The straight segment from a's centre to b's centre stays in the object.
bool visible(const Mask& m, const Vec3& a, const Index3& b) {
  const Vec3 bb = as_vec(b);
  const double len = dist(a, bb);
  const int n = std::max(1, static_cast<int>(std::ceil(len / kStep)));
  for (int s = 0; s <= n; ++s) {
    const double t = static_cast<double>(s) / n;
    const Vec3 p{a[0] + t * (bb[0] - a[0]), a[1] + t * (bb[1] - a[1]), a[2] + t * (bb[2] - a[2])};
    if (!inside(m, round3(p))) return false;
  }
  return true;
}

/// The first point (0.25-voxel steps) on the ray from `from` along unit `dir` outside the object.
Vec3 exit_point(const Mask& m, const Vec3& from, const Vec3& dir) {
  const Index3& d = m.dims();
  const double limit =
      2.0 * std::sqrt(static_cast<double>(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
  Vec3 last = from;
  for (double t = 0; t <= limit; t += kStep) {
    const Vec3 p{from[0] + t * dir[0], from[1] + t * dir[1], from[2] + t * dir[2]};
    if (!inside(m, round3(p))) return last;
    last = p;
  }
  return last;  // unreachable for a finite grid
}

std::string str(const Index3& v) {
  std::string r(1, '(');
  for (int c = 0; c < 3; ++c) {
    if (c) r += ',';
    r += std::to_string(v[c]);
  }
  r += ')';
  return r;
}

struct Surface {
  const Mask* mask = nullptr;
  std::vector<std::size_t> lin;  // linear index of surface voxel id (ascending)
  std::vector<Index3> vox;       // voxel of id
  std::vector<std::int32_t> id;  // grid -> id, -1 off the surface
  std::vector<char> taken;       // seam node already placed here

  std::int32_t id_of(const Index3& v) const {
    if (!mask->geom.contains(v[0], v[1], v[2])) return -1;
    return id[mask->geom.linear(v[0], v[1], v[2])];
  }
};

Surface make_surface(const Mask& outer) {
  Surface s;
  s.mask = &outer;
  s.id.assign(outer.size(), -1);
  const Index3& d = outer.dims();
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i)
        if (is_surface(outer, {i, j, k})) {
          const std::size_t n = outer.geom.linear(i, j, k);
          s.id[n] = static_cast<std::int32_t>(s.vox.size());
          s.lin.push_back(n);
          s.vox.push_back({i, j, k});
        }
  s.taken.assign(s.vox.size(), 0);
  return s;
}

/// The visible untaken surface voxel with the smallest score among `ids` (ties: linear index,
/// which is the id order); -1 if none.
std::int32_t best_visible(const Surface& s, const Vec3& eye, std::vector<std::int32_t> ids,
                          const std::function<double(const Vec3&)>& score) {
  std::vector<std::pair<double, std::int32_t>> c;
  c.reserve(ids.size());
  for (std::int32_t i : ids)
    if (!s.taken[i]) c.push_back({score(as_vec(s.vox[i])), i});
  std::sort(c.begin(), c.end());
  for (const auto& [sc, i] : c)
    if (visible(*s.mask, eye, s.vox[i])) return i;
  return -1;
}

std::vector<std::int32_t> all_ids(const Surface& s) {
  std::vector<std::int32_t> ids(s.vox.size());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<std::int32_t>(i);
  return ids;
}

std::vector<std::int32_t> ids_near(const Surface& s, const Vec3& p, double r) {
  std::vector<std::int32_t> ids;
  const auto lo = [&](double x) { return static_cast<std::int64_t>(std::floor(x - r)); };
  const auto hi = [&](double x) { return static_cast<std::int64_t>(std::ceil(x + r)); };
  for (std::int64_t k = lo(p[2]); k <= hi(p[2]); ++k)
    for (std::int64_t j = lo(p[1]); j <= hi(p[1]); ++j)
      for (std::int64_t i = lo(p[0]); i <= hi(p[0]); ++i) {
        const std::int32_t id = s.id_of({i, j, k});
        if (id >= 0 && dist(as_vec({i, j, k}), p) <= r) ids.push_back(id);
      }
  std::sort(ids.begin(), ids.end());
  return ids;
}

/// Leaf rule: the exit point of the ray, then the best visible candidate near it (else anywhere).
std::int32_t place_by_ray(const Surface& s, const Vec3& eye, const Vec3& dir, const Vec3* prev,
                          const SeamOptions& opt) {
  const Vec3 e = exit_point(*s.mask, eye, dir);
  const auto score = [&](const Vec3& v) {
    return dist(v, e) + (prev ? opt.leaf_previous_weight * dist(v, *prev) : 0.0);
  };
  std::int32_t best = best_visible(s, eye, ids_near(s, e, opt.leaf_radius), score);
  if (best < 0) best = best_visible(s, eye, all_ids(s), score);
  return best;
}

// ---- penalties -----------------------------------------------------------------------------

struct BallOffsets {
  std::vector<Index3> off;
  BallOffsets() {
    for (int k = -3; k <= 3; ++k)
      for (int j = -3; j <= 3; ++j)
        for (int i = -3; i <= 3; ++i)
          if (i * i + j * j + k * k <= 9) off.push_back({i, j, k});
  }
};

double flatness_at(const Mask& m, const Index3& v, const std::vector<std::uint8_t>* surf) {
  static const BallOffsets ball;
  double f = 0;
  for (const auto& o : ball.off) {
    const Index3 q{v[0] + o[0], v[1] + o[1], v[2] + o[2]};
    if (!inside(m, q)) continue;
    const bool on_surface = surf ? (*surf)[m.geom.linear(q[0], q[1], q[2])] != 0 : is_surface(m, q);
    f += on_surface ? 0.5 : 1.0;
  }
  f /= static_cast<double>(ball.off.size());
  return 1.0 - std::min(1.0, std::abs(f - 0.5) / 0.25);
}

struct Box {
  Index3 lo{}, hi{};
};

Box object_box(const Mask& m) {
  const Index3& d = m.dims();
  Box b{{d[0], d[1], d[2]}, {-1, -1, -1}};
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i)
        if (m(i, j, k)) {
          b.lo = {std::min(b.lo[0], i), std::min(b.lo[1], j), std::min(b.lo[2], k)};
          b.hi = {std::max(b.hi[0], i), std::max(b.hi[1], j), std::max(b.hi[2], k)};
        }
  return b;
}

double visibility_at(const Mask& m, const Index3& v, const Box& box) {
  const std::int64_t size =
      std::max({box.hi[0] - box.lo[0], box.hi[1] - box.lo[1], box.hi[2] - box.lo[2]}) + 1;
  int open = 0;
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (!di && !dj && !dk) continue;
        bool blocked = false;
        for (std::int64_t t = 1; t <= 2 * size; ++t) {
          const Index3 q{v[0] + t * di, v[1] + t * dj, v[2] + t * dk};
          if (q[0] < box.lo[0] || q[1] < box.lo[1] || q[2] < box.lo[2] || q[0] > box.hi[0] ||
              q[1] > box.hi[1] || q[2] > box.hi[2])
            break;
          if (m(q[0], q[1], q[2])) {
            blocked = true;
            break;
          }
        }
        if (!blocked) ++open;
      }
  return open / 26.0;
}

// ---- Dijkstra --------------------------------------------------------------------------------

std::vector<Index3> shortest_path(const Surface& s, const std::vector<double>& factor,
                                  const std::vector<char>& blocked, std::int32_t from,
                                  std::int32_t to) {
  const std::size_t n = s.vox.size();
  std::vector<double> d(n, std::numeric_limits<double>::infinity());
  std::vector<std::int32_t> pred(n, -1);
  using Item = std::pair<double, std::int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  d[from] = 0;
  q.push({0.0, from});
  static const double step_len[4] = {0, 1, std::sqrt(2.0), std::sqrt(3.0)};
  while (!q.empty()) {
    const auto [du, u] = q.top();
    q.pop();
    if (du > d[u]) continue;
    if (u == to) break;
    const Index3& p = s.vox[u];
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          if (!di && !dj && !dk) continue;
          const std::int32_t v = s.id_of({p[0] + di, p[1] + dj, p[2] + dk});
          if (v < 0 || (blocked[v] && v != to)) continue;
          const double nd = du + step_len[std::abs(di) + std::abs(dj) + std::abs(dk)] * factor[v];
          if (nd < d[v]) {
            d[v] = nd;
            pred[v] = u;
            q.push({nd, v});
          }
        }
  }
  std::vector<Index3> path;
  if (!std::isfinite(d[to])) return path;
  for (std::int32_t v = to; v >= 0; v = pred[v]) path.push_back(s.vox[v]);
  std::reverse(path.begin(), path.end());
  return path;
}

double path_length(const std::vector<Index3>& p) {
  double len = 0;
  for (std::size_t i = 1; i < p.size(); ++i) len += dist(as_vec(p[i - 1]), as_vec(p[i]));
  return len;
}

}  // namespace

Mask outer_surface(const Mask& outer) {
  Mask s(outer.geom, 0);
  const Index3& d = outer.dims();
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i)
        if (is_surface(outer, {i, j, k})) s(i, j, k) = 1;
  return s;
}

double surface_flatness(const Mask& outer, const Index3& v) {
  return flatness_at(outer, v, nullptr);
}

double surface_visibility(const Mask& outer, const Index3& v) {
  return visibility_at(outer, v, object_box(outer));
}

SeamTree seam_tree(const Mask& outer, const SkeletonTree& skeleton, const SeamOptions& opt) {
  const std::string subject = "seam tree";
  if (opt.curvature_weight < 0 || opt.visibility_weight < 0 ||
      !std::isfinite(opt.curvature_weight) || !std::isfinite(opt.visibility_weight))
    throw InputError(subject, "curvature and visibility weights must be finite and >= 0");
  if (!(opt.leaf_radius >= 0) || !(opt.leaf_previous_weight >= 0))
    throw InputError(subject, "leaf radius and leaf previous weight must be >= 0");
  if (skeleton.nodes.empty()) throw InputError(subject, "the skeleton tree has no node");
  const double side_len =
      std::sqrt(opt.side[0] * opt.side[0] + opt.side[1] * opt.side[1] + opt.side[2] * opt.side[2]);
  if (!std::isfinite(side_len) || !(opt.side_weight >= 0) || !std::isfinite(opt.side_weight))
    throw InputError(subject, "the seam side must be a finite direction, its weight >= 0");
  Surface s = make_surface(outer);
  if (s.vox.empty()) throw InputError(subject, "the outer mask is empty");
  // The seam side: (1 - cos) / 2 of each surface voxel's direction from the centroid, 0 on the
  // preferred side, 1 opposite (0 everywhere without a preference).
  std::vector<double> away(s.vox.size(), 0.0);
  double radius = 0;  // the object's: mean distance of its surface from the centroid, voxels
  if (side_len > 0 && opt.side_weight > 0) {
    Vec3 c0{0, 0, 0};
    for (const Index3& v : s.vox)
      for (int a = 0; a < 3; ++a) c0[a] += static_cast<double>(v[a]) / double(s.vox.size());
    // Angles in physical units: a CT's thick slices would skew them in voxels.
    const Vec3& sp = outer.geom.spacing;
    for (std::size_t i = 0; i < s.vox.size(); ++i) {
      const Vec3 v = as_vec(s.vox[i]);
      const Vec3 d{(v[0] - c0[0]) * sp[0], (v[1] - c0[1]) * sp[1], (v[2] - c0[2]) * sp[2]};
      const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      radius += std::sqrt((v[0] - c0[0]) * (v[0] - c0[0]) + (v[1] - c0[1]) * (v[1] - c0[1]) +
                          (v[2] - c0[2]) * (v[2] - c0[2])) /
                double(s.vox.size());
      const double cosine =
          l > 0 ? (d[0] * opt.side[0] + d[1] * opt.side[1] + d[2] * opt.side[2]) / (l * side_len)
                : 0.0;
      away[i] = 0.5 * (1 - cosine);
    }
  }
  const auto away_at = [&](const Vec3& v) {
    const std::int32_t id = s.id_of(round3(v));
    return id >= 0 ? away[std::size_t(id)] : 0.0;
  };
  const int nn = static_cast<int>(skeleton.nodes.size());
  for (const auto& nd : skeleton.nodes)
    if (!inside(outer, nd.voxel))
      throw InputError(subject, "skeleton node " + str(nd.voxel) + " lies outside the object");
  for (const auto& br : skeleton.branches)
    if (br.a < 0 || br.b < 0 || br.a >= nn || br.b >= nn)
      throw InputError(subject, "a skeleton branch names a node that does not exist");

  SeamTree out;
  const auto take = [&](std::int32_t id, const std::string& what) {
    if (id < 0) throw InputError(subject, "cannot place the seam node of " + what);
    s.taken[id] = 1;
    return s.vox[id];
  };

  std::vector<int> branch_order;  // BFS order
  std::vector<std::pair<std::int32_t, std::int32_t>> ends;
  if (skeleton.branches.empty()) {
    const SkeletonNode& nd = skeleton.nodes[0];
    const Vec3 c = as_vec(nd.voxel);
    // With a seam side the poles go on its equator (the surface voxels whose direction from the
    // centroid is perpendicular to it), so that the seam between them can take that side.
    const std::int32_t s1 = best_visible(s, c, all_ids(s), [&](const Vec3& v) {
      return dist(v, c) +
             (radius > 0 ? opt.side_weight * radius * std::abs(1 - 2 * away_at(v)) : 0.0);
    });
    const Index3 v1 = take(s1, "the single skeleton node " + str(nd.voxel));
    Vec3 dir{c[0] - static_cast<double>(v1[0]), c[1] - static_cast<double>(v1[1]),
             c[2] - static_cast<double>(v1[2])};
    const double l = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    if (l > 0)
      for (auto& x : dir) x /= l;
    else
      dir = {1, 0, 0};
    const Index3 v2 = take(place_by_ray(s, c, dir, nullptr, opt),
                           "the single skeleton node " + str(nd.voxel) + " (second node)");
    out.nodes = {v1, v2};
    out.single_node = true;
    ends.push_back({s1, s.id_of(v2)});
  } else {
    int start = opt.start_leaf;
    if (start >= 0) {
      if (start >= nn || !skeleton.nodes[start].is_leaf())
        throw InputError(subject, "start leaf " + std::to_string(start) + " is not a leaf");
    } else {
      start = 0;
      for (int i = 0; i < nn; ++i)
        if (skeleton.nodes[i].is_leaf()) {
          start = i;
          break;
        }
    }
    out.nodes.assign(nn, Index3{});
    std::vector<std::int32_t> seam_id(nn, -1);
    std::vector<int> parent(nn, -1);
    std::vector<char> seen(nn, 0);
    std::deque<int> queue{start};
    seen[start] = 1;
    while (!queue.empty()) {
      const int u = queue.front();
      queue.pop_front();
      const SkeletonNode& nd = skeleton.nodes[u];
      const Vec3 c = as_vec(nd.voxel);
      const Vec3* prev = nullptr;
      Vec3 pv{};
      if (parent[u] >= 0) {
        pv = as_vec(out.nodes[parent[u]]);
        prev = &pv;
      }
      std::int32_t id = -1;
      if (nd.is_leaf()) {
        const SkeletonBranch& br = skeleton.branches[nd.branches[0]];
        const Vec3 dir = br.a == u ? br.dir_a : br.dir_b;
        const double l = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
        if (l > 1e-9) id = place_by_ray(s, c, {dir[0] / l, dir[1] / l, dir[2] / l}, prev, opt);
      }
      if (id < 0)  // fork, other inner node, or a leaf without a direction
        id = best_visible(s, c, all_ids(s), [&](const Vec3& v) {
          return dist(v, c) + (prev ? opt.fork_previous_weight * dist(v, *prev) : 0.0) +
                 opt.side_weight * radius * away_at(v);
        });
      out.nodes[u] = take(id, "skeleton node " + std::to_string(u) + " " + str(nd.voxel));
      seam_id[u] = id;
      for (int b : nd.branches) {
        const SkeletonBranch& br = skeleton.branches[b];
        const int v = br.a == u ? br.b : br.a;
        if (seen[v]) continue;
        seen[v] = 1;
        parent[v] = u;
        branch_order.push_back(b);
        queue.push_back(v);
      }
    }
    for (int i = 0; i < nn; ++i)
      if (!seen[i])
        throw InputError(subject, "the skeleton tree is not connected (node " + std::to_string(i) +
                                      " is not reached)");
    if (branch_order.size() != skeleton.branches.size())
      throw InputError(subject, "the skeleton tree has a cycle");
    for (int b : branch_order) {
      const SkeletonBranch& br = skeleton.branches[b];
      const bool down = parent[br.b] == br.a;  // BFS goes a -> b
      ends.push_back(down ? std::pair{seam_id[br.a], seam_id[br.b]}
                          : std::pair{seam_id[br.b], seam_id[br.a]});
    }
  }

  // Penalty factors, for the surface voxels only.
  std::vector<double> factor(s.vox.size(), 1.0);
  for (std::size_t i = 0; i < s.vox.size(); ++i) factor[i] += opt.side_weight * away[i];
  if (opt.curvature_weight > 0 || opt.visibility_weight > 0) {
    Mask surf(outer.geom, 0);
    for (std::size_t n : s.lin) surf.data[n] = 1;
    const Box box = object_box(outer);
    for (std::size_t i = 0; i < s.vox.size(); ++i) {
      double f = factor[i];
      if (opt.curvature_weight > 0)
        f += opt.curvature_weight * flatness_at(outer, s.vox[i], &surf.data);
      if (opt.visibility_weight > 0)
        f += opt.visibility_weight * visibility_at(outer, s.vox[i], box);
      factor[i] = f;
    }
  }

  // Seam nodes block every path except those that end there; path voxels block later paths.
  std::vector<char> blocked(s.vox.size(), 0);
  for (std::size_t i = 0; i < s.vox.size(); ++i) blocked[i] = s.taken[i];
  const auto connect = [&](std::int32_t from, std::int32_t to) {
    std::vector<char> b = blocked;  // the two ends are open
    b[from] = 0;
    b[to] = 0;
    std::vector<Index3> p = shortest_path(s, factor, b, from, to);
    if (p.empty())
      throw InputError(subject, "cannot connect seam nodes " + str(s.vox[from]) + " and " +
                                    str(s.vox[to]) +
                                    " without crossing the seam tree (the outer surface is too "
                                    "narrow there; try a larger --skeleton-open for a simpler "
                                    "skeleton tree, or a larger --close for a smoother surface)");
    for (const auto& v : p) blocked[s.id_of(v)] = 1;
    return p;
  };

  if (out.single_node) {
    out.paths.push_back({0, 1, connect(ends[0].first, ends[0].second)});
  } else {
    out.paths.resize(skeleton.branches.size());
    for (std::size_t i = 0; i < branch_order.size(); ++i) {
      const int b = branch_order[i];
      const SkeletonBranch& br = skeleton.branches[b];
      std::vector<Index3> p = connect(ends[i].first, ends[i].second);
      if (p.front() != out.nodes[br.a]) std::reverse(p.begin(), p.end());
      out.paths[b] = {br.a, br.b, std::move(p)};
    }
  }
  for (const auto& p : out.paths) out.length += path_length(p.voxels);
  return out;
}

bool seam_is_isomorphic(const SeamTree& seam, const SkeletonTree& skeleton, const Mask& outer,
                        std::string* why) {
  const auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (skeleton.branches.empty()) {
    if (!seam.single_node) return fail("a skeleton without branch needs a single-node seam tree");
    if (seam.nodes.size() != 2 || seam.paths.size() != 1)
      return fail("a single-node seam tree has two nodes and one path");
    if (seam.paths[0].a != 0 || seam.paths[0].b != 1)
      return fail("the single path must join seam nodes 0 and 1");
  } else {
    if (seam.single_node) return fail("single_node set for a skeleton with branches");
    if (seam.nodes.size() != skeleton.nodes.size())
      return fail("seam nodes: " + std::to_string(seam.nodes.size()) +
                  ", skeleton nodes: " + std::to_string(skeleton.nodes.size()));
    if (seam.paths.size() != skeleton.branches.size())
      return fail("seam paths: " + std::to_string(seam.paths.size()) +
                  ", skeleton branches: " + std::to_string(skeleton.branches.size()));
    for (std::size_t i = 0; i < seam.paths.size(); ++i)
      if (seam.paths[i].a != skeleton.branches[i].a || seam.paths[i].b != skeleton.branches[i].b)
        return fail("path " + std::to_string(i) + " does not join the ends of branch " +
                    std::to_string(i));
  }
  for (std::size_t i = 0; i < seam.nodes.size(); ++i) {
    if (!is_surface(outer, seam.nodes[i]))
      return fail("seam node " + std::to_string(i) + " " + str(seam.nodes[i]) +
                  " is not on the outer surface");
    for (std::size_t j = 0; j < i; ++j)
      if (seam.nodes[i] == seam.nodes[j])
        return fail("seam nodes " + std::to_string(j) + " and " + std::to_string(i) + " coincide");
  }
  const auto node_of = [&](const Index3& v) {
    for (std::size_t i = 0; i < seam.nodes.size(); ++i)
      if (seam.nodes[i] == v) return static_cast<int>(i);
    return -1;
  };
  std::vector<int> owner(outer.size(), -1);  // the path using an inner (non-end) voxel
  for (std::size_t pi = 0; pi < seam.paths.size(); ++pi) {
    const auto& p = seam.paths[pi];
    const std::string name = "path " + std::to_string(pi);
    if (p.a < 0 || p.b < 0 || p.a >= static_cast<int>(seam.nodes.size()) ||
        p.b >= static_cast<int>(seam.nodes.size()))
      return fail(name + " names a seam node that does not exist");
    if (p.voxels.size() < 2) return fail(name + " has fewer than two voxels");
    if (p.voxels.front() != seam.nodes[p.a] || p.voxels.back() != seam.nodes[p.b])
      return fail(name + " does not start and end at its seam nodes");
    for (std::size_t k = 0; k < p.voxels.size(); ++k) {
      const Index3& v = p.voxels[k];
      if (!is_surface(outer, v))
        return fail(name + " voxel " + str(v) + " is not on the outer surface");
      if (k > 0) {
        const Index3& u = p.voxels[k - 1];
        const std::int64_t cheb =
            std::max({std::abs(u[0] - v[0]), std::abs(u[1] - v[1]), std::abs(u[2] - v[2])});
        if (cheb != 1) return fail(name + " is not 26-connected at " + str(v));
      }
      const bool end = k == 0 || k + 1 == p.voxels.size();
      if (end) continue;
      if (node_of(v) >= 0) return fail(name + " passes through seam node " + str(v));
      int& o = owner[outer.geom.linear(v[0], v[1], v[2])];
      if (o >= 0) return fail(name + " reuses voxel " + str(v) + " of path " + std::to_string(o));
      o = static_cast<int>(pi);
    }
  }
  return true;
}

}  // namespace strata
