// The skeleton tree (algorithms.md §3.4): voxelized pathlines and critical points merged by a
// modified Prim spanning tree into one voxel tree, cycles broken, short spurs pruned.
//
// Decisions (see skeleton_tree.h for the summary):
//  * A segment is voxelized by rounding its points, joining consecutive voxels by 26-connected
//    DDA lines and erasing loops (a voxel visited twice cuts out what lies between).  A point
//    outside the grid, or a voxel outside the mask, splits the segment; pieces of fewer than two
//    voxels are dropped.
//  * The tree is a voxel graph whose edges come from the attachments only (consecutive voxels of
//    a piece, connector lines), never from mere 26-adjacency.
//  * Attaching the item closest to the tree: its voxels within max(sqrt 3, join_distance) of the
//    tree "touch" it.  The untouched voxels form runs; a run bounded by touching voxels on both
//    sides would close a cycle and is dropped (so a segment whose two ends both lie on the tree is
//    skipped, and a pathline duplicating a tree part adds nothing); a run bounded on one side
//    hangs from the tree by a connector from its boundary voxel; an item touching nowhere hangs
//    by a connector t* -> s* (s* may be interior: the item then forms two branches).
//  * Connectors are straight 26-connected lines; where such a line leaves the mask, the shortest
//    26-connected path inside the mask is used; an item that the mask does not connect to the
//    tree is skipped.
#include "strata/skeleton/skeleton_tree.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>
#include <utility>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/volume/morphology.h"
#include "strata/volume/vec3.h"

namespace strata {

namespace {

using Path = std::vector<Index3>;

bool adjacent_or_equal(const Index3& a, const Index3& b) {
  return std::abs(a[0] - b[0]) <= 1 && std::abs(a[1] - b[1]) <= 1 && std::abs(a[2] - b[2]) <= 1;
}

/// The 26-connected DDA line from a to b, both included.
Path line26(const Index3& a, const Index3& b) {
  const Index3 d{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const std::int64_t n = std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])});
  Path out;
  out.reserve(static_cast<std::size_t>(n + 1));
  if (n == 0) {
    out.push_back(a);
    return out;
  }
  for (std::int64_t s = 0; s <= n; ++s) {
    Index3 p;
    for (int c = 0; c < 3; ++c)
      p[c] = a[c] + std::llround(static_cast<double>(d[c] * s) / static_cast<double>(n));
    out.push_back(p);
  }
  return out;
}

/// Rounds a continuous index to its voxel; false when it is not finite or outside the grid.
bool to_voxel(const Vec3& p, const Geometry& g, Index3& v) {
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(p[c])) return false;
    const double r = std::floor(p[c] + 0.5);
    if (r < 0 || r >= static_cast<double>(g.dims[c])) return false;
    v[c] = static_cast<std::int64_t>(r);
  }
  return true;
}

/// Appends `v` to `path`, erasing the loop when `v` was visited before.
void append_erasing_loops(Path& path, std::unordered_map<std::size_t, std::size_t>& pos,
                          const Geometry& g, const Index3& v) {
  const std::size_t key = g.linear(v[0], v[1], v[2]);
  if (auto it = pos.find(key); it != pos.end()) {
    const std::size_t keep = it->second + 1;
    for (std::size_t i = keep; i < path.size(); ++i)
      pos.erase(g.linear(path[i][0], path[i][1], path[i][2]));
    path.resize(keep);
    return;
  }
  pos.emplace(key, path.size());
  path.push_back(v);
}

/// The voxel pieces of one segment (split at points outside the grid and voxels outside the mask).
std::vector<Path> voxelize(const SkeletonSegment& seg, const Mask& mask) {
  const Geometry& g = mask.geom;
  // Runs of consecutive in-grid points, as voxel polylines.
  std::vector<Path> grid_runs;
  Path cur;
  std::unordered_map<std::size_t, std::size_t> pos;
  auto flush = [&] {
    if (!cur.empty()) grid_runs.push_back(std::move(cur));
    cur.clear();
    pos.clear();
  };
  for (const Vec3& p : seg.points) {
    Index3 v;
    if (!to_voxel(p, g, v)) {
      flush();
      continue;
    }
    if (cur.empty()) {
      append_erasing_loops(cur, pos, g, v);
      continue;
    }
    const Index3 last = cur.back();
    if (last == v) continue;
    const Path l = line26(last, v);
    for (std::size_t i = 1; i < l.size(); ++i) append_erasing_loops(cur, pos, g, l[i]);
  }
  flush();
  // Split at voxels outside the mask.
  std::vector<Path> out;
  for (const Path& r : grid_runs) {
    Path piece;
    for (const Index3& v : r) {
      if (inside(mask, v)) {
        piece.push_back(v);
      } else {
        if (piece.size() >= 2) out.push_back(std::move(piece));
        piece.clear();
      }
    }
    if (piece.size() >= 2) out.push_back(std::move(piece));
  }
  return out;
}

/// The growing tree: voxels with ids in insertion order and attachment edges.
struct VoxelGraph {
  const Geometry* g = nullptr;
  std::vector<Index3> voxels;
  std::vector<std::vector<int>> adj;
  std::unordered_map<std::size_t, int> id_of;

  int add(const Index3& v) {
    const std::size_t key = g->linear(v[0], v[1], v[2]);
    if (auto it = id_of.find(key); it != id_of.end()) return it->second;
    const int id = static_cast<int>(voxels.size());
    id_of.emplace(key, id);
    voxels.push_back(v);
    adj.emplace_back();
    return id;
  }
  int find(const Index3& v) const {
    auto it = id_of.find(g->linear(v[0], v[1], v[2]));
    return it == id_of.end() ? -1 : it->second;
  }
  void link(int a, int b) {
    if (a == b) return;
    if (std::find(adj[a].begin(), adj[a].end(), b) != adj[a].end()) return;
    adj[a].push_back(b);
    adj[b].push_back(a);
  }
  /// Adds a polyline, linking consecutive voxels.
  void add_path(const Path& p) {
    int prev = -1;
    for (const Index3& v : p) {
      const int id = add(v);
      if (prev >= 0) link(prev, id);
      prev = id;
    }
  }
};

/// Closest tree voxel to v (brute force; ties: the earliest added).
std::pair<int, std::int64_t> nearest_tree_voxel(const VoxelGraph& t, const Index3& v) {
  int best = -1;
  std::int64_t bd = std::numeric_limits<std::int64_t>::max();
  for (std::size_t i = 0; i < t.voxels.size(); ++i) {
    const std::int64_t d = dist2(t.voxels[i], v);
    if (d < bd) {
      bd = d;
      best = static_cast<int>(i);
    }
  }
  return {best, bd};
}

const Index3 kOffsets26[26] = {
    {-1, -1, -1}, {0, -1, -1}, {1, -1, -1}, {-1, 0, -1}, {0, 0, -1}, {1, 0, -1}, {-1, 1, -1},
    {0, 1, -1},   {1, 1, -1},  {-1, -1, 0}, {0, -1, 0},  {1, -1, 0}, {-1, 1, 0}, {0, 1, 0},
    {1, 1, 0},    {-1, 0, 0},  {1, 0, 0},   {-1, -1, 1}, {0, -1, 1}, {1, -1, 1}, {-1, 0, 1},
    {0, 0, 1},    {1, 0, 1},   {-1, 1, 1},  {0, 1, 1},   {1, 1, 1}};

/// Shortest 26-connected path inside the mask from `from` to any tree voxel (from first).
/// Empty when the mask does not connect them.
Path path_in_mask(const VoxelGraph& t, const Mask& mask, const Index3& from) {
  const Geometry& g = mask.geom;
  std::unordered_map<std::size_t, std::size_t> parent;  // voxel -> predecessor
  const std::size_t start = g.linear(from[0], from[1], from[2]);
  parent.emplace(start, start);
  std::deque<Index3> queue{from};
  while (!queue.empty()) {
    const Index3 v = queue.front();
    queue.pop_front();
    if (t.find(v) >= 0) {
      Path p;
      std::size_t key = g.linear(v[0], v[1], v[2]);
      while (true) {
        p.push_back(g.unlinear(key));
        const std::size_t up = parent.at(key);
        if (up == key) break;
        key = up;
      }
      return p;  // from `from` ... to the tree voxel
    }
    const std::size_t vk = g.linear(v[0], v[1], v[2]);
    for (const Index3& o : kOffsets26) {
      const Index3 w{v[0] + o[0], v[1] + o[1], v[2] + o[2]};
      if (!inside(mask, w)) continue;
      if (parent.emplace(g.linear(w[0], w[1], w[2]), vk).second) queue.push_back(w);
    }
  }
  return {};
}

/// Connects voxel `s` (not yet linked) to the tree: the straight line from its nearest tree voxel
/// when that stays in the mask, else the shortest path in the mask.  Returns the path from the
/// tree voxel to s (both included), empty when impossible.
Path connector(const VoxelGraph& t, const Mask& mask, const Index3& s) {
  const auto [tid, d] = nearest_tree_voxel(t, s);
  Path l = line26(t.voxels[tid], s);
  if (std::all_of(l.begin(), l.end(), [&](const Index3& v) { return inside(mask, v); })) return l;
  Path p = path_in_mask(t, mask, s);
  std::reverse(p.begin(), p.end());
  return p;
}

struct Item {
  Path voxels;
  std::int64_t best = std::numeric_limits<std::int64_t>::max();  ///< squared distance to the tree
  std::size_t seen = 0;  ///< tree voxels already accounted for in `best`
  bool done = false;
};

/// Attaches `item` to the tree (see the decisions at the top of the file).
void attach(VoxelGraph& t, const Mask& mask, const Path& item, double touch2) {
  std::vector<std::int64_t> d(item.size());
  for (std::size_t i = 0; i < item.size(); ++i) d[i] = nearest_tree_voxel(t, item[i]).second;
  std::vector<char> touch(item.size());
  for (std::size_t i = 0; i < item.size(); ++i) touch[i] = static_cast<double>(d[i]) <= touch2;
  const bool any_touch = std::find(touch.begin(), touch.end(), 1) != touch.end();
  if (!any_touch) {
    const std::size_t s =
        static_cast<std::size_t>(std::min_element(d.begin(), d.end()) - d.begin());
    Path c = connector(t, mask, item[s]);
    if (c.empty()) return;
    t.add_path(c);
    t.add_path(item);
    return;
  }
  // Runs of untouched voxels.
  std::vector<Path> hanging;  // runs bounded by the tree on one side, boundary voxel first
  std::size_t i = 0;
  while (i < item.size()) {
    if (touch[i]) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < item.size() && !touch[j]) ++j;
    const bool before = i > 0, after = j < item.size();
    if (before != after) {
      Path run(item.begin() + static_cast<std::ptrdiff_t>(i),
               item.begin() + static_cast<std::ptrdiff_t>(j));
      if (after) std::reverse(run.begin(), run.end());
      hanging.push_back(std::move(run));
    }
    i = j;
  }
  for (const Path& run : hanging) {
    Path c = connector(t, mask, run.front());
    if (c.empty()) continue;
    t.add_path(c);
    t.add_path(run);
  }
}

/// An undirected tree on voxel ids with alive flags (after cycle breaking).
struct TreeGraph {
  std::vector<Index3> voxels;
  std::vector<std::vector<int>> adj;  // sorted
  std::vector<char> alive;
  const Geometry* g = nullptr;

  int degree(int v) const { return static_cast<int>(adj[v].size()); }
  void remove(int v) {
    for (int w : adj[v]) adj[w].erase(std::find(adj[w].begin(), adj[w].end(), v));
    adj[v].clear();
    alive[v] = 0;
  }
};

struct RawBranch {
  std::vector<int> ids;  // node ... node
};

/// Maximal chains between voxels of degree != 2, in a deterministic order.
std::vector<RawBranch> chains(const TreeGraph& tg) {
  std::vector<int> nodes;
  for (std::size_t v = 0; v < tg.voxels.size(); ++v)
    if (tg.alive[v] && tg.degree(static_cast<int>(v)) != 2) nodes.push_back(static_cast<int>(v));
  std::sort(nodes.begin(), nodes.end(), [&](int a, int b) {
    const Index3 &x = tg.voxels[a], &y = tg.voxels[b];
    return tg.g->linear(x[0], x[1], x[2]) < tg.g->linear(y[0], y[1], y[2]);
  });
  std::vector<RawBranch> out;
  std::vector<char> is_node(tg.voxels.size(), 0);
  for (int n : nodes) is_node[n] = 1;
  // A branch is recorded from its first end in node order; the reverse walk is then skipped by
  // remembering the (last, before-last) pair.
  std::vector<std::pair<int, int>> done;  // (end node, neighbour towards the branch)
  for (int n : nodes) {
    std::vector<int> nb = tg.adj[n];
    std::sort(nb.begin(), nb.end(), [&](int a, int b) {
      const Index3 &x = tg.voxels[a], &y = tg.voxels[b];
      return tg.g->linear(x[0], x[1], x[2]) < tg.g->linear(y[0], y[1], y[2]);
    });
    for (int first : nb) {
      if (std::find(done.begin(), done.end(), std::make_pair(n, first)) != done.end()) continue;
      RawBranch b;
      b.ids = {n, first};
      int prev = n, cur = first;
      while (!is_node[cur]) {
        const int next = tg.adj[cur][0] == prev ? tg.adj[cur][1] : tg.adj[cur][0];
        prev = cur;
        cur = next;
        b.ids.push_back(cur);
      }
      done.emplace_back(cur, prev);
      out.push_back(std::move(b));
    }
  }
  return out;
}

Vec3 end_direction(const std::vector<Index3>& v, bool at_front) {
  const std::size_t n = v.size();
  const std::size_t k = std::min<std::size_t>(3, n - 1);
  const Index3& end = at_front ? v.front() : v.back();
  const Index3& in = at_front ? v[k] : v[n - 1 - k];
  Vec3 d{static_cast<double>(end[0] - in[0]), static_cast<double>(end[1] - in[1]),
         static_cast<double>(end[2] - in[2])};
  const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (len > 0)
    for (double& c : d) c /= len;
  return d;
}

/// The deepest object voxel (largest distance to the background; ties: lowest linear index).
Index3 deepest_voxel(const Mask& mask) {
  const Grid<float> sd = signed_distance(mask);
  std::size_t best = sd.size();
  for (std::size_t n = 0; n < sd.size(); ++n)
    if (mask.data[n] && (best == sd.size() || sd.data[n] < sd.data[best])) best = n;
  return mask.geom.unlinear(best);
}

bool voxel_less(const Index3& a, const Index3& b) {
  return std::tie(a[2], a[1], a[0]) < std::tie(b[2], b[1], b[0]);
}

}  // namespace

std::size_t SkeletonTree::leaves() const {
  return static_cast<std::size_t>(
      std::count_if(nodes.begin(), nodes.end(), [](const SkeletonNode& n) { return n.is_leaf(); }));
}

std::size_t SkeletonTree::forks() const {
  return static_cast<std::size_t>(
      std::count_if(nodes.begin(), nodes.end(), [](const SkeletonNode& n) { return n.is_fork(); }));
}

bool SkeletonTree::is_tree() const {
  if (nodes.empty() || nodes.size() != branches.size() + 1) return false;
  const int nn = static_cast<int>(nodes.size());
  std::vector<int> parent(nodes.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::size_t> degree(nodes.size(), 0);
  for (std::size_t bi = 0; bi < branches.size(); ++bi) {
    const SkeletonBranch& b = branches[bi];
    if (b.a < 0 || b.b < 0 || b.a >= nn || b.b >= nn || b.a == b.b) return false;
    if (b.voxels.size() < 2 || b.voxels.front() != nodes[b.a].voxel ||
        b.voxels.back() != nodes[b.b].voxel)
      return false;
    const auto has = [&](int node) {
      const auto& l = nodes[node].branches;
      return std::find(l.begin(), l.end(), static_cast<int>(bi)) != l.end();
    };
    if (!has(b.a) || !has(b.b)) return false;
    ++degree[b.a];
    ++degree[b.b];
    const int ra = root(b.a), rb = root(b.b);
    if (ra == rb) return false;  // a cycle
    parent[ra] = rb;
  }
  for (std::size_t n = 0; n < nodes.size(); ++n)
    if (nodes[n].branches.size() != degree[n]) return false;
  return true;  // n - 1 edges, no cycle: connected
}

std::vector<Index3> SkeletonTree::all_voxels() const {
  std::vector<Index3> out;
  for (const SkeletonBranch& b : branches) out.insert(out.end(), b.voxels.begin(), b.voxels.end());
  for (const SkeletonNode& n : nodes)
    if (n.branches.empty()) out.push_back(n.voxel);
  return out;
}

SkeletonTree build_skeleton_tree(const std::vector<SkeletonSegment>& segments,
                                 const std::vector<Vec3>& critical_points, const Mask& mask,
                                 const TreeOptions& opt) {
  const Geometry& g = mask.geom;
  if (mask.data.size() != g.voxel_count())
    throw InputError("skeleton tree", "mask data does not match its dimensions");
  if (std::all_of(mask.data.begin(), mask.data.end(), [](std::uint8_t v) { return v == 0; }))
    throw InputError("skeleton tree", "the mask is empty");

  SkeletonTree tree;
  tree.geom = g;

  std::vector<Path> pieces;
  for (const SkeletonSegment& s : segments)
    for (Path& p : voxelize(s, mask)) pieces.push_back(std::move(p));

  std::vector<Index3> crit;
  for (const Vec3& c : critical_points) {
    Index3 v;
    if (to_voxel(c, g, v) && inside(mask, v)) crit.push_back(v);
  }
  std::sort(crit.begin(), crit.end(), voxel_less);
  crit.erase(std::unique(crit.begin(), crit.end()), crit.end());

  if (pieces.empty()) {
    const Index3 deep = deepest_voxel(mask);
    Index3 at = deep;
    std::int64_t bd = std::numeric_limits<std::int64_t>::max();
    for (const Index3& c : crit)  // sorted: ties go to the first in (k, j, i) order
      if (dist2(c, deep) < bd) {
        bd = dist2(c, deep);
        at = c;
      }
    tree.nodes.push_back(SkeletonNode{at, {}});
    return tree;
  }

  // Canonical item order (independent of the input order): longest first, then by voxels.
  // A piece and its reverse are the same item: orient each so that its smaller end comes first.
  for (Path& p : pieces)
    if (voxel_less(p.back(), p.front())) std::reverse(p.begin(), p.end());
  std::sort(pieces.begin(), pieces.end(), [](const Path& a, const Path& b) {
    if (a.size() != b.size()) return a.size() > b.size();
    return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(), voxel_less);
  });
  std::vector<Item> items;
  for (Path& p : pieces) items.push_back(Item{std::move(p)});
  for (const Index3& c : crit) {
    bool on_segment = false;
    for (const Item& it : items)
      for (const Index3& v : it.voxels) on_segment = on_segment || adjacent_or_equal(v, c);
    if (!on_segment) items.push_back(Item{Path{c}});
  }

  VoxelGraph vg;
  vg.g = &g;
  vg.add_path(items[0].voxels);
  items[0].done = true;
  const double touch = std::max(std::sqrt(3.0), opt.join_distance);
  const double touch2 = touch * touch + 1e-9;

  while (true) {
    int pick = -1;
    for (std::size_t i = 0; i < items.size(); ++i) {
      Item& it = items[i];
      if (it.done) continue;
      for (; it.seen < vg.voxels.size(); ++it.seen)
        for (const Index3& v : it.voxels) it.best = std::min(it.best, dist2(v, vg.voxels[it.seen]));
      if (pick < 0 || it.best < items[pick].best) pick = static_cast<int>(i);
    }
    if (pick < 0) break;
    items[pick].done = true;
    attach(vg, mask, items[pick].voxels, touch2);
  }

  // Break cycles: BFS spanning tree from the start voxel, neighbours in id order.
  TreeGraph tg;
  tg.g = &g;
  tg.voxels = vg.voxels;
  tg.adj.assign(vg.voxels.size(), {});
  tg.alive.assign(vg.voxels.size(), 1);
  {
    std::vector<char> seen(vg.voxels.size(), 0);
    std::deque<int> q{0};
    seen[0] = 1;
    while (!q.empty()) {
      const int v = q.front();
      q.pop_front();
      std::vector<int> nb = vg.adj[v];
      std::sort(nb.begin(), nb.end());
      for (int w : nb)
        if (!seen[w]) {
          seen[w] = 1;
          tg.adj[v].push_back(w);
          tg.adj[w].push_back(v);
          q.push_back(w);
        }
    }
    for (std::size_t v = 0; v < seen.size(); ++v) tg.alive[v] = seen[v];  // all are reached
  }

  // Prune short leaf branches, the shortest first, one at a time, keeping at least one branch.
  // "Short" is absolute (min_spur_voxels) or relative to the depth at the fork.
  Grid<float> depth;
  float deepest = 0;
  if (opt.spur_depth_factor > 0 || opt.thin_branch_fraction > 0) {
    depth = depth_in(mask);
    for (const Index3& v : tg.voxels) deepest = std::max(deepest, depth(v[0], v[1], v[2]));
  }
  auto too_short = [&](const RawBranch& b, bool leaf_front) {
    const double removed = static_cast<double>(b.ids.size() - 1);
    if (removed < opt.min_spur_voxels) return true;
    const Index3& fork = tg.voxels[leaf_front ? b.ids.back() : b.ids.front()];
    if (opt.spur_depth_factor > 0 &&
        removed < opt.spur_depth_factor * depth(fork[0], fork[1], fork[2]))
      return true;
    if (opt.thin_branch_fraction > 0) {
      float thickest = 0;
      for (std::size_t k = 0; k + 1 < b.ids.size(); ++k) {
        const Index3& v = tg.voxels[leaf_front ? b.ids[k] : b.ids[b.ids.size() - 1 - k]];
        thickest = std::max(thickest, depth(v[0], v[1], v[2]));
      }
      if (thickest < opt.thin_branch_fraction * deepest) return true;
    }
    return false;
  };
  std::vector<RawBranch> raw = chains(tg);
  while (raw.size() > 1) {
    int victim = -1;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      const RawBranch& b = raw[i];
      const bool leaf_front = tg.degree(b.ids.front()) == 1;
      const bool leaf_back = tg.degree(b.ids.back()) == 1;
      if (leaf_front == leaf_back) continue;  // inner branch (or the whole tree)
      if (!too_short(b, leaf_front)) continue;
      if (victim < 0 || b.ids.size() < raw[victim].ids.size()) victim = static_cast<int>(i);
    }
    if (victim < 0) break;
    const RawBranch& b = raw[victim];
    const bool leaf_front = tg.degree(b.ids.front()) == 1;
    for (std::size_t k = 0; k + 1 < b.ids.size(); ++k)
      tg.remove(leaf_front ? b.ids[k] : b.ids[b.ids.size() - 1 - k]);
    raw = chains(tg);
  }

  // Nodes and branches.
  std::unordered_map<int, int> node_of;  // voxel id -> node index
  for (const RawBranch& b : raw)
    for (int end : {b.ids.front(), b.ids.back()})
      if (!node_of.count(end)) node_of.emplace(end, -1);
  std::vector<int> node_ids;
  for (const auto& [id, unused] : node_of) {
    (void)unused;
    node_ids.push_back(id);
  }
  std::sort(node_ids.begin(), node_ids.end(),
            [&](int a, int b) { return voxel_less(tg.voxels[a], tg.voxels[b]); });
  for (std::size_t n = 0; n < node_ids.size(); ++n) {
    node_of[node_ids[n]] = static_cast<int>(n);
    tree.nodes.push_back(SkeletonNode{tg.voxels[node_ids[n]], {}});
  }
  for (const RawBranch& rb : raw) {
    SkeletonBranch b;
    b.a = node_of.at(rb.ids.front());
    b.b = node_of.at(rb.ids.back());
    for (int id : rb.ids) b.voxels.push_back(tg.voxels[id]);
    b.dir_a = end_direction(b.voxels, true);
    b.dir_b = end_direction(b.voxels, false);
    const int bi = static_cast<int>(tree.branches.size());
    tree.nodes[b.a].branches.push_back(bi);
    tree.nodes[b.b].branches.push_back(bi);
    tree.branches.push_back(std::move(b));
  }
  return tree;
}

namespace {

void put_number(std::string& s, double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

void put_number(std::string& s, std::int64_t v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

void put_int_array(std::string& s, const char* type, const char* name,
                   const std::vector<std::int64_t>& values) {
  s += "        <DataArray type=\"";
  s += type;
  s += "\" Name=\"";
  s += name;
  s += "\" format=\"ascii\">\n         ";
  for (std::int64_t v : values) {
    s += ' ';
    put_number(s, v);
  }
  s += "\n        </DataArray>\n";
}

}  // namespace

void write_skeleton_vtp(const std::filesystem::path& path, const SkeletonTree& tree) {
  // Points: the nodes first, then each branch's interior voxels.
  std::vector<Index3> points;
  std::vector<std::int64_t> degree;
  for (const SkeletonNode& n : tree.nodes) {
    points.push_back(n.voxel);
    degree.push_back(static_cast<std::int64_t>(n.branches.size()));
  }
  std::vector<std::int64_t> line_conn, line_off;
  for (const SkeletonBranch& b : tree.branches) {
    line_conn.push_back(b.a);
    for (std::size_t i = 1; i + 1 < b.voxels.size(); ++i) {
      line_conn.push_back(static_cast<std::int64_t>(points.size()));
      points.push_back(b.voxels[i]);
      degree.push_back(2);
    }
    line_conn.push_back(b.b);
    line_off.push_back(static_cast<std::int64_t>(line_conn.size()));
  }
  std::vector<std::int64_t> vert_conn, vert_off;
  for (std::size_t n = 0; n < tree.nodes.size(); ++n) {
    vert_conn.push_back(static_cast<std::int64_t>(n));
    vert_off.push_back(static_cast<std::int64_t>(n + 1));
  }

  std::string s;
  s += "<?xml version=\"1.0\"?>\n";
  s += "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
       "header_type=\"UInt64\">\n";
  s += "  <PolyData>\n";
  s += "    <Piece NumberOfPoints=\"";
  put_number(s, static_cast<std::int64_t>(points.size()));
  s += "\" NumberOfVerts=\"";
  put_number(s, static_cast<std::int64_t>(tree.nodes.size()));
  s += "\" NumberOfLines=\"";
  put_number(s, static_cast<std::int64_t>(tree.branches.size()));
  s += "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  s += "      <PointData Scalars=\"node_degree\">\n";
  put_int_array(s, "Int32", "node_degree", degree);
  s += "      </PointData>\n";
  s += "      <Points>\n";
  s += "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" "
       "format=\"ascii\">\n";
  for (const Index3& p : points) {
    const Vec3 w = tree.geom.index_to_world(
        {static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])});
    s += "         ";
    for (double c : w) {
      s += ' ';
      put_number(s, c);
    }
    s += '\n';
  }
  s += "        </DataArray>\n";
  s += "      </Points>\n";
  s += "      <Verts>\n";
  put_int_array(s, "Int64", "connectivity", vert_conn);
  put_int_array(s, "Int64", "offsets", vert_off);
  s += "      </Verts>\n";
  s += "      <Lines>\n";
  put_int_array(s, "Int64", "connectivity", line_conn);
  put_int_array(s, "Int64", "offsets", line_off);
  s += "      </Lines>\n";
  s += "    </Piece>\n";
  s += "  </PolyData>\n";
  s += "</VTKFile>\n";
  write_text_atomically(path, s);
}

}  // namespace strata
