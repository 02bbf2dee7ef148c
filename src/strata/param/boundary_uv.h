#pragma once
// Step 3 of the paper (§3.3): the <u, v> coordinates of the outer surface, cut open along the seam
// tree, mapped into the unit square (docs/algorithms.md §2).
//
// Method, as implemented:
//  1. Surface graph.  The vertices are the outer-surface voxels (outer_surface()).  The edges are
//     the cut lattice's kept springs whose both ends are surface voxels.  Springs between surface
//     voxels that the cut removed are not edges, except as in 2.  Nor are (separate_sides, the
//     default) springs between non-seam surface voxels on opposite sides of a structure two
//     voxels thin (up to three where oblique; an ear's flap): their directions to the outside make
//     an angle above 120 degrees.  Such a spring runs through the object, not along its surface,
//     and joined the two faces of the flap as neighbours.  Cranium skin: 257 springs left out (uv
//     moved by more than 0.02 at 16 surface voxels, all at the left ear); `strata eval`'s Sander
//     L2 without the worst 0.1 % of area 2.30 -> 1.805, median 1.241 -> 1.238, flipped triangles
//     12169 -> 11823 (docs/eval.md); the tooth has no such springs (unchanged).  A flap one
//     voxel thick has a single uv per voxel and stays folded in the read-back.
//  2. Seam sides.  Every seam voxel s (every voxel of the seam path, end nodes included) is split
//     into copy A, which keeps the kept springs of s (by the crossing rule of spring_lattice.h a
//     voxel on the cut sheet counts as on its positive side: A is the positive side), and copy B,
//     which gets the removed springs from s to non-seam surface neighbours.  The graph is then a
//     disc whose boundary is the seam traversed on both sides.
//  3. Boundary loop (single seam path only): the A copies along the path from nodes[a] to
//     nodes[b], then the B copies back.
//  4. Square.  Chord length (world units) along the path, normalized to [0, 1], is the v of both
//     copies of a seam voxel; side A is u = 0 and side B is u = 1.  The two degenerate arcs of the
//     loop (A(end) -> B(end), zero length in 3D) are the edges v = 0 and v = 1.  So the copies of
//     every seam voxel are consistent: equal v, u = 0 and u = 1.
//  5. Solve.  Uniform-weight graph Laplacian (convex combination), Dirichlet data on the loop,
//     each coordinate separately, Eigen SimplicialLDLT.
//     - u: the loop is fixed (u = 0 on A, u = 1 on B).  No virtual boundary in u: a free u on the
//       seam cannot keep u_B = u_A + 1 inside [0, 1].
//     - v, virtual_layers = 0: the loop is fixed (v = chord length); a plain Tutte/Floater map.
//     - v, virtual_layers >= 1 (default 1): the virtual boundary of Lee, Kim, Lee (2002) in v only,
//       with seam consistency kept by substitution: the two copies of a seam voxel share ONE v
//       unknown (so in v the graph is the uncut surface graph; the removed surface springs that
//       touch a seam voxel are edges again).  `virtual_layers` rings of virtual vertices lie
//       outside the loop, one per loop vertex; ring-1 vertex i is joined to loop vertices i and
//       i + 1, ring-k vertex i to ring-(k-1) vertices i and i + 1, and every ring vertex i to ring
//       vertex i + 1, all with weight virtual_weight (real edges weigh 1).  The outermost ring is
//       fixed at the loop's chord-length v; the loop's v floats.  v is finally rescaled affinely
//       so that its range over the surface is exactly [0, 1] (equal v of the copies survives).
//     Free vertices in a component of the graph without any Dirichlet vertex (none on the
//     phantoms) are pinned at 0.5 and counted in `islands`.
//  6. Reweighting (stretch_rounds, default 1; the paper's uniform map is 0).  A uniform-weight
//     map squeezes protrusions exponentially: on the cranium's ears and nose uv triangles of
//     area 1e-13, on the tooth's crown large checkerboard squares.  Each round divides the
//     weight of every real edge (a, b) by (sigma_a sigma_b)^eta and solves both coordinates
//     again (warm-started), sigma being the rms ratio of 3D to uv edge length at a voxel over
//     its edges, relative to the geometric mean: the stretch-minimizing parametrization of
//     Yoshizawa, Belyaev and Seidel (2004) in a symmetric form.  Measured by `strata eval`
//     (Sander's L2 of the read-back isosurface, trimmed by the worst 0.1 % of area / median):
//     cranium skin 4.42 / 1.457 -> 2.30 / 1.241, tooth 10.0 / 4.29 -> 3.37 / 2.39, dentin
//     13.4 / 4.86 -> 4.95 / 2.69, for 12-15 % more flipped triangles on the skin surfaces
//     (docs/param.md); more rounds or eta = 1 lower the median further and fold more.
//
// Seam trees with forks (two or more paths), boundary_uv_tree.cpp:
//  1. Euler tour.  The disc's boundary walks around the tree with the tree on its right (seen
//     from outside).  The cut geometry's winding makes the positive side of path i (where its
//     kept springs go) the left of the walk from nodes[a] to nodes[b]: that walk is side A, the
//     walk back is side B.  At a seam node the walk turns into the next path clockwise around the
//     outward normal (angles of the paths' first few voxels in the tangent plane), and at a leaf
//     it turns back.  The tour visits every path once per side; it starts at the first leaf.
//     Where paths leave a fork close together or bend at once, the angles misorder them and a
//     whole branch folds over on the square; so each fork's cyclic order is then chosen, fork
//     after fork (a greedy search, at most 4 passes), as the one that lowers the tour's spread: the
//     distance along the tour between the visits that neighbouring voxels beside the seam see (3.),
//     summed (seam_nodes_reordered counts the forks changed).  A node's own neighbours see the node
//     visit nearest on the tour to what they and their neighbours see along the paths.
//  2. Square.  Chord length along the tour, normalized to [0, 4), runs counter-clockwise around
//     the unit square's perimeter from (0, 0): every visit of a seam voxel gets its own point of
//     the perimeter, so the sides of a path are distinct edges of the square and both u and v
//     jump across the seam (unlike the single path, whose sides differ in u only).
//  3. Neighbours.  A non-seam surface voxel sees a seam voxel inside a path as its A visit when
//     their spring is kept, as its B visit when it was cut; a seam node as the visit whose wedge
//     (between the arriving and the leaving path, clockwise) contains the neighbour's angle.
//  4. Solve.  The tour is fixed in both u and v (a Tutte/Floater map of the disc; the virtual
//     boundary is not used here, since a floating tour cannot keep the visits of a seam voxel on
//     corresponding points of the square's edges), then reweighted as the single path's (6.),
//     a visit standing for its seam voxel.
// Throws InputError when the tour does not close (a seam tree that is not a tree on the surface).
//
// Limitations: the map is not guaranteed one-to-one (the voxel surface graph is not a planar
// triangulation).  For a single seam path the end nodes are degenerate: each stands for a whole
// edge of the square (v = 0, v = 1), so in u they are no neighbours of anything (their
// neighbours' u floats, a Neumann end), and in v they are single Dirichlet points, so few voxels
// reach v < 0.1 or v > 0.9 (10 x 10 coverage of the square: sphere 40 87 %, cylinder 48 90 %).
#include <array>
#include <cstdint>
#include <vector>

#include "strata/cut/volumetric_cut.h"
#include "strata/volume/grid.h"

namespace strata {

struct BoundaryUvOptions {
  int virtual_layers = 1;       ///< rings of virtual vertices (v only); 0: fixed loop in v too
  double virtual_weight = 1.0;  ///< weight of the virtual edges (> 0); real edges weigh 1
  /// Rounds of stretch-minimizing reweighting after the uniform map (single paths and forked
  /// trees; 0: the uniform-weight map alone, as the paper), and the exponent eta of each round's
  /// factor; see "6. Reweighting" above.
  int stretch_rounds = 1;
  double stretch_exponent = 0.5;
  /// Leave out the springs between surface voxels on opposite sides of a structure a few
  /// voxels thin (ears, roots): see "1. Surface graph" above.
  bool separate_sides = true;
  /// The u and v systems are solved at once on two threads unless this is 1 (0: all cores, at
  /// most 2 used); the result is the same.
  int threads = 0;
  /// Forked trees: choose each fork's turns by the tour's spread (below); false keeps the
  /// paths' angles alone (before session 18; for the benchmark's comparison).
  bool choose_turns = true;
};

/// The (u, v) of both sides of one seam path, per path voxel (nodes[a] first).  Side 0 (A) is
/// the cut sheet's positive side (the kept springs of the seam voxels), side 1 (B) the other.
/// Step 4 fixes the voxels next to the cut to these values, interpolated at their seam position.
struct SeamSideUv {
  std::vector<double> arc;                                 ///< chord length along the path, 0..1
  std::array<std::vector<std::array<double, 2>>, 2> side;  ///< [A/B][path voxel]
};

struct BoundaryUv {
  std::vector<Index3> voxels;             ///< outer-surface voxels (scan order)
  std::vector<std::array<double, 2>> uv;  ///< per surface voxel; seam voxels: their A copy
  /// Single path only (empty for trees): per surface voxel an index into copy_uv, or -1.
  std::vector<std::int32_t> seam_copy;
  std::vector<std::array<double, 2>> copy_uv;  ///< uv of the B (negative-side) copy of each seam
                                               ///< voxel, in seam-path order (single path only)
  std::vector<SeamSideUv> seam_sides;          ///< per seam path
  double relative_residual = 0;                ///< worst |b - A x| / |b| over the two solves
  std::size_t islands = 0;                     ///< free vertices pinned (see above)
  /// Forked trees: seam nodes whose turns the tour's spread changed from the paths' angles (1.).
  std::size_t seam_nodes_reordered = 0;
  std::size_t separated_springs = 0;  ///< left out across thin structures (separate_sides)
  /// The outer surface's own fold (surface_fold below), measured as the step ends.
  double folded_fraction = 0;
  std::size_t fold_voxels = 0;  ///< surface voxels it was measured at
};

/// How much of the outer surface's map folds over: at every surface voxel off the seam, the
/// least-squares Jacobian of (u, v) against the tangent plane (outward normal from the voxel's
/// background neighbours) over its surface-graph neighbours off the seam (kept springs, not
/// across a thin structure); `fraction` is the share of those voxels whose Jacobian's sign is
/// the minority's, or zero (a patch collapsed to a point in uv).  A fork's wrong turn or a cut that
/// does not open its sides mirrors whole regions of the square; the voxels' uvw frames near the
/// surface (ParamQuality's flipped_near_surfaces) then flip with it, so this figure judges a seam
/// tree from step 3 alone, before the relaxation (PipelineOptions::search_open).
struct SurfaceFold {
  double fraction = 0;
  std::size_t voxels = 0;  ///< measured (with at least two independent neighbour directions)
};
/// Throws InputError("boundary uv", ...) when `uv` or the cut's lattice is not of `outer`.
SurfaceFold surface_fold(const Mask& outer, const Cut& cut, const BoundaryUv& uv);

/// Throws InputError("boundary uv", ...) when the seam tree has no path, a seam voxel is not on
/// the outer surface, the Euler tour of a forked tree does not close, or an option is out of
/// range.  The virtual boundary options apply to the single seam path, the reweighting to both.
/// Deterministic.
BoundaryUv boundary_uv(const Mask& outer, const Cut& cut, const BoundaryUvOptions& opt = {});

}  // namespace strata
