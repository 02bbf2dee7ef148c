#pragma once
// Steps 3-5 of the paper (§3.3): the <u, v, w> of every object voxel.
//
//  3. <u, v> of the outer surface (boundary_uv.h), and of the voxels next to the cut: a voxel at
//     one end of a spring the cut removed lies on one side of the crossed triangle (the lattice's
//     rule: on the plane counts as the positive side A) and at a seam position t (the crossing
//     point's barycentric weights over the triangle's seam vertices, each at its chord-length
//     position along the seam path); its <u, v> is that side's seam <u, v> at t.  So the cut sheet
//     maps onto the square's boundary: for a single seam path its sides are u = 0 and u = 1.
//  4. The relaxation (relax.h) of the cut lattice with, as in algorithms.md §3.1:
//       outer-surface voxels  u, v, w fixed (w = 1);
//       voxels next to the cut u, v fixed (not the skeleton's voxels, where u is undefined);
//       skeleton voxels        w = 0;
//       layers of interest     w fixed on the layer's shell (the voxels of its solid region,
//                              solid_layer_region, with a 6-neighbour outside it) at d_f / d_o: the
//                              mean distance to the skeleton over the shell's voxels over that over
//                              the outer surface's (voxel units), or the w the user gives.
//     The paper fixes u, v on a layer's boundary once known; here the whole volume is one
//     joint relaxation, in which the layer's u, v are the equilibrium itself (fixing them at
//     those values and relaxing again would change nothing).  Springs across a layer's shell are
//     kept, so the <u, v> of nested layers are synchronized through the interior springs.
//  5. w adaption: w <- sqrt(w) (the paper's "quadratic" mass density of a genus-0 object).  The
//     layers are fixed at w_f^2 in step 4 so that they end at the w they were given.
//
// Quality (ParamQuality): the relaxation's relative residual; `flipped_fraction`, the voxels
// whose uvw Jacobian (central differences over kept face springs) has a sign other than the
// majority's (det <= 0 after orienting by the majority; the natural map of a left-handed uvw frame
// has det < 0 everywhere, so the sign of the majority is the map's orientation), outside 2-voxel
// bands around the skeleton and the cut; w monotonicity: the fraction of kept face springs whose
// ends differ in skeleton distance by half a voxel or more and whose w differs in the same
// direction; and the coverage of a 10 x 10 grid of [0,1]^2 by each layer's shell uv.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "strata/cut/volumetric_cut.h"
#include "strata/param/boundary_uv.h"
#include "strata/param/relax.h"
#include "strata/skeleton/skeleton_tree.h"
#include "strata/util/progress.h"
#include "strata/volume/grid.h"

namespace strata {

/// A layer of interest: its region (voxels inside the layer's boundary, on the outer mask's
/// grid) and, optionally, the w the user gives it.
struct LayerOfInterest {
  std::string name;  ///< as given (e.g. "iso:1500"); reports and the JSON name it
  Mask region;
  std::optional<double> w;  ///< in (0, 1); unset: d_f / d_o
};

struct ParamOptions {
  RelaxOptions relax{};
  BoundaryUvOptions boundary{};
  bool adapt_w = true;  ///< step 5 (sqrt); off: the relaxation's w as is
  /// alpha: the w springs have stiffness 1 / max(1, d)^alpha, d the skeleton distance (voxels).
  /// 0 gives the paper's uniform springs, whose exact equilibrium is harmonic (logarithmic around
  /// a curve skeleton: w > 0.9 at a quarter of a cylinder's radius); 3 (the default) makes w grow
  /// with d^2 around a point skeleton (d^3 around a long line), so step 5's square root makes it
  /// linear in a ball (r^1.5 around a line; see docs/param.md); 2 does the same for a line.
  double w_stiffness_exponent = 3.0;
  /// Step 3's uv of the cut: held (the paper's reading: every voxel next to the cut takes its
  /// seam side's uv), or, by default, the springs across the cut kept with the seam's jump (u
  /// on one side is u on the other plus the two sides' difference, 1 across a single seam
  /// path): the voxels next to the cut relax too, so that u runs on across the seam at its own
  /// rate (held, two or three voxels in a row across a staircase sheet kept the same u, a band
  /// where a texture stood still).  The cubic law always holds them.
  bool hold_cut_uv = false;
};

struct LayerReport {
  std::string name;
  double w = 0;         ///< the layer's final w
  bool user_w = false;  ///< given by the user (else d_f / d_o)
  double d_f = 0;       ///< mean skeleton distance of the shell (voxels)
  std::size_t shell_voxels = 0;
  double uv_coverage = 0;  ///< of a 10 x 10 grid by the shell's uv
  /// ParamQuality::flipped_near_surfaces of this layer's shell alone (and its voxels counted):
  /// where the flips near the surfaces are.
  double flipped_near = 0;
  std::size_t near_voxels = 0;
};

struct ParamQuality {
  double relative_residual = 0;
  double flipped_fraction = 0;
  std::size_t jacobian_voxels = 0;  ///< voxels the flipped fraction was measured over
  /// The flipped fraction of those within 2 voxels of the outer surface or a layer of interest's
  /// shell, where 2D textures show (0 when none was measured there).
  double flipped_near_surfaces = 0;
  std::size_t near_surface_voxels = 0;
  double flipped_near_outer = 0;  ///< the same within 2 voxels of the outer surface alone
  std::size_t near_outer_voxels = 0;
  double w_monotone_fraction = 0;
  double outer_uv_coverage = 0;          ///< of a 10 x 10 grid by the outer surface's uv
  double boundary_residual = 0;          ///< step 3's solve
  std::size_t separated_springs = 0;     ///< step 3: surface springs left out across thin parts
  std::size_t seam_nodes_reordered = 0;  ///< step 3: forks whose turns the tour spread chose
  double outer_folded = 0;  ///< step 3: the outer surface's map folded over (surface_fold)
  std::size_t islands = 0;  ///< components pinned by the relaxation (relax.h)
  int iterations = 0;
};

/// The parametrization volume: per voxel u, v, w in [0, 1] and valid = 1 on the object.
struct ParamVolume {
  Geometry geom;
  std::vector<float> u, v, w;
  std::vector<std::uint8_t> valid;
  /// Per voxel, the sign of the uvw frame's Jacobian that ParamQuality::flipped_fraction counts:
  /// 0 not measured (off the object, within 2 voxels of the skeleton or the cut, or without all
  /// six face neighbours), 1 as the majority's, 2 flipped.  strata parametrize --keep-stages
  /// writes it as flipped.nrrd, to see where the map folds.
  std::vector<std::uint8_t> jacobian;
  double d_o = 0;  ///< mean skeleton distance of the outer surface (voxels)
  std::vector<LayerReport> layers;
  ParamQuality quality;
  /// Voxels next to the cut: held at their seam side's uv (ParamOptions::hold_cut_uv) or joined
  /// across it by the seam's jump.
  std::size_t cut_adjacent = 0;
  std::size_t skeleton_voxels = 0;
  double seconds_boundary_uv = 0, seconds_relax = 0, seconds_adapt = 0, seconds_quality = 0;
  /// The relaxations (one call with Hooke springs: relax_uv = 0; cubic: u, v, then w) and, within
  /// them, the linear solves themselves.
  double seconds_relax_uv = 0, seconds_relax_w = 0, seconds_solve = 0;
};

/// Steps 3-5.  `outer` is the object, `skeleton` its skeleton tree (or that of an inner layer),
/// `cut` the volumetric cut of `outer`.  Throws InputError when a layer is not on the outer's grid,
/// is empty inside the outer mask, has a user w outside (0, 1), or the layers' w are not nested
/// in order of the regions' sizes.  Reports progress("boundary uv" | "relax" | "quality", f).
/// Deterministic.  `step3`: step 3's result for this outer mask and cut where the caller has
/// already computed it with opt.boundary (the pipeline's search for a skeleton opening does);
/// else it is computed here.
ParamVolume parametrize(const Mask& outer, const SkeletonTree& skeleton, const Cut& cut,
                        const std::vector<LayerOfInterest>& layers, const ParamOptions& opt = {},
                        const ProgressFn& progress = {}, const BoundaryUv* step3 = nullptr);

/// The region a layer of interest encloses inside the outer object: the outer voxels that the
/// outer object's background cannot reach without crossing `region` (6-connected).  Unlike
/// fill_cavities, the grid's border is no background here: a scan that ends inside the head (the
/// cranium CT's field of view cuts the skull at the bottom) still has the brain inside the skull
/// where the skull meets the border.  A layer of interest is a nested genus-0 surface (the onion
/// model), so its cavities (the tooth's pulp inside the dentin) are inside it too.
Mask solid_layer_region(const Mask& region, const Mask& outer);

/// Fraction of the skeleton tree's voxels outside `region` (0 when it lies inside).  Where the
/// skeleton of the outer surface leaves the innermost layer, the paper (§5.1) computes the
/// skeleton from that layer instead.
double skeleton_outside_fraction(const SkeletonTree& skeleton, const Mask& region);

}  // namespace strata
