#pragma once
// Internals shared by the two halves of step 3 (boundary_uv.cpp: the single seam path;
// boundary_uv_tree.cpp: seam trees with forks).  Not part of the library's interface.
#include <cstdint>
#include <vector>

#include "strata/param/boundary_uv.h"

namespace strata::uv_detail {

struct Edge {
  std::int32_t a, b;
  double w;
};

struct Solved {
  std::vector<double> x;
  double residual = 0;
  std::size_t islands = 0;
};

/// Weighted graph Laplacian with Dirichlet vertices: every free vertex at the weighted mean of its
/// neighbours (Eigen SimplicialLDLT).  Free vertices not connected to any fixed vertex are pinned
/// at 0.5 and counted in `islands`.
Solved solve_dirichlet(std::size_t n, const std::vector<Edge>& edges, std::vector<char> fixed,
                       std::vector<double> x);

/// The outer-surface voxels (outer_surface(), scan order) and the inverse map voxel -> index.
struct SurfaceIndex {
  Geometry geom;
  std::vector<Index3> voxels;
  std::vector<std::int32_t> of_voxel;  ///< per grid voxel: surface index, or -1
  std::int32_t at(const Index3& v) const {
    return geom.contains(v[0], v[1], v[2]) ? of_voxel[geom.linear(v[0], v[1], v[2])] : -1;
  }
};
SurfaceIndex index_surface(const Mask& outer);

/// Per surface voxel (surf_of_voxel's numbering), bit o set when its spring to the voxel at
/// +spring_offsets()[o] is kept (both ends on the surface).
std::vector<std::uint16_t> kept_offsets(const SpringLattice& lat,
                                        const std::vector<std::int32_t>& surf_of_voxel);

/// Step 3 for a seam tree with forks (two or more paths): see boundary_uv.h.
BoundaryUv tree_uv(const Mask& outer, const Cut& cut);

}  // namespace strata::uv_detail
