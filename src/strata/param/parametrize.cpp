// Steps 3-5 (§3.3): uv of the voxels next to the cut, the relaxation with the layers of interest,
// w adaption, and the quality report.  See parametrize.h.
#include "strata/param/parametrize.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <set>
#include <unordered_map>
#include <utility>

#include "strata/cut/seam_tree.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"
#include "strata/volume/morphology.h"
#include "strata/volume/vec3.h"

namespace strata {

namespace {

using Clock = std::chrono::steady_clock;

Vec3 to_vec(const Index3& v) {
  return {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
}

/// Voxels of `region` with a 6-neighbour outside it (the grid's border counts as outside).
Mask shell_of(const Mask& region) {
  Mask s;
  s.geom = region.geom;
  s.data.assign(region.data.size(), 0);
  const Geometry& g = region.geom;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const std::size_t n = g.linear(i, j, k);
        if (!region.data[n]) continue;
        s.data[n] = !region.at_or(i - 1, j, k, 0) || !region.at_or(i + 1, j, k, 0) ||
                    !region.at_or(i, j - 1, k, 0) || !region.at_or(i, j + 1, k, 0) ||
                    !region.at_or(i, j, k - 1, 0) || !region.at_or(i, j, k + 1, 0);
      }
  return s;
}

Mask layer_shell(const Mask& region, const Mask& outer) {
  return shell_of(solid_layer_region(region, outer));
}

/// uv of one seam side at chord position t (linear between path voxels).
std::array<double, 2> side_uv_at(const SeamSideUv& s, int side, double t) {
  const auto& uv = s.side[static_cast<std::size_t>(side)];
  const auto it = std::lower_bound(s.arc.begin(), s.arc.end(), t);
  if (it == s.arc.begin()) return uv.front();
  if (it == s.arc.end()) return uv.back();
  const auto k = static_cast<std::size_t>(it - s.arc.begin());
  const double a = s.arc[k - 1], b = s.arc[k];
  const double f = b > a ? (t - a) / (b - a) : 0.0;
  return {uv[k - 1][0] + f * (uv[k][0] - uv[k - 1][0]),
          uv[k - 1][1] + f * (uv[k][1] - uv[k - 1][1])};
}

double coverage(const std::vector<std::array<double, 2>>& uv) {
  std::set<int> cells;
  for (const auto& x : uv)
    cells.insert(std::clamp(static_cast<int>(x[0] * 10), 0, 9) * 10 +
                 std::clamp(static_cast<int>(x[1] * 10), 0, 9));
  return static_cast<double>(cells.size()) / 100.0;
}

struct CutSide {
  int path = -1, side = 0;
  double t = 0;
};

/// The side and seam position of voxel x, an end of a spring crossing triangle `tri`.
CutSide cut_side(const Cut& cut, const std::vector<std::unordered_map<std::size_t, double>>& arc_of,
                 const Vec3& x, const Vec3& y, std::int32_t tri) {
  const CutGeometry& cg = cut.geometry;
  const auto& t = cg.triangles[static_cast<std::size_t>(tri)];
  const Vec3 &a = cg.vertices[static_cast<std::size_t>(t[0])],
             &b = cg.vertices[static_cast<std::size_t>(t[1])],
             &c = cg.vertices[static_cast<std::size_t>(t[2])];
  const Vec3 n = cross(sub(b, a), sub(c, a));
  CutSide r;
  r.path = std::max(0, cg.triangle_branch[static_cast<std::size_t>(tri)]);
  r.side = dot(n, sub(x, a)) >= 0 ? 0 : 1;
  // Crossing point of x-y with the plane, then its barycentric weights.
  const double dx = dot(n, sub(x, a)), dy = dot(n, sub(y, a));
  const double f = dx != dy ? dx / (dx - dy) : 0.5;
  const Vec3 p{x[0] + f * (y[0] - x[0]), x[1] + f * (y[1] - x[1]), x[2] + f * (y[2] - x[2])};
  const double nn = dot(n, n);
  const double la = dot(cross(sub(b, p), sub(c, p)), n) / nn;
  const double lb = dot(cross(sub(c, p), sub(a, p)), n) / nn;
  const double lambda[3] = {la, lb, 1 - la - lb};
  const Geometry& g = cg.geom;
  double wsum = 0, tsum = 0, plain = 0;
  int seams = 0;
  for (int k = 0; k < 3; ++k) {
    const auto vi = static_cast<std::size_t>(t[static_cast<std::size_t>(k)]);
    if (!cg.vertex_on_seam[vi]) continue;
    const Vec3& v = cg.vertices[vi];
    const std::size_t lin = g.linear(std::llround(v[0]), std::llround(v[1]), std::llround(v[2]));
    const auto& m = arc_of[static_cast<std::size_t>(r.path)];
    const auto it = m.find(lin);
    const double tv = it != m.end() ? it->second : 0.0;
    const double w = std::max(0.0, lambda[k]);
    wsum += w;
    tsum += w * tv;
    plain += tv;
    ++seams;
  }
  r.t = wsum > 1e-12 ? tsum / wsum : (seams > 0 ? plain / seams : 0.0);
  return r;
}

}  // namespace

Mask solid_layer_region(const Mask& region, const Mask& outer) {
  const Geometry& g = outer.geom;
  // Flood from the background voxels of the outer object through voxels not in the region; what
  // the flood does not reach is inside the layer.
  std::vector<std::uint8_t> reached(g.voxel_count(), 0);
  std::vector<std::size_t> stack;
  for (std::size_t n = 0; n < reached.size(); ++n)
    if (!outer.data[n]) {
      reached[n] = 1;
      stack.push_back(n);
    }
  while (!stack.empty()) {
    const std::size_t n = stack.back();
    stack.pop_back();
    const Index3 v = g.unlinear(n);
    for (int a = 0; a < 3; ++a)
      for (int s = -1; s <= 1; s += 2) {
        Index3 w = v;
        w[static_cast<std::size_t>(a)] += s;
        if (!g.contains(w[0], w[1], w[2])) continue;
        const std::size_t m = g.linear(w[0], w[1], w[2]);
        if (reached[m] || region.data[m]) continue;
        reached[m] = 1;
        stack.push_back(m);
      }
  }
  Mask r;
  r.geom = g;
  r.data.assign(g.voxel_count(), 0);
  for (std::size_t n = 0; n < r.data.size(); ++n) r.data[n] = outer.data[n] && !reached[n];
  return r;
}

double skeleton_outside_fraction(const SkeletonTree& skeleton, const Mask& region) {
  const auto vox = skeleton.all_voxels();
  if (vox.empty()) return 0;
  std::size_t out = 0;
  for (const Index3& v : vox) out += !region.at_or(v[0], v[1], v[2], 0);
  return static_cast<double>(out) / static_cast<double>(vox.size());
}

ParamVolume parametrize(const Mask& outer, const SkeletonTree& skeleton, const Cut& cut,
                        const std::vector<LayerOfInterest>& layers, const ParamOptions& opt,
                        const ProgressFn& progress, const BoundaryUv* step3) {
  const Geometry& g = outer.geom;
  const SpringLattice& lat = cut.lattice;
  if (!lat.geom.same_grid(g) || lat.mass_of_voxel.size() != g.voxel_count())
    throw InputError("parametrize", "the cut lattice is not on the outer mask's grid");
  for (const auto& l : layers) {
    if (!l.region.geom.same_grid(g) || l.region.data.size() != g.voxel_count())
      throw InputError(l.name, "the layer of interest is not on the outer volume's grid");
    if (l.w && !(*l.w > 0 && *l.w < 1))
      throw InputError(l.name, "the layer's w must lie strictly between 0 and 1");
  }
  auto report = [&](std::string_view stage, double f) {
    if (progress) progress(stage, f);
  };
  ParamVolume pv;
  pv.geom = g;
  const std::size_t M = lat.masses.size();
  auto mass_at = [&](const Index3& v) -> std::int32_t {
    return g.contains(v[0], v[1], v[2]) ? lat.mass_of_voxel[g.linear(v[0], v[1], v[2])] : -1;
  };

  // Step 3: the outer surface.
  auto t0 = Clock::now();
  report("boundary uv", 0);
  BoundaryUv computed;
  if (!step3) computed = boundary_uv(outer, cut, opt.boundary);
  const BoundaryUv& buv = step3 ? *step3 : computed;
  bool of_this_cut =
      buv.voxels.size() == buv.uv.size() && buv.seam_sides.size() == cut.seam.paths.size();
  for (std::size_t p = 0; of_this_cut && p < buv.seam_sides.size(); ++p)
    of_this_cut = buv.seam_sides[p].arc.size() == cut.seam.paths[p].voxels.size();
  if (!of_this_cut) throw InputError("parametrize", "step 3's uv is not of this cut");
  pv.quality.boundary_residual = buv.relative_residual;
  pv.quality.separated_springs = buv.separated_springs;
  pv.quality.seam_nodes_reordered = buv.seam_nodes_reordered;
  pv.quality.outer_folded = buv.folded_fraction;
  pv.quality.outer_uv_coverage = coverage(buv.uv);
  report("boundary uv", 1);
  pv.seconds_boundary_uv = seconds_since(t0);

  // Fixed values and flags per mass.  Outer surface first: nothing overrides it.
  t0 = Clock::now();
  std::vector<Vec3> value(M, Vec3{0.5, 0.5, 0.5});
  std::vector<std::array<bool, 3>> fixed(M, {false, false, false});
  std::vector<std::uint8_t> on_outer(M, 0);
  for (std::size_t i = 0; i < buv.voxels.size(); ++i) {
    const std::int32_t m = mass_at(buv.voxels[i]);
    if (m < 0) throw InputError("parametrize", "an outer-surface voxel has no lattice mass");
    const auto mi = static_cast<std::size_t>(m);
    value[mi] = {buv.uv[i][0], buv.uv[i][1], 1.0};
    fixed[mi] = {true, true, true};
    on_outer[mi] = 1;
  }
  // Skeleton distance (voxel units) for the layers' w and the quality report.
  Mask skel;
  skel.geom = g;
  skel.data.assign(g.voxel_count(), 0);
  for (const Index3& v : skeleton.all_voxels())
    if (g.contains(v[0], v[1], v[2])) skel.data[g.linear(v[0], v[1], v[2])] = 1;
  const Grid<float> dist = distance_to_mask(skel);
  double d_o = 0;
  for (const Index3& v : buv.voxels) d_o += dist.data[g.linear(v[0], v[1], v[2])];
  d_o /= static_cast<double>(std::max<std::size_t>(1, buv.voxels.size()));
  pv.d_o = d_o;

  // Layers of interest: w on the shell (squared when step 5 takes the square root).
  std::vector<double> layer_w(M, -1.0);  // the final w of a layer's shell voxel, or -1
  std::vector<Mask> shells;
  for (const auto& l : layers) {
    shells.push_back(layer_shell(l.region, outer));
    const Mask& shell = shells.back();
    LayerReport lr;
    lr.name = l.name;
    double dsum = 0;
    for (std::size_t n = 0; n < shell.data.size(); ++n)
      if (shell.data[n]) {
        dsum += dist.data[n];
        ++lr.shell_voxels;
      }
    if (lr.shell_voxels == 0)
      throw InputError(l.name, "the layer of interest has no voxel inside the outer object");
    // A layer whose region holds the whole outer object (an isovalue below the outer one) has
    // the outer surface as its surface: its w could only be 1, and a w given with @W would be
    // reported but hold nowhere (the outer surface's voxels keep w = 1).
    std::size_t inner = 0;
    for (std::size_t n = 0; n < shell.data.size(); ++n)
      if (shell.data[n]) {
        const std::int32_t m = lat.mass_of_voxel[n];
        inner += m >= 0 && !on_outer[static_cast<std::size_t>(m)];
      }
    if (double(inner) < 0.02 * double(lr.shell_voxels))
      throw InputError(l.name,
                       "the layer's surface is (almost all) the outer surface (" +
                           std::to_string(lr.shell_voxels - inner) + " of its " +
                           std::to_string(lr.shell_voxels) +
                           " voxels): a layer of interest lies inside the outer object, e.g. an "
                           "isovalue above the outer one");
    lr.d_f = dsum / static_cast<double>(lr.shell_voxels);
    lr.user_w = l.w.has_value();
    lr.w = l.w ? *l.w : (d_o > 0 ? lr.d_f / d_o : 0.0);
    // Said in the terms of the anatomy first: d_f / d_o is how the layer's depth is measured.
    if (!(lr.w > 0 && lr.w < 1))
      throw InputError(
          l.name, std::string(lr.w >= 1 ? "the layer lies, on average, as far from the curve-"
                                          "skeleton as the outer surface or farther"
                                        : "the layer reaches the curve-skeleton") +
                      " (its w = d_f / d_o = " + std::to_string(lr.w) +
                      ", outside (0, 1)): a layer of interest must be nested inside the outer "
                      "object, between the skeleton and the outer surface (an isovalue above the "
                      "outer one, a mask of a structure inside it, of the same patient); give "
                      "its w (SPEC@W) if it is nested");
    const double target = opt.adapt_w ? lr.w * lr.w : lr.w;
    for (std::size_t n = 0; n < shell.data.size(); ++n) {
      if (!shell.data[n]) continue;
      const std::int32_t m = lat.mass_of_voxel[n];
      if (m < 0 || on_outer[static_cast<std::size_t>(m)]) continue;
      value[static_cast<std::size_t>(m)][2] = target;
      fixed[static_cast<std::size_t>(m)][2] = true;
      layer_w[static_cast<std::size_t>(m)] = lr.w;
    }
    pv.layers.push_back(lr);
  }
  // Skeleton: w = 0 (where no layer or the outer surface claims the voxel).
  std::vector<std::uint8_t> on_skeleton(M, 0);
  for (std::size_t n = 0; n < skel.data.size(); ++n) {
    if (!skel.data[n]) continue;
    const std::int32_t m = lat.mass_of_voxel[n];
    if (m < 0) continue;
    const auto mi = static_cast<std::size_t>(m);
    on_skeleton[mi] = 1;
    ++pv.skeleton_voxels;
    if (on_outer[mi] || layer_w[mi] >= 0) continue;
    value[mi][2] = 0;
    fixed[mi][2] = true;
  }
  // Voxels next to the cut: u, v of their seam side (the first cut spring, in order, decides).
  std::vector<std::unordered_map<std::size_t, double>> arc_of(buv.seam_sides.size());
  for (std::size_t p = 0; p < buv.seam_sides.size() && p < cut.seam.paths.size(); ++p) {
    const auto& vox = cut.seam.paths[p].voxels;
    for (std::size_t k = 0; k < vox.size(); ++k)
      arc_of[p].emplace(g.linear(vox[k][0], vox[k][1], vox[k][2]), buv.seam_sides[p].arc[k]);
  }
  std::vector<std::uint8_t> near_cut(M, 0);
  // Jumps: the springs across the cut rejoin the lattice of step 4 with a load of -J on the
  // mass on one side and +J on the other (relax.h), J the difference of the two sides' uv at the
  // spring's crossing, so that at rest x_b - x_a = J across the cut.
  const bool jump = !opt.hold_cut_uv && opt.relax.law == SpringLaw::hooke;
  // u is periodic only across a single seam path (its two sides are u = 0 and u = 1); a seam
  // tree's sides lie on different edges of the square, which are not identified.
  const bool wrap_u = jump && buv.seam_sides.size() == 1;
  SpringLattice joined;
  std::vector<Vec3> load;
  if (jump) {
    // What relax() reads of a lattice: its masses and springs (not the voxel map or the cut).
    joined.geom = lat.geom;
    joined.masses = lat.masses;
    joined.springs.reserve(lat.springs.size() + lat.cut_springs.size());
    joined.springs = lat.springs;
    load.assign(M, Vec3{0, 0, 0});
  }
  for (const CutSpring& cs : lat.cut_springs) {
    if (jump) {
      const auto a = static_cast<std::size_t>(cs.a), b = static_cast<std::size_t>(cs.b);
      const Vec3 xa = to_vec(lat.masses[a]), xb = to_vec(lat.masses[b]);
      const CutSide sa = cut_side(cut, arc_of, xa, xb, cs.triangle),
                    sb = cut_side(cut, arc_of, xb, xa, cs.triangle);
      near_cut[a] = near_cut[b] = 1;
      if (static_cast<std::size_t>(sa.path) >= buv.seam_sides.size()) continue;
      const auto& side = buv.seam_sides[static_cast<std::size_t>(sa.path)];
      const auto ua = side_uv_at(side, sa.side, sa.t), ub = side_uv_at(side, sb.side, sb.t);
      for (int c = 0; c < 2; ++c) {
        load[a][static_cast<std::size_t>(c)] -= ub[c] - ua[c];
        load[b][static_cast<std::size_t>(c)] += ub[c] - ua[c];
      }
      joined.springs.push_back({cs.a, cs.b});  // a < b, merged in below
      // v is still held next to the cut: it is not periodic, and the seam's v carried along the
      // cut sheet is what keeps the nested layers' v spread like the outer surface's (the
      // harmonic extension alone pulls it towards its mean inside: on the 48^3 onion the core's
      // uv covered 40 % of the square with v free, 95 % with it held here).
      const std::array<double, 2> own[2] = {ua, ub};
      for (int e = 0; e < 2; ++e) {
        const std::size_t m = e == 0 ? a : b;
        if (on_outer[m] || on_skeleton[m] || fixed[m][1]) continue;
        value[m][1] = own[e][1];
        fixed[m][1] = true;
        ++pv.cut_adjacent;  // as held: the voxels whose v (and, held, u) came from the cut
      }
      continue;
    }
    for (int e = 0; e < 2; ++e) {
      const std::int32_t m = e == 0 ? cs.a : cs.b, o = e == 0 ? cs.b : cs.a;
      const auto mi = static_cast<std::size_t>(m);
      near_cut[mi] = 1;
      if (on_outer[mi] || on_skeleton[mi] || fixed[mi][0]) continue;
      const CutSide s = cut_side(cut, arc_of, to_vec(lat.masses[mi]),
                                 to_vec(lat.masses[static_cast<std::size_t>(o)]), cs.triangle);
      if (static_cast<std::size_t>(s.path) >= buv.seam_sides.size()) continue;
      const auto uv = side_uv_at(buv.seam_sides[static_cast<std::size_t>(s.path)], s.side, s.t);
      value[mi][0] = uv[0];
      value[mi][1] = uv[1];
      fixed[mi][0] = fixed[mi][1] = true;
      ++pv.cut_adjacent;
    }
  }
  // Initial guess of w: the skeleton distance over d_o.
  for (std::size_t m = 0; m < M; ++m)
    if (!fixed[m][2]) {
      const Index3& v = lat.masses[m];
      value[m][2] =
          std::clamp(dist.data[g.linear(v[0], v[1], v[2])] / std::max(d_o, 1e-9), 0.0, 1.0);
    }

  // Step 4.  <u, v> on uniform springs, w on springs of stiffness 1 / max(1, d)^alpha (d: the
  // mean skeleton distance of the spring's ends).  With Hooke springs one call does both (they
  // decouple; the islands and neighbour lists are shared); cubic springs relax <u, v> first, with
  // w held at 0 so that their lengths are measured in <u, v> only, then w on Hooke springs.
  // With the jumps, w too is solved on the joined lattice: w has no seam.  Its springs in the
  // cut lattice's order (by first mass), so that relax() fills its neighbour lists in one pass:
  // the kept ones are in it already, the cut ones sorted and merged in.
  if (jump) {
    const auto by_first = [](const std::array<std::int32_t, 2>& p,
                             const std::array<std::int32_t, 2>& q) { return p[0] < q[0]; };
    const auto mid = joined.springs.begin() + static_cast<std::ptrdiff_t>(lat.springs.size());
    std::stable_sort(mid, joined.springs.end(), by_first);
    std::inplace_merge(joined.springs.begin(), mid, joined.springs.end(), by_first);
  }
  const SpringLattice& lat4 = jump ? joined : lat;
  std::vector<double> w_stiffness;
  if (opt.w_stiffness_exponent != 0) {
    w_stiffness.resize(lat4.springs.size());
    for (std::size_t s = 0; s < lat4.springs.size(); ++s) {
      const Index3 &a = lat4.masses[static_cast<std::size_t>(lat4.springs[s][0])],
                   &b = lat4.masses[static_cast<std::size_t>(lat4.springs[s][1])];
      const double d =
          0.5 * (dist.data[g.linear(a[0], a[1], a[2])] + dist.data[g.linear(b[0], b[1], b[2])]);
      const double dc = std::max(1.0, d);
      w_stiffness[s] = opt.w_stiffness_exponent == 3.0
                           ? 1.0 / (dc * dc * dc)  // the default, without pow's cost
                           : std::pow(dc, -opt.w_stiffness_exponent);
    }
  }
  RelaxResult ruv, rr;
  if (opt.relax.law == SpringLaw::hooke) {
    RelaxOptions ro = opt.relax;
    ro.spring_weight = std::move(w_stiffness);
    ro.weighted_coordinates = {false, false, true};
    ro.force = std::move(load);
    rr = relax(lat4, value, fixed, ro, [&](std::string_view, double f) { report("relax", f); });
  } else {
    std::vector<std::array<bool, 3>> fixed_uv = fixed;
    std::vector<Vec3> value_uv = value;
    for (std::size_t m = 0; m < M; ++m) {
      fixed_uv[m][2] = true;
      value_uv[m][2] = 0;
    }
    ruv = relax(lat, value_uv, fixed_uv, opt.relax,
                [&](std::string_view, double f) { report("relax uv", f); });
    std::vector<std::array<bool, 3>> fixed_w = fixed;
    std::vector<Vec3> value_w = value;
    for (std::size_t m = 0; m < M; ++m) {
      fixed_w[m][0] = fixed_w[m][1] = true;
      value_w[m][0] = ruv.x[m][0];
      value_w[m][1] = ruv.x[m][1];
    }
    RelaxOptions rw = opt.relax;
    rw.law = SpringLaw::hooke;
    rw.spring_weight = std::move(w_stiffness);
    rr =
        relax(lat, value_w, fixed_w, rw, [&](std::string_view, double f) { report("relax w", f); });
  }
  pv.quality.relative_residual = std::max(ruv.relative_residual, rr.relative_residual);
  pv.quality.islands = std::max(ruv.islands, rr.islands);
  pv.quality.iterations = ruv.iterations + rr.iterations;
  pv.seconds_relax_uv = opt.relax.law == SpringLaw::hooke ? 0.0 : ruv.seconds;  // 0: one call
  pv.seconds_relax_w = rr.seconds;
  pv.seconds_solve = ruv.solve_seconds + rr.solve_seconds;
  pv.seconds_relax = seconds_since(t0);

  // Step 5, and the volume.
  t0 = Clock::now();
  const std::size_t NV = g.voxel_count();
  pv.u.assign(NV, 0.f);
  pv.v.assign(NV, 0.f);
  pv.w.assign(NV, 0.f);
  pv.valid.assign(NV, 0);
  std::vector<Vec3> x = rr.x;
  for (std::size_t m = 0; m < M; ++m) {
    // u is periodic (u = 1 is the seam's u = 0): with the jumps it runs a little past 0 or 1
    // next to the cut, and is taken modulo 1 there (clamped, it would stand still).  v and w
    // are not periodic.
    if (wrap_u)
      x[m][0] -= std::floor(x[m][0]);
    else
      x[m][0] = std::clamp(x[m][0], 0.0, 1.0);
    for (int c = 1; c < 3; ++c) x[m][c] = std::clamp(x[m][c], 0.0, 1.0);
    if (opt.adapt_w) x[m][2] = std::sqrt(x[m][2]);
    if (layer_w[m] >= 0) x[m][2] = layer_w[m];  // exactly (sqrt of the square may differ in ulps)
    const Index3& v = lat.masses[m];
    const std::size_t n = g.linear(v[0], v[1], v[2]);
    pv.u[n] = static_cast<float>(x[m][0]);
    pv.v[n] = static_cast<float>(x[m][1]);
    pv.w[n] = static_cast<float>(x[m][2]);
    pv.valid[n] = 1;
  }
  pv.seconds_adapt = seconds_since(t0);

  // Quality.
  t0 = Clock::now();
  report("quality", 0);
  // Kept springs per mass as an 18-bit mask (bit 2 o + 0: +offset o, bit 2 o + 1: -offset o).
  const auto& offs = spring_offsets();
  std::vector<std::uint32_t> kept(M, 0);
  for (const auto& s : lat.springs) {
    const Index3 &a = lat.masses[static_cast<std::size_t>(s[0])],
                 &b = lat.masses[static_cast<std::size_t>(s[1])];
    const Index3 d{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    for (std::size_t o = 0; o < offs.size(); ++o)
      if (offs[o] == d) {
        kept[static_cast<std::size_t>(s[0])] |= 1u << (2 * o);
        kept[static_cast<std::size_t>(s[1])] |= 1u << (2 * o + 1);
      }
  }
  // Face offsets are the spring offsets (1,0,0), (0,1,0), (0,0,1).
  std::array<std::size_t, 3> face{};
  for (std::size_t o = 0; o < offs.size(); ++o)
    for (int a = 0; a < 3; ++a) {
      Index3 e{0, 0, 0};
      e[static_cast<std::size_t>(a)] = 1;
      if (offs[o] == e) face[static_cast<std::size_t>(a)] = o;
    }
  // 2-voxel bands around the skeleton and the cut.
  Mask band_seed;
  band_seed.geom = g;
  band_seed.data.assign(NV, 0);
  for (std::size_t m = 0; m < M; ++m)
    if (on_skeleton[m] || near_cut[m]) {
      const Index3& v = lat.masses[m];
      band_seed.data[g.linear(v[0], v[1], v[2])] = 1;
    }
  const Grid<float> band_d2 = squared_distance_to_mask(band_seed);
  std::vector<double> det(M, 0.0);
  std::vector<std::uint8_t> measured(M, 0);
  double det_sum = 0;
  for (std::size_t m = 0; m < M; ++m) {
    const Index3& v = lat.masses[m];
    const std::size_t n = g.linear(v[0], v[1], v[2]);
    if (band_d2.data[n] <= 8.0f) continue;  // within 2 voxels (Chebyshev) of skeleton or cut
    bool ok = true;
    for (int a = 0; a < 3 && ok; ++a) {
      const std::size_t o = face[static_cast<std::size_t>(a)];
      ok = (kept[m] >> (2 * o) & 1u) && (kept[m] >> (2 * o + 1) & 1u);
    }
    if (!ok) continue;
    double J[3][3];
    for (int a = 0; a < 3; ++a) {
      Index3 lo = v, hi = v;
      lo[static_cast<std::size_t>(a)] -= 1;
      hi[static_cast<std::size_t>(a)] += 1;
      const auto ml = static_cast<std::size_t>(mass_at(lo)),
                 mh = static_cast<std::size_t>(mass_at(hi));
      for (int c = 0; c < 3; ++c) {
        double d = x[mh][c] - x[ml][c];
        if (c == 0 && wrap_u) d -= std::round(d);  // across the wrap: the period taken off
        J[c][a] = d / (2 * g.spacing[a]);
      }
    }
    det[m] = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) -
             J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
             J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
    measured[m] = 1;
    det_sum += det[m] > 0 ? 1.0 : (det[m] < 0 ? -1.0 : 0.0);
  }
  const double orient = det_sum >= 0 ? 1.0 : -1.0;
  // The surfaces where 2D textures show: the outer surface and the layers' shells.  Deep inside
  // a layer, <u,v> is the harmonic mean of what surrounds it, its gradients are small and its
  // frame turns freely; a flip there folds only what a w range textures inside the region.
  Mask surface_seed;
  surface_seed.geom = g;
  surface_seed.data.assign(NV, 0);
  for (std::size_t m = 0; m < M; ++m)
    if (on_outer[m] || layer_w[m] >= 0) {
      const Index3& v = lat.masses[m];
      surface_seed.data[g.linear(v[0], v[1], v[2])] = 1;
    }
  const Grid<float> surface_d2 = squared_distance_to_mask(surface_seed);
  std::size_t counted = 0, flipped = 0, near = 0, near_flipped = 0;
  pv.jacobian.assign(NV, 0);
  for (std::size_t m = 0; m < M; ++m)
    if (measured[m]) {
      ++counted;
      const bool f = det[m] * orient <= 0;
      flipped += f;
      const Index3& v = lat.masses[m];
      const std::size_t n = g.linear(v[0], v[1], v[2]);
      pv.jacobian[n] = f ? 2 : 1;
      if (surface_d2.data[n] <= 8.0f) {  // within 2 voxels (Chebyshev)
        ++near;
        near_flipped += f;
      }
    }
  // The same per surface: the outer one, and each layer's shell (the layers' masses by shell).
  auto near_one = [&](const Mask& seed, std::size_t& voxels) {
    const Grid<float> d2 = squared_distance_to_mask(seed);
    std::size_t n_near = 0, n_flipped = 0;
    for (std::size_t m = 0; m < M; ++m)
      if (measured[m]) {
        const Index3& v = lat.masses[m];
        if (d2.data[g.linear(v[0], v[1], v[2])] > 8.0f) continue;
        ++n_near;
        n_flipped += det[m] * orient <= 0;
      }
    voxels = n_near;
    return n_near ? static_cast<double>(n_flipped) / static_cast<double>(n_near) : 0.0;
  };
  {
    Mask outer_seed;
    outer_seed.geom = g;
    outer_seed.data.assign(NV, 0);
    for (std::size_t m = 0; m < M; ++m)
      if (on_outer[m]) {
        const Index3& v = lat.masses[m];
        outer_seed.data[g.linear(v[0], v[1], v[2])] = 1;
      }
    pv.quality.flipped_near_outer = near_one(outer_seed, pv.quality.near_outer_voxels);
  }
  for (std::size_t i = 0; i < shells.size() && i < pv.layers.size(); ++i)
    pv.layers[i].flipped_near = near_one(shells[i], pv.layers[i].near_voxels);
  pv.quality.near_surface_voxels = near;
  pv.quality.flipped_near_surfaces =
      near ? static_cast<double>(near_flipped) / static_cast<double>(near) : 0.0;
  pv.quality.jacobian_voxels = counted;
  pv.quality.flipped_fraction =
      counted ? static_cast<double>(flipped) / static_cast<double>(counted) : 0.0;
  // w monotone along the skeleton distance, over kept face springs.
  std::size_t pairs = 0, monotone = 0;
  for (const auto& s : lat.springs) {
    const Index3 &a = lat.masses[static_cast<std::size_t>(s[0])],
                 &b = lat.masses[static_cast<std::size_t>(s[1])];
    if (std::abs(b[0] - a[0]) + std::abs(b[1] - a[1]) + std::abs(b[2] - a[2]) != 1) continue;
    const double dd = dist.data[g.linear(b[0], b[1], b[2])] - dist.data[g.linear(a[0], a[1], a[2])];
    if (std::abs(dd) < 0.5) continue;
    ++pairs;
    const double dw = x[static_cast<std::size_t>(s[1])][2] - x[static_cast<std::size_t>(s[0])][2];
    monotone += dw * dd > 0;
  }
  pv.quality.w_monotone_fraction =
      pairs ? static_cast<double>(monotone) / static_cast<double>(pairs) : 1.0;
  // Coverage per layer.
  for (std::size_t li = 0; li < layers.size(); ++li) {
    const Mask& shell = shells[li];
    std::vector<std::array<double, 2>> uv;
    for (std::size_t n = 0; n < shell.data.size(); ++n)
      if (shell.data[n]) uv.push_back({pv.u[n], pv.v[n]});
    pv.layers[li].uv_coverage = coverage(uv);
  }
  report("quality", 1);
  pv.seconds_quality = seconds_since(t0);
  return pv;
}

}  // namespace strata
