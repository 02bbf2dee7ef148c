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
  /// Per triangle: its vertices read uv from different sides of the seam (some |du| or |dv|
  /// between two of them >= tau, the seam-aware filter's own test), or a vertex is invalid.
  std::vector<bool> seam, invalid;
  std::size_t seam_triangles = 0, invalid_triangles = 0;
  double seam_area_fraction = 0, invalid_area_fraction = 0;
};

/// `mesh` in voxel index coordinates of `uvw`'s grid.  tau: the seam-aware filter's uv jump
/// (RenderSettings::seam_tau, 0.25 by default).
SurfaceUv read_back_uv(const TriMesh& mesh, const render::UvwVolume& uvw, float tau);

}  // namespace strata::eval
