// Step 3 (§3.3) for seam trees with forks: the outer surface cut open along the whole tree is a
// disc whose boundary is the Euler tour of the tree; the tour goes onto the unit square's
// perimeter.  See boundary_uv.h for the method and the orientation argument.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "strata/param/boundary_uv_detail.h"
#include "strata/util/error.h"
#include "strata/volume/vec3.h"

namespace strata::uv_detail {

namespace {

/// A point of the square's perimeter, counter-clockwise from (0, 0), t in [0, 4).
std::array<double, 2> perimeter(double t) {
  if (t < 1) return {t, 0};
  if (t < 2) return {1, t - 1};
  if (t < 3) return {3 - t, 1};
  return {0, 4 - t};
}

/// The tangent frame of a seam node: outward normal (away from the centroid of the object voxels
/// within radius 3) and two tangents; positions are index coordinates scaled by the spacing (a
/// positive scaling keeps every orientation).
struct NodeFrame {
  Vec3 centre, n, e1, e2;
  double angle(const Vec3& p) const {
    const Vec3 d = sub(p, centre);
    return std::atan2(dot(d, e2), dot(d, e1));
  }
};

struct Visit {
  std::int32_t surf = -1;  ///< surface voxel
  std::array<double, 2> uv{};
};

/// A walk along one side of one path (the tour is a sequence of them).
struct Traversal {
  int path = -1;
  int side = 0;                      ///< 0: A (nodes[a] -> nodes[b]), 1: B (back)
  int from_node = -1, to_node = -1;  ///< seam node indices
  int arrive = -1;                   ///< path the tour arrived at from_node by
  std::size_t first_visit = 0;       ///< index of its first visit (the node visit at from_node)
};

}  // namespace

BoundaryUv tree_uv(const Mask& outer, const Cut& cut, const BoundaryUvOptions& opt) {
  const SeamTree& seam = cut.seam;
  const SpringLattice& lat = cut.lattice;
  const Geometry& g = outer.geom;
  auto pos = [&](const Index3& v) -> Vec3 {
    return {static_cast<double>(v[0]) * g.spacing[0], static_cast<double>(v[1]) * g.spacing[1],
            static_cast<double>(v[2]) * g.spacing[2]};
  };

  BoundaryUv r;
  SurfaceIndex surf = index_surface(outer);
  const std::vector<std::int32_t>& surf_of_voxel = surf.of_voxel;
  r.voxels = std::move(surf.voxels);  // surf.at() reads of_voxel only
  const std::size_t N = r.voxels.size();
  auto surf_at = [&](const Index3& v) { return surf.at(v); };
  auto mass_at = [&](const Index3& v) -> std::int32_t {
    return g.contains(v[0], v[1], v[2]) ? lat.mass_of_voxel[g.linear(v[0], v[1], v[2])] : -1;
  };

  // Seam voxels: node (index into seam.nodes) or (path, position) inside a path.
  const std::size_t P = seam.paths.size();
  std::vector<std::int32_t> node_of_surf(N, -1), path_of_surf(N, -1), pos_of_surf(N, -1);
  std::vector<std::vector<int>> node_paths(seam.nodes.size());
  for (std::size_t i = 0; i < seam.nodes.size(); ++i) {
    const std::int32_t s = surf_at(seam.nodes[i]);
    if (s < 0) throw InputError("boundary uv", "a seam node is not on the outer surface");
    node_of_surf[static_cast<std::size_t>(s)] = static_cast<std::int32_t>(i);
  }
  for (std::size_t p = 0; p < P; ++p) {
    const auto& path = seam.paths[p];
    if (path.voxels.size() < 2 || path.a < 0 || path.b < 0 ||
        static_cast<std::size_t>(path.a) >= seam.nodes.size() ||
        static_cast<std::size_t>(path.b) >= seam.nodes.size() ||
        path.voxels.front() != seam.nodes[static_cast<std::size_t>(path.a)] ||
        path.voxels.back() != seam.nodes[static_cast<std::size_t>(path.b)])
      throw InputError("boundary uv",
                       "seam path " + std::to_string(p) + " does not join its nodes");
    node_paths[static_cast<std::size_t>(path.a)].push_back(static_cast<int>(p));
    node_paths[static_cast<std::size_t>(path.b)].push_back(static_cast<int>(p));
    for (std::size_t k = 1; k + 1 < path.voxels.size(); ++k) {
      const std::int32_t s = surf_at(path.voxels[k]);
      if (s < 0) throw InputError("boundary uv", "a seam voxel is not on the outer surface");
      const auto su = static_cast<std::size_t>(s);
      if (path_of_surf[su] >= 0 || node_of_surf[su] >= 0)
        throw InputError("boundary uv", "two seam paths share a voxel");
      path_of_surf[su] = static_cast<std::int32_t>(p);
      pos_of_surf[su] = static_cast<std::int32_t>(k);
    }
  }

  // Frames at the nodes, and the angle of each incident path (its voxel 3 steps from the node).
  std::vector<NodeFrame> frame(seam.nodes.size());
  for (std::size_t i = 0; i < seam.nodes.size(); ++i) {
    const Index3& c = seam.nodes[i];
    Vec3 sum{0, 0, 0};
    double count = 0;
    for (std::int64_t dz = -3; dz <= 3; ++dz)
      for (std::int64_t dy = -3; dy <= 3; ++dy)
        for (std::int64_t dx = -3; dx <= 3; ++dx) {
          if (dx * dx + dy * dy + dz * dz > 9) continue;
          if (!outer.at_or(c[0] + dx, c[1] + dy, c[2] + dz, 0)) continue;
          const Vec3 q = pos({c[0] + dx, c[1] + dy, c[2] + dz});
          for (int a = 0; a < 3; ++a) sum[a] += q[a];
          count += 1;
        }
    NodeFrame& f = frame[i];
    f.centre = pos(c);
    f.n = count > 0 ? unit(sub(f.centre, {sum[0] / count, sum[1] / count, sum[2] / count}))
                    : Vec3{0, 0, 1};
    if (dot(f.n, f.n) == 0) f.n = {0, 0, 1};
    const Vec3 helper = std::abs(f.n[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    f.e1 = unit(cross(helper, f.n));
    f.e2 = cross(f.n, f.e1);
  }
  auto path_angle = [&](int p, int node) {
    const auto& v = seam.paths[static_cast<std::size_t>(p)].voxels;
    const std::size_t step = std::min<std::size_t>(3, v.size() - 1);
    const bool at_a = seam.paths[static_cast<std::size_t>(p)].a == node;
    const Index3& q = at_a ? v[step] : v[v.size() - 1 - step];
    return frame[static_cast<std::size_t>(node)].angle(pos(q));
  };
  const double two_pi = 2 * std::numbers::pi;
  auto cw_gap = [&](double from, double to) {  // clockwise angle from `from` to `to`, in (0, 2pi]
    double d = std::fmod(from - to, two_pi);
    if (d <= 0) d += two_pi;
    return d;
  };

  // The rotation at each node: its paths in the order the tour takes them (arriving by
  // rot[i][k], it leaves by rot[i][k + 1], cyclically; a leaf turns back).  First guess: the
  // paths clockwise around the outward normal, by their angles in the tangent plane.
  std::vector<std::vector<int>> rot(seam.nodes.size());
  for (std::size_t i = 0; i < seam.nodes.size(); ++i) {
    rot[i] = node_paths[i];
    std::vector<std::pair<double, int>> by_angle;
    for (int p : rot[i]) by_angle.push_back({-path_angle(p, static_cast<int>(i)), p});
    std::sort(by_angle.begin(), by_angle.end());
    for (std::size_t k = 0; k < by_angle.size(); ++k) rot[i][k] = by_angle[k].second;
  }
  auto next_path = [&](int node, int p) {
    const auto& r_node = rot[static_cast<std::size_t>(node)];
    const auto it = std::find(r_node.begin(), r_node.end(), p);
    const auto k = static_cast<std::size_t>(it - r_node.begin());
    return r_node[(k + 1) % r_node.size()];
  };

  // The tour, from the first leaf.
  int start = -1;
  for (std::size_t i = 0; i < seam.nodes.size() && start < 0; ++i)
    if (node_paths[i].size() == 1) start = static_cast<int>(i);
  if (start < 0) throw InputError("boundary uv", "the seam tree has no leaf");
  std::vector<Traversal> tours;
  std::vector<std::array<std::size_t, 2>> path_walk(P);  // traversal index per path and side
  std::size_t V = 0;                                     // visits of the tour
  // False when the tour does not close (a seam that is no tree on the surface).
  auto walk_tour = [&] {
    tours.clear();
    V = 0;
    std::vector<std::array<int, 2>> walked(P, {0, 0});
    int node = start, p = node_paths[static_cast<std::size_t>(start)][0];
    int arrive = p;
    for (std::size_t step = 0; step < 2 * P; ++step) {
      const auto& path = seam.paths[static_cast<std::size_t>(p)];
      Traversal t;
      t.path = p;
      t.side = path.a == node ? 0 : 1;
      t.from_node = node;
      t.to_node = t.side == 0 ? path.b : path.a;
      t.arrive = arrive;
      t.first_visit = V;
      ++walked[static_cast<std::size_t>(p)][static_cast<std::size_t>(t.side)];
      V += path.voxels.size() - 1;
      path_walk[static_cast<std::size_t>(p)][static_cast<std::size_t>(t.side)] = tours.size();
      tours.push_back(t);
      arrive = p;
      node = t.to_node;
      p = next_path(node, p);
      if (node == start && step + 1 < 2 * P) break;
    }
    bool closed = node == start && tours.size() == 2 * P;
    for (const auto& w : walked) closed = closed && w[0] == 1 && w[1] == 1;
    return closed;
  };
  auto require_tour = [&] {
    if (!walk_tour())
      throw InputError("boundary uv", "the Euler tour of the seam tree does not close (" +
                                          std::to_string(tours.size()) + " walks for " +
                                          std::to_string(P) +
                                          " paths: its paths touch on the outer surface); try a "
                                          "larger --skeleton-open for a simpler skeleton tree, or "
                                          "a larger --close for a smoother surface");
  };
  auto inner_visit = [&](std::size_t t, std::size_t k) {  // path voxel k of walk t
    const Traversal& tr = tours[t];
    const std::size_t K = seam.paths[static_cast<std::size_t>(tr.path)].voxels.size();
    return tr.first_visit + (tr.side == 0 ? k : K - 1 - k);
  };

  // Which visit a surface neighbour q of a path's inner voxel sees: side A through a kept
  // spring, B through a cut one.  The seam's neighbours, and the kept springs among them.
  const std::vector<std::uint16_t> kept = kept_offsets(lat, surf_of_voxel);
  auto is_seam = [&](std::size_t s) { return node_of_surf[s] >= 0 || path_of_surf[s] >= 0; };
  struct Seen {
    std::int32_t path, pos, side;
  };
  std::vector<std::int32_t> ring_of(N, -1);             // surface voxel -> index into ring
  std::vector<std::vector<Seen>> ring_seen;             // per ring voxel
  std::vector<std::array<std::int32_t, 2>> ring_edges;  // kept springs between ring voxels
  {
    auto note = [&](std::size_t q, std::size_t s, bool k) {
      if (ring_of[q] < 0) {
        ring_of[q] = static_cast<std::int32_t>(ring_seen.size());
        ring_seen.emplace_back();
      }
      ring_seen[static_cast<std::size_t>(ring_of[q])].push_back(
          {path_of_surf[s], pos_of_surf[s], k ? 0 : 1});
    };
    for (std::size_t p = 0; p < N; ++p) {
      const Index3& vp = r.voxels[p];
      for (std::size_t oi = 0; oi < spring_offsets().size(); ++oi) {
        const Index3& o = spring_offsets()[oi];
        const std::int32_t q = surf_at({vp[0] + o[0], vp[1] + o[1], vp[2] + o[2]});
        if (q < 0) continue;
        const auto qs = static_cast<std::size_t>(q);
        const bool k = (kept[p] >> oi & 1u) != 0;
        if (path_of_surf[p] >= 0 && !is_seam(qs)) note(qs, p, k);
        if (path_of_surf[qs] >= 0 && !is_seam(p)) note(p, qs, k);
      }
    }
    for (std::size_t p = 0; p < N; ++p) {
      if (ring_of[p] < 0) continue;
      const Index3& vp = r.voxels[p];
      for (std::size_t oi = 0; oi < spring_offsets().size(); ++oi) {
        if ((kept[p] >> oi & 1u) == 0) continue;
        const Index3& o = spring_offsets()[oi];
        const std::int32_t q = surf_at({vp[0] + o[0], vp[1] + o[1], vp[2] + o[2]});
        if (q >= 0 && ring_of[static_cast<std::size_t>(q)] >= 0)
          ring_edges.push_back({ring_of[p], ring_of[static_cast<std::size_t>(q)]});
      }
    }
  }
  // How far apart two visits are along the closed tour.
  auto tour_gap = [&](std::size_t a, std::size_t b) {
    const std::size_t d = a > b ? a - b : b - a;
    return std::min(d, V - d);
  };
  auto seen_visit = [&](const Seen& x) {
    return inner_visit(
        path_walk[static_cast<std::size_t>(x.path)][static_cast<std::size_t>(x.side)],
        static_cast<std::size_t>(x.pos));
  };
  // The tour's spread: how far apart on the tour (in visits) lie the visits that one voxel
  // sees, or that two voxels joined by a kept spring see (the nearest pair), summed over the
  // seam's neighbours.  Neighbours on the surface see neighbouring visits where the tour follows
  // the disc's boundary; a wrong turn at a node puts the visits of a wedge's two sides far
  // apart, a whole branch's walks between them.  Some spread is there whatever the turns (a
  // voxel that sees both sides of one path, a seam along a ridge).
  auto spread = [&] {
    std::size_t sum = 0;
    std::vector<std::size_t> va, vb;
    auto visits_of = [&](std::size_t ring, std::vector<std::size_t>& out) {
      out.clear();
      for (const Seen& x : ring_seen[ring]) out.push_back(seen_visit(x));
    };
    for (std::size_t i = 0; i < ring_seen.size(); ++i) {
      visits_of(i, va);
      for (std::size_t a = 0; a < va.size(); ++a)
        for (std::size_t b = a + 1; b < va.size(); ++b) sum += tour_gap(va[a], va[b]);
    }
    for (const auto& e : ring_edges) {
      visits_of(static_cast<std::size_t>(e[0]), va);
      visits_of(static_cast<std::size_t>(e[1]), vb);
      std::size_t best = V;
      for (std::size_t a : va)
        for (std::size_t b : vb) best = std::min(best, tour_gap(a, b));
      sum += best;
    }
    return sum;
  };

  // Turns where the angles mislead.  Paths that leave a node close together, or bend at once
  // (two forks two voxels apart in a pit between a tooth's roots), are misordered by their
  // angles, and one wrong turn puts a whole branch's visits at mirrored places on the square:
  // the tooth's dentin skeleton (--skeleton-from-layer) had 49 % of its outer surface's area
  // folded, 34 % of the voxels' frames flipped; 2.5 % with the turns chosen here.  Each fork's
  // rotation is chosen, fork after fork, as the cyclic order whose tour has the least spread
  // (ties keep the angles' order), until a pass changes nothing (at most 4 passes).
  require_tour();
  std::size_t best_spread = spread();
  const std::vector<std::vector<int>> angle_rot = rot;
  for (int pass = 0; opt.choose_turns && pass < 4 && best_spread > 0; ++pass) {
    bool changed = false;
    for (std::size_t i = 0; i < seam.nodes.size(); ++i) {
      if (rot[i].size() < 3) continue;  // a leaf or a joint: one order
      // Every cyclic order (the first path stays, the others permuted: 24 for 5 paths); for 6
      // paths or more (120 orders and up, each a walk of the tour) only the reverse.
      std::vector<std::vector<int>> orders;
      if (rot[i].size() <= 5) {
        std::vector<int> rest(rot[i].begin() + 1, rot[i].end());
        std::sort(rest.begin(), rest.end());
        do {
          orders.push_back({rot[i][0]});
          orders.back().insert(orders.back().end(), rest.begin(), rest.end());
        } while (std::next_permutation(rest.begin(), rest.end()));
      } else {
        orders.push_back({rot[i].rbegin(), rot[i].rend()});
      }
      std::vector<int> best_order = rot[i];
      const std::vector<int> keep = rot[i];
      for (const auto& order : orders) {
        if (order == keep) continue;
        rot[i] = order;
        if (!walk_tour()) continue;
        const std::size_t sp = spread();
        if (sp < best_spread) best_spread = sp, best_order = order, changed = true;
      }
      rot[i] = best_order;
    }
    if (!changed) break;
  }
  require_tour();
  for (std::size_t i = 0; i < seam.nodes.size(); ++i)
    r.seam_nodes_reordered += rot[i] != angle_rot[i];
  std::vector<Visit> visits(V);
  for (const Traversal& t : tours) {
    const auto& path = seam.paths[static_cast<std::size_t>(t.path)];
    const std::size_t K = path.voxels.size();
    for (std::size_t i = 0; i + 1 < K; ++i)
      visits[t.first_visit + i].surf =
          surf_at(t.side == 0 ? path.voxels[i] : path.voxels[K - 1 - i]);
  }

  // Perimeter positions by chord length along the tour.
  std::vector<double> arc(V + 1, 0.0);
  for (std::size_t i = 0; i < V; ++i) {
    const Vec3 a = pos(r.voxels[static_cast<std::size_t>(visits[i].surf)]);
    const Vec3 b = pos(r.voxels[static_cast<std::size_t>(visits[(i + 1) % V].surf)]);
    const Vec3 d = sub(b, a);
    arc[i + 1] = arc[i] + std::sqrt(dot(d, d));
  }
  for (std::size_t i = 0; i < V; ++i) visits[i].uv = perimeter(4.0 * arc[i] / arc[V]);

  // A node's neighbour q sees the node's visit (one per walk leaving the node) nearest on the
  // tour to the visits that q, or the nearest voxels through kept springs, see along the paths.
  // Without such visits within 4 steps (none on the phantoms), the wedge by angle: clockwise
  // from the arriving path.
  auto node_visit = [&](int node, const Index3& q) {
    std::vector<std::size_t> near;
    auto add = [&](std::int32_t s) {
      if (s >= 0 && ring_of[static_cast<std::size_t>(s)] >= 0)
        for (const Seen& x :
             ring_seen[static_cast<std::size_t>(ring_of[static_cast<std::size_t>(s)])])
          near.push_back(seen_visit(x));
    };
    // Out from q through kept springs between non-seam voxels, ring by ring (up to 4), until
    // a ring sees visits: at a cluster of forks joined by paths without inner voxels the nearest
    // path voxels can be a few steps away.
    const std::int32_t sq = surf_at(q);
    std::vector<std::int32_t> ring{sq}, next, reached{sq};
    add(sq);
    for (int step = 0; step < 4 && near.empty() && sq >= 0; ++step) {
      next.clear();
      for (const std::int32_t a : ring)
        for (std::size_t oi = 0; oi < spring_offsets().size(); ++oi) {
          const Index3& o = spring_offsets()[oi];
          const Index3& va = r.voxels[static_cast<std::size_t>(a)];
          for (int sign : {1, -1}) {
            const Index3 b{va[0] + sign * o[0], va[1] + sign * o[1], va[2] + sign * o[2]};
            const std::int32_t sb = surf_at(b);
            if (sb < 0 || is_seam(static_cast<std::size_t>(sb))) continue;
            const std::int32_t from = sign > 0 ? a : sb;
            if ((kept[static_cast<std::size_t>(from)] >> oi & 1u) == 0) continue;
            if (std::find(reached.begin(), reached.end(), sb) != reached.end()) continue;
            reached.push_back(sb);
            next.push_back(sb);
          }
        }
      for (const std::int32_t b : next) add(b);
      ring.swap(next);
    }
    std::size_t best = tours.size(), best_gap = V + 1;
    for (std::size_t t = 0; t < tours.size(); ++t) {
      if (tours[t].from_node != node) continue;
      for (std::size_t v : near)
        if (tour_gap(tours[t].first_visit, v) < best_gap)
          best_gap = tour_gap(tours[t].first_visit, v), best = t;
    }
    if (best < tours.size()) return tours[best].first_visit;
    const double aq = frame[static_cast<std::size_t>(node)].angle(pos(q));
    double best_angle = 3 * two_pi;
    for (std::size_t t = 0; t < tours.size(); ++t) {
      if (tours[t].from_node != node) continue;
      const double gap = cw_gap(path_angle(tours[t].arrive, node), aq);
      if (gap < best_angle) best_angle = gap, best = t;
    }
    return tours[best].first_visit;
  };

  auto seam_visit = [&](std::size_t s, const Index3& q, bool spring_kept) {
    if (node_of_surf[s] >= 0) return node_visit(node_of_surf[s], q);
    const auto p = static_cast<std::size_t>(path_of_surf[s]);
    return inner_visit(path_walk[p][spring_kept ? 0 : 1], static_cast<std::size_t>(pos_of_surf[s]));
  };
  std::vector<Vec3> outside;
  if (opt.separate_sides) outside = outside_directions(outer, r.voxels);
  std::vector<Edge> edges;
  for (std::size_t p = 0; p < N; ++p) {
    const Index3& vp = r.voxels[p];
    const std::int32_t mp = mass_at(vp);
    if (mp < 0) throw InputError("boundary uv", "a surface voxel has no lattice mass");
    for (std::size_t oi = 0; oi < spring_offsets().size(); ++oi) {
      const Index3& o = spring_offsets()[oi];
      const Index3 vq{vp[0] + o[0], vp[1] + o[1], vp[2] + o[2]};
      const std::int32_t q = surf_at(vq);
      if (q < 0) continue;
      const auto qs = static_cast<std::size_t>(q);
      const bool k = (kept[p] >> oi & 1u) != 0;
      const bool sp = is_seam(p), sq = is_seam(qs);
      if (sp && sq) continue;  // both fixed
      if (!sp && !sq) {
        if (k && opt.separate_sides && opposite_sides(outside[p], outside[qs]))
          ++r.separated_springs;
        else if (k)
          edges.push_back({static_cast<std::int32_t>(p), q, 1.0});
        continue;
      }
      if (sp)
        edges.push_back({q, static_cast<std::int32_t>(N + seam_visit(p, vq, k)), 1.0});
      else
        edges.push_back({static_cast<std::int32_t>(p),
                         static_cast<std::int32_t>(N + seam_visit(qs, vp, k)), 1.0});
    }
  }

  // Seam voxels' own slots are fixed at their first visit (they have no edges); visits fixed.
  std::vector<char> fixed(N + V, 0);
  std::vector<double> xu(N + V, 0.5), xv(N + V, 0.5);
  for (std::size_t i = V; i-- > 0;) {  // backwards: the first visit of a voxel wins
    const auto s = static_cast<std::size_t>(visits[i].surf);
    fixed[s] = fixed[N + i] = 1;
    xu[s] = xu[N + i] = visits[i].uv[0];
    xv[s] = xv[N + i] = visits[i].uv[1];
  }
  // Inner path voxels: their own value is the A visit (the lattice puts them on the positive side).
  for (std::size_t s = 0; s < N; ++s)
    if (path_of_surf[s] >= 0) {
      const std::size_t i = inner_visit(path_walk[static_cast<std::size_t>(path_of_surf[s])][0],
                                        static_cast<std::size_t>(pos_of_surf[s]));
      xu[s] = visits[i].uv[0];
      xv[s] = visits[i].uv[1];
    }
  // u and v at once; before a reweighting round only sigma is needed (CG to 1e-6).
  auto tolerance = [&](int round) { return reweighting_tolerance(round, opt.stretch_rounds); };
  Solved su, sv;
  solve_both(
      opt.threads, [&] { su = solve_dirichlet(N + V, edges, fixed, xu, tolerance(0)); },
      [&] { sv = solve_dirichlet(N + V, edges, fixed, xv, tolerance(0)); });
  // Stretch-minimizing reweighting (boundary_uv.h, 6.); visit N + i stands for its seam voxel.
  const auto n_real = static_cast<std::int32_t>(N);
  auto voxel_of = [&](std::int32_t i) {
    return i < n_real ? i : visits[static_cast<std::size_t>(i - n_real)].surf;
  };
  for (int round = 0; round < opt.stretch_rounds; ++round) {
    const std::vector<double> f =
        stretch_factors(r.voxels, outer.geom.spacing, edges, voxel_of, opt.stretch_exponent,
                        [&](std::int32_t i) -> std::array<double, 2> {
                          return {su.x[std::size_t(i)], sv.x[std::size_t(i)]};
                        });
    for (Edge& e : edges) e.w /= f[std::size_t(voxel_of(e.a))] * f[std::size_t(voxel_of(e.b))];
    solve_both(
        opt.threads, [&] { su = solve_dirichlet(N + V, edges, fixed, su.x, tolerance(round + 1)); },
        [&] { sv = solve_dirichlet(N + V, edges, fixed, sv.x, tolerance(round + 1)); });
  }
  r.uv.resize(N);
  for (std::size_t i = 0; i < N; ++i) r.uv[i] = {su.x[i], sv.x[i]};
  r.seam_copy.clear();
  r.relative_residual = std::max(su.residual, sv.residual);
  r.islands = su.islands + sv.islands;

  // Both sides of every path.  The walk's last voxel (the node it ends at) is the next walk's
  // first visit.
  r.seam_sides.resize(P);
  for (std::size_t p = 0; p < P; ++p) {
    const auto& vox = seam.paths[p].voxels;
    const std::size_t K = vox.size();
    SeamSideUv& out = r.seam_sides[p];
    out.arc.assign(K, 0.0);
    for (std::size_t k = 1; k < K; ++k) {
      const Vec3 d = sub(pos(vox[k]), pos(vox[k - 1]));
      out.arc[k] = out.arc[k - 1] + std::sqrt(dot(d, d));
    }
    for (auto& a : out.arc) a = out.arc.back() > 0 ? a / out.arc.back() : 0.0;
    for (int side = 0; side < 2; ++side) {
      const std::size_t t = path_walk[p][static_cast<std::size_t>(side)];
      const std::size_t end = tours[(t + 1) % tours.size()].first_visit;
      auto& uv = out.side[static_cast<std::size_t>(side)];
      uv.resize(K);
      for (std::size_t k = 0; k < K; ++k) {
        const bool last = side == 0 ? k + 1 == K : k == 0;
        uv[k] = visits[last ? end : inner_visit(t, k)].uv;
      }
    }
  }
  return r;
}

}  // namespace strata::uv_detail
