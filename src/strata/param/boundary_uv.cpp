// Step 3 (§3.3): <u, v> of the outer surface cut open along the seam tree; see boundary_uv.h.
#include "strata/param/boundary_uv.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <string>

#include "strata/param/boundary_uv_detail.h"
#include "strata/util/error.h"

namespace strata::uv_detail {

Solved solve_dirichlet(std::size_t n, const std::vector<Edge>& edges, std::vector<char> fixed,
                       std::vector<double> x, double tolerance) {
  Solved out;
  std::vector<std::vector<std::pair<std::int32_t, double>>> adj(n);
  for (const auto& e : edges) {
    adj[static_cast<std::size_t>(e.a)].push_back({e.b, e.w});
    adj[static_cast<std::size_t>(e.b)].push_back({e.a, e.w});
  }
  // Islands: free vertices not reachable from a fixed one.
  std::vector<char> seen(n, 0);
  std::vector<std::size_t> stack;
  for (std::size_t i = 0; i < n; ++i)
    if (fixed[i]) {
      seen[i] = 1;
      stack.push_back(i);
    }
  while (!stack.empty()) {
    const std::size_t i = stack.back();
    stack.pop_back();
    for (const auto& [j, w] : adj[i])
      if (!seen[static_cast<std::size_t>(j)]) {
        seen[static_cast<std::size_t>(j)] = 1;
        stack.push_back(static_cast<std::size_t>(j));
      }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!seen[i]) {
      fixed[i] = 1;
      x[i] = 0.5;
      ++out.islands;
    }
  std::vector<std::int32_t> free_index(n, -1);
  std::int32_t nf = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (!fixed[i]) free_index[i] = nf++;
  if (nf == 0) {
    out.x = std::move(x);
    return out;
  }
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nf);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t fi = free_index[i];
    if (fi < 0) continue;
    double diag = 0;
    for (const auto& [j, w] : adj[i]) {
      diag += w;
      const std::int32_t fj = free_index[static_cast<std::size_t>(j)];
      if (fj >= 0)
        trip.emplace_back(fi, fj, -w);
      else
        b[fi] += w * x[static_cast<std::size_t>(j)];
    }
    trip.emplace_back(fi, fi, diag);
  }
  Eigen::SparseMatrix<double> A(nf, nf);
  A.setFromTriplets(trip.begin(), trip.end());
  // Small systems: a sparse Cholesky factorization.  Large ones (the cranium's skin has ~300k
  // surface voxels): CG with a diagonal preconditioner, which is several times faster there and
  // needs no fill-in; its tolerance is far below the 1e-8 the callers ask for.
  Eigen::VectorXd xf;
  if (nf <= 20000) {
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
    if (ldlt.info() != Eigen::Success)
      throw InputError("boundary uv", "the Laplacian factorization failed");
    xf = ldlt.solve(b);
  } else {
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg(A);
    cg.setTolerance(tolerance);
    cg.setMaxIterations(100000);
    Eigen::VectorXd guess(nf);
    for (std::size_t i = 0; i < n; ++i)
      if (free_index[i] >= 0) guess[free_index[i]] = x[i];
    xf = cg.solveWithGuess(b, guess);
    if (cg.info() != Eigen::Success)
      throw InputError("boundary uv", "the surface Laplacian solve did not converge");
  }
  const double bn = b.norm();
  out.residual = bn > 0 ? (b - A * xf).norm() / bn : (A * xf).norm();
  for (std::size_t i = 0; i < n; ++i)
    if (free_index[i] >= 0) x[i] = xf[free_index[i]];
  out.x = std::move(x);
  return out;
}

std::vector<double> stretch_factors(
    const std::vector<Index3>& voxels, const Vec3& spacing, const std::vector<Edge>& edges,
    const std::function<std::int32_t(std::int32_t)>& voxel_of, double eta,
    const std::function<std::array<double, 2>(std::int32_t)>& uv_of) {
  const std::size_t N = voxels.size();
  std::vector<double> num(N, 0.0), den(N, 0.0);
  for (const Edge& e : edges) {
    const std::int32_t a = voxel_of(e.a), b = voxel_of(e.b);
    double d3 = 0;
    for (int c = 0; c < 3; ++c) {
      const double d = double(voxels[std::size_t(a)][c] - voxels[std::size_t(b)][c]) * spacing[c];
      d3 += d * d;
    }
    const std::array<double, 2> ua = uv_of(e.a), ub = uv_of(e.b);
    const double duv = (ua[0] - ub[0]) * (ua[0] - ub[0]) + (ua[1] - ub[1]) * (ua[1] - ub[1]);
    for (const std::int32_t x : {a, b}) {
      num[std::size_t(x)] += d3;
      den[std::size_t(x)] += duv;
    }
  }
  // sigma relative to the geometric mean over the voxels that have edges and uv extent, so that
  // the factors do not depend on the units of the spacing, and edges with factor 1 (the virtual
  // boundary) keep their weight relative to a typical real edge.  A voxel without edges here (a
  // single path's end nodes have none in u) gets factor 1; one whose neighbours all have its
  // uv (a pinned island, or a region squeezed to a point) the largest.  Clamped to [0.1, 10], so
  // that a round changes no weight by more than 10^eta per end.
  constexpr double lo = 0.1, hi = 10.0;
  std::vector<double> log_sigma(N, 0.0);  // finite where the voxel counts in the mean
  std::vector<char> counts(N, 0);
  double log_sum = 0;
  std::size_t counted = 0;
  for (std::size_t i = 0; i < N; ++i)
    if (num[i] > 0 && den[i] > 0) {
      log_sigma[i] = 0.5 * (std::log(num[i]) - std::log(den[i]));
      if (std::isfinite(log_sigma[i])) {
        counts[i] = 1;
        log_sum += log_sigma[i];
        ++counted;
      }
    }
  const double log_mean = counted ? log_sum / double(counted) : 0.0;
  std::vector<double> factor(N, 1.0);
  for (std::size_t i = 0; i < N; ++i) {
    if (num[i] <= 0) continue;
    const double rel =
        counts[i] ? std::clamp(std::exp(std::clamp(log_sigma[i] - log_mean, -50.0, 50.0)), lo, hi)
                  : hi;
    factor[i] = std::pow(rel, eta);
  }
  return factor;
}

SurfaceIndex index_surface(const Mask& outer) {
  const Mask surface = outer_surface(outer);
  SurfaceIndex s;
  s.geom = outer.geom;
  s.of_voxel.assign(outer.geom.voxel_count(), -1);
  for (std::size_t n = 0; n < surface.data.size(); ++n)
    if (surface.data[n]) {
      s.of_voxel[n] = static_cast<std::int32_t>(s.voxels.size());
      s.voxels.push_back(outer.geom.unlinear(n));
    }
  return s;
}

std::vector<Vec3> outside_directions(const Mask& outer, const std::vector<Index3>& voxels) {
  const Geometry& g = outer.geom;
  std::vector<Vec3> dir(voxels.size(), Vec3{0, 0, 0});
  for (std::size_t p = 0; p < voxels.size(); ++p) {
    const Index3& v = voxels[p];
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const std::int64_t i = v[0] + dx, j = v[1] + dy, k = v[2] + dz;
          if (g.contains(i, j, k) && outer(i, j, k)) continue;  // the centre is inside
          dir[p][0] += dx * g.spacing[0];
          dir[p][1] += dy * g.spacing[1];
          dir[p][2] += dz * g.spacing[2];
        }
  }
  return dir;
}

bool opposite_sides(const Vec3& na, const Vec3& nb) {
  const double d = na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2];
  const double la = na[0] * na[0] + na[1] * na[1] + na[2] * na[2];
  const double lb = nb[0] * nb[0] + nb[1] * nb[1] + nb[2] * nb[2];
  return d < 0 && d * d > 0.25 * la * lb;  // cos < -0.5
}

std::vector<std::uint16_t> kept_offsets(const SpringLattice& lat,
                                        const std::vector<std::int32_t>& surf_of_voxel) {
  const Geometry& g = lat.geom;
  std::size_t n = 0;
  for (auto s : surf_of_voxel) n += s >= 0;
  std::vector<std::uint16_t> bits(n, 0);
  const auto& offs = spring_offsets();
  for (const auto& s : lat.springs) {
    const Index3 &a = lat.masses[static_cast<std::size_t>(s[0])],
                 &b = lat.masses[static_cast<std::size_t>(s[1])];
    const std::int32_t sa = surf_of_voxel[g.linear(a[0], a[1], a[2])];
    const std::int32_t sb = surf_of_voxel[g.linear(b[0], b[1], b[2])];
    if (sa < 0 || sb < 0) continue;
    const Index3 d{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    for (std::size_t o = 0; o < offs.size(); ++o) {
      if (offs[o] == d) bits[static_cast<std::size_t>(sa)] |= static_cast<std::uint16_t>(1u << o);
      if (offs[o] == Index3{-d[0], -d[1], -d[2]})
        bits[static_cast<std::size_t>(sb)] |= static_cast<std::uint16_t>(1u << o);
    }
  }
  return bits;
}

}  // namespace strata::uv_detail

namespace strata {

namespace {

BoundaryUv single_path_uv(const Mask& outer, const Cut& cut, const BoundaryUvOptions& opt) {
  // In the function, not the file: in a unity batch a file's anonymous namespace is the
  // batch's, and the directive would reach the files after it.
  using namespace uv_detail;
  const SpringLattice& lat = cut.lattice;
  const Geometry& g = outer.geom;

  BoundaryUv r;
  SurfaceIndex surf = index_surface(outer);
  const std::vector<std::int32_t>& surf_of_voxel = surf.of_voxel;
  r.voxels = std::move(surf.voxels);  // surf.at() reads of_voxel only
  const std::size_t N = r.voxels.size();
  auto surf_at = [&](const Index3& v) { return surf.at(v); };
  auto mass_at = [&](const Index3& v) -> std::int32_t {
    return g.contains(v[0], v[1], v[2]) ? lat.mass_of_voxel[g.linear(v[0], v[1], v[2])] : -1;
  };

  // Seam voxels in path order, with chord-length v.
  const auto& path = cut.seam.paths[0].voxels;
  if (path.empty()) throw InputError("boundary uv", "the seam path is empty");
  const std::size_t K = path.size();
  r.seam_copy.assign(N, -1);
  std::vector<std::int32_t> seam_surf(K);
  std::vector<double> arc(K, 0.0);
  for (std::size_t k = 0; k < K; ++k) {
    const std::int32_t s = surf_at(path[k]);
    if (s < 0) throw InputError("boundary uv", "a seam voxel is not on the outer surface");
    if (r.seam_copy[static_cast<std::size_t>(s)] >= 0)
      throw InputError("boundary uv", "the seam path visits a voxel twice");
    r.seam_copy[static_cast<std::size_t>(s)] = static_cast<std::int32_t>(k);
    seam_surf[k] = s;
    if (k > 0) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(path[k][c] - path[k - 1][c]) * g.spacing[c];
        d2 += d * d;
      }
      arc[k] = arc[k - 1] + std::sqrt(d2);
    }
  }
  for (auto& a : arc) a = arc.back() > 0 ? a / arc.back() : 0.0;

  auto is_end = [&](std::int32_t s) { return s == seam_surf.front() || s == seam_surf.back(); };
  // Surface springs: kept ones, and removed ones touching a seam voxel.
  const std::vector<std::uint16_t> kept = kept_offsets(lat, surf_of_voxel);
  std::vector<Vec3> outside;
  if (opt.separate_sides) outside = outside_directions(outer, r.voxels);
  std::vector<Edge> edges_u, edges_v;  // u: cut open with B copies at N + k; v: merged copies
  for (std::size_t p = 0; p < N; ++p) {
    const Index3& vp = r.voxels[p];
    const std::int32_t mp = mass_at(vp);
    if (mp < 0) throw InputError("boundary uv", "a surface voxel has no lattice mass");
    for (std::size_t oi = 0; oi < spring_offsets().size(); ++oi) {
      const Index3& o = spring_offsets()[oi];
      const Index3 vq{vp[0] + o[0], vp[1] + o[1], vp[2] + o[2]};
      const std::int32_t q = surf_at(vq);
      if (q < 0) continue;
      const auto pi = static_cast<std::int32_t>(p);
      // The end nodes map to whole edges of the square (v = 0, v = 1): their u is undefined, so
      // they are no u-neighbours (their neighbours' u is free there, as with a Neumann end).
      const bool end_node = is_end(pi) || is_end(q);
      if (kept[p] >> oi & 1u) {
        // Across a thin structure (not touching the seam, whose copies must stay joined).
        if (opt.separate_sides && r.seam_copy[p] < 0 &&
            r.seam_copy[static_cast<std::size_t>(q)] < 0 &&
            opposite_sides(outside[p], outside[static_cast<std::size_t>(q)])) {
          ++r.separated_springs;
          continue;
        }
        if (!end_node) edges_u.push_back({pi, q, 1.0});
        edges_v.push_back({pi, q, 1.0});
        continue;
      }
      const std::int32_t sp = r.seam_copy[p], sq = r.seam_copy[static_cast<std::size_t>(q)];
      if (sp < 0 && sq < 0) continue;  // cut between two non-seam voxels: no edge
      edges_v.push_back({pi, q, 1.0});
      if ((sp >= 0 && sq >= 0) || end_node) continue;  // both fixed in u, or an end node
      if (sp >= 0)
        edges_u.push_back({static_cast<std::int32_t>(N) + sp, q, 1.0});
      else
        edges_u.push_back({pi, static_cast<std::int32_t>(N) + sq, 1.0});
    }
  }

  // u: A copies at 0, B copies at 1.
  std::vector<char> fixed_u(N + K, 0);
  std::vector<double> x_u(N + K, 0.5);
  for (std::size_t k = 0; k < K; ++k) {
    const auto s = static_cast<std::size_t>(seam_surf[k]);
    fixed_u[s] = 1;
    x_u[s] = 0.0;
    fixed_u[N + k] = 1;
    x_u[N + k] = 1.0;
  }

  // v: the loop (A copies forward, B copies back) in the merged graph.
  std::vector<std::int32_t> loop;
  std::vector<double> loop_v;
  for (std::size_t k = 0; k < K; ++k) {
    loop.push_back(seam_surf[k]);
    loop_v.push_back(arc[k]);
  }
  for (std::size_t k = K; k-- > 0;) {
    loop.push_back(seam_surf[k]);
    loop_v.push_back(arc[k]);
  }
  const std::size_t L = loop.size();
  const auto layers = static_cast<std::size_t>(opt.virtual_layers);
  const std::size_t nv = N + layers * L;
  std::vector<char> fixed_v(nv, 0);
  std::vector<double> x_v(nv, 0.5);
  if (layers == 0) {
    for (std::size_t i = 0; i < L; ++i) {
      fixed_v[static_cast<std::size_t>(loop[i])] = 1;
      x_v[static_cast<std::size_t>(loop[i])] = loop_v[i];
    }
  } else {
    auto ring = [&](std::size_t layer, std::size_t i) {  // layer 0: the loop itself
      return layer == 0 ? loop[i % L] : static_cast<std::int32_t>(N + (layer - 1) * L + i % L);
    };
    for (std::size_t l = 1; l <= layers; ++l)
      for (std::size_t i = 0; i < L; ++i) {
        const std::int32_t me = ring(l, i);
        edges_v.push_back({me, ring(l - 1, i), opt.virtual_weight});
        edges_v.push_back({me, ring(l - 1, i + 1), opt.virtual_weight});
        edges_v.push_back({me, ring(l, i + 1), opt.virtual_weight});
      }
    for (std::size_t i = 0; i < L; ++i) {
      const auto me = static_cast<std::size_t>(ring(layers, i));
      fixed_v[me] = 1;
      x_v[me] = loop_v[i];
    }
  }
  // Self-loops (the loop's turn at the end nodes joins a virtual vertex to one voxel twice: fine;
  // a spring of a voxel to itself never occurs).
  // The u and v systems are independent: solved at once.  Before a reweighting round they only
  // need to give sigma, so CG stops at 1e-6 there (the final solves go to 1e-10).
  auto tolerance = [&](int round) { return reweighting_tolerance(round, opt.stretch_rounds); };
  Solved su, sv;
  solve_both(
      opt.threads, [&] { su = solve_dirichlet(N + K, edges_u, fixed_u, x_u, tolerance(0)); },
      [&] { sv = solve_dirichlet(nv, edges_v, fixed_v, x_v, tolerance(0)); });

  // Stretch-minimizing reweighting (boundary_uv.h, 6.): the u graph's edges measure sigma
  // (across the seam through the B copies); a virtual vertex's factor is 1.
  const auto n_real = static_cast<std::int32_t>(N);
  auto voxel_of = [&](std::int32_t i) {  // B copy N + k -> its seam voxel
    return i < n_real ? i : seam_surf[static_cast<std::size_t>(i - n_real)];
  };
  for (int round = 0; round < opt.stretch_rounds; ++round) {
    const std::vector<double> f =
        stretch_factors(r.voxels, g.spacing, edges_u, voxel_of, opt.stretch_exponent,
                        [&](std::int32_t i) -> std::array<double, 2> {
                          return {su.x[std::size_t(i)], sv.x[std::size_t(voxel_of(i))]};
                        });
    auto factor = [&](std::int32_t i) { return i < n_real ? f[std::size_t(i)] : 1.0; };
    for (Edge& e : edges_u) e.w /= factor(voxel_of(e.a)) * factor(voxel_of(e.b));
    for (Edge& e : edges_v) e.w /= factor(e.a) * factor(e.b);
    solve_both(
        opt.threads,
        [&] { su = solve_dirichlet(N + K, edges_u, fixed_u, su.x, tolerance(round + 1)); },
        [&] { sv = solve_dirichlet(nv, edges_v, fixed_v, sv.x, tolerance(round + 1)); });
  }
  if (layers > 0) {
    double lo = sv.x[0], hi = sv.x[0];
    for (std::size_t i = 0; i < N; ++i) {
      lo = std::min(lo, sv.x[i]);
      hi = std::max(hi, sv.x[i]);
    }
    if (hi > lo)
      for (std::size_t i = 0; i < N; ++i) sv.x[i] = (sv.x[i] - lo) / (hi - lo);
  }

  r.uv.resize(N);
  for (std::size_t i = 0; i < N; ++i) r.uv[i] = {su.x[i], sv.x[i]};
  r.copy_uv.resize(K);
  for (std::size_t k = 0; k < K; ++k)
    r.copy_uv[k] = {su.x[N + k], sv.x[static_cast<std::size_t>(seam_surf[k])]};
  r.relative_residual = std::max(su.residual, sv.residual);
  r.islands = su.islands + sv.islands;
  SeamSideUv side;
  side.arc = arc;
  for (std::size_t k = 0; k < K; ++k) {
    side.side[0].push_back(r.uv[static_cast<std::size_t>(seam_surf[k])]);
    side.side[1].push_back(r.copy_uv[k]);
  }
  r.seam_sides.push_back(std::move(side));
  return r;
}

}  // namespace

SurfaceFold surface_fold(const Mask& outer, const Cut& cut, const BoundaryUv& uv) {
  using namespace uv_detail;
  const Geometry& g = outer.geom;
  SurfaceIndex surf = index_surface(outer);
  const std::size_t N = surf.voxels.size();
  if (uv.uv.size() != N || uv.voxels.size() != N)
    throw InputError("boundary uv", "the uv is not of this outer surface");
  if (!cut.lattice.geom.same_grid(g) || cut.lattice.mass_of_voxel.size() != g.voxel_count())
    throw InputError("boundary uv", "the cut lattice is not on the outer mask's grid");
  std::vector<char> on_seam(N, 0);
  for (const auto& path : cut.seam.paths)
    for (const Index3& v : path.voxels)
      if (const std::int32_t s = surf.at(v); s >= 0) on_seam[std::size_t(s)] = 1;
  const std::vector<std::uint16_t> kept = kept_offsets(cut.lattice, surf.of_voxel);
  const std::vector<Vec3> outside = outside_directions(outer, surf.voxels);
  const auto& offs = spring_offsets();
  std::size_t pos = 0, neg = 0, zero = 0;
  for (std::size_t p = 0; p < N; ++p) {
    if (on_seam[p]) continue;
    const Vec3& n0 = outside[p];
    const double nl = std::sqrt(n0[0] * n0[0] + n0[1] * n0[1] + n0[2] * n0[2]);
    if (!(nl > 0)) continue;
    const Vec3 n{n0[0] / nl, n0[1] / nl, n0[2] / nl};
    // Tangent basis (t1, t2, n) right-handed: t1 across the axis least aligned with n.
    const int least = std::fabs(n[0]) <= std::fabs(n[1]) && std::fabs(n[0]) <= std::fabs(n[2])
                          ? 0
                          : (std::fabs(n[1]) <= std::fabs(n[2]) ? 1 : 2);
    Vec3 e{0, 0, 0};
    e[least] = 1;
    Vec3 t1{n[1] * e[2] - n[2] * e[1], n[2] * e[0] - n[0] * e[2], n[0] * e[1] - n[1] * e[0]};
    const double tl = std::sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (auto& c : t1) c /= tl;
    const Vec3 t2{n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2],
                  n[0] * t1[1] - n[1] * t1[0]};
    // Sums of a a^T and du a^T, a the neighbour's tangent-plane offset (world units).
    double aa[2][2] = {{0, 0}, {0, 0}}, ua[2][2] = {{0, 0}, {0, 0}};
    const Index3& vp = surf.voxels[p];
    for (std::size_t o = 0; o < offs.size(); ++o)
      for (const int sign : {1, -1}) {
        const Index3 vq{vp[0] + sign * offs[o][0], vp[1] + sign * offs[o][1],
                        vp[2] + sign * offs[o][2]};
        const std::int32_t q = surf.at(vq);
        if (q < 0 || on_seam[std::size_t(q)]) continue;
        // The spring p -> p + offset is kept at p's bit, p - offset -> p at q's.
        const bool is_kept = sign > 0 ? (kept[p] >> o & 1u) : (kept[std::size_t(q)] >> o & 1u);
        if (!is_kept || opposite_sides(outside[p], outside[std::size_t(q)])) continue;
        const Vec3 d{double(sign * offs[o][0]) * g.spacing[0],
                     double(sign * offs[o][1]) * g.spacing[1],
                     double(sign * offs[o][2]) * g.spacing[2]};
        const double a[2] = {d[0] * t1[0] + d[1] * t1[1] + d[2] * t1[2],
                             d[0] * t2[0] + d[1] * t2[1] + d[2] * t2[2]};
        const double du[2] = {uv.uv[std::size_t(q)][0] - uv.uv[p][0],
                              uv.uv[std::size_t(q)][1] - uv.uv[p][1]};
        for (int r = 0; r < 2; ++r)
          for (int c = 0; c < 2; ++c) {
            aa[r][c] += a[r] * a[c];
            ua[r][c] += du[r] * a[c];
          }
      }
    // J = ua aa^-1; aa is positive definite where the offsets span the plane, so the sign of
    // det J is that of det ua.
    const double det_aa = aa[0][0] * aa[1][1] - aa[0][1] * aa[1][0];
    const double tr_aa = aa[0][0] + aa[1][1];
    if (!(det_aa > 1e-3 * tr_aa * tr_aa)) continue;
    const double det_ua = ua[0][0] * ua[1][1] - ua[0][1] * ua[1][0];
    if (det_ua > 0)
      ++pos;
    else if (det_ua < 0)
      ++neg;
    else
      ++zero;  // collapsed: counted as folded, as the volume's flipped fraction does
  }
  SurfaceFold f;
  f.voxels = pos + neg + zero;
  f.fraction = f.voxels ? double(std::min(pos, neg) + zero) / double(f.voxels) : 0.0;
  return f;
}

BoundaryUv boundary_uv(const Mask& outer, const Cut& cut, const BoundaryUvOptions& opt) {
  if (opt.virtual_layers < 0 || opt.virtual_layers > 64)
    throw InputError("boundary uv", "virtual_layers must be in [0, 64]");
  if (!(opt.virtual_weight > 0) || !std::isfinite(opt.virtual_weight))
    throw InputError("boundary uv", "virtual_weight must be positive");
  if (opt.threads < 0) throw InputError("boundary uv", "threads must be >= 0");
  if (opt.stretch_rounds < 0 || opt.stretch_rounds > 20)
    throw InputError("boundary uv", "stretch_rounds must be in [0, 20]");
  if (!(opt.stretch_exponent > 0 && opt.stretch_exponent <= 4))
    throw InputError("boundary uv", "stretch_exponent must be in (0, 4]");
  if (cut.seam.paths.empty()) throw InputError("boundary uv", "the seam tree has no path");
  BoundaryUv r = cut.seam.paths.size() == 1 ? single_path_uv(outer, cut, opt)
                                            : uv_detail::tree_uv(outer, cut, opt);
  const SurfaceFold fold = surface_fold(outer, cut, r);
  r.folded_fraction = fold.fraction;
  r.fold_voxels = fold.voxels;
  return r;
}

}  // namespace strata
