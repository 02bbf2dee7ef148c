#pragma once
// §5.2: "we have read back the <u,v> coordinates for each vertex of the isosurface from the
// parametrization volume".  Each vertex is sampled with the renderer's seam-aware trilinear
// filter (render/cpu_sampler.h, §7.1 of docs/algorithms.md): the reference side is the valid
// cell corner nearest to the vertex, so a vertex next to the seam reads the values of its own
// side, never a blend of both.
#include <cstddef>
#include <vector>

#include "strata/eval/mesh.h"
#include "strata/eval/stretch.h"
#include "strata/render/uvw.h"

namespace strata::eval {

struct SurfaceUv {
  std::vector<Vec2> uv;            ///< per vertex
  std::vector<bool> vertex_valid;  ///< a valid corner in the vertex's cell
  /// Per triangle.  seam: its vertices read uv from different sides of the seam (some |du| or
  /// |dv| between two of them >= tau, the seam-aware filter's own test), or the filter had to
  /// leave out corners of the other side at one of them: next to the seam the filter
  /// extrapolates from one side, constant across the seam's direction, which collapses
  /// triangles in uv, so the cut is the band of cells the seam passes through.  invalid: a
  /// vertex whose cell has corners without a parametrization (outside the padded region).
  std::vector<bool> seam, invalid;
  std::size_t seam_triangles = 0, invalid_triangles = 0;
  double seam_area_fraction = 0, invalid_area_fraction = 0;
};

/// The parametrization grown by `layers` voxels beyond its valid region, as texture bakers pad
/// charts: each new voxel (26-neighbour of the region) gets the mean of its valid neighbours on
/// the side of the first of them (face neighbours first, |du|, |dv| < tau), weighted by inverse
/// distance.  An isosurface near the object's boundary passes through cells with only a few
/// valid corners; there the normalised filter is constant over large parts of the cell, which
/// collapses triangles in uv.  With the padding every such cell is fully valid and the read-back
/// is a true trilinear interpolation (of extrapolated values outside the object).
render::UvwVolume pad_uvw(const render::UvwVolume& uvw, int layers, float tau);

/// `mesh` in voxel index coordinates of `uvw`'s grid.  tau: the seam-aware filter's uv jump
/// (RenderSettings::seam_tau, 0.25 by default).  `pad`: pad_uvw's layers (0: the volume as is).
SurfaceUv read_back_uv(const TriMesh& mesh, const render::UvwVolume& uvw, float tau, int pad = 2);

}  // namespace strata::eval
