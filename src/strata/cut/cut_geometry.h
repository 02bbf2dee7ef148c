#pragma once
// Step 2b of the paper (§3.2, Fig. 6): the cut geometry, a triangle strip between each skeleton
// segment and its seam segment, built by two cursors marching along both: at each step the cursor
// whose move gives the shorter distance between the cursors moves (ties move the seam cursor), and
// when one reaches its end the rest is a fan.  A single-node skeleton gives a fan from the node
// to its seam path.
//
// Details: vertices are shared per (voxel, kind), so the triangles of a strip (and strips meeting
// at a skeleton node or seam node) share vertices.  Every triangle of a strip is wound the same
// way, as a half of the quad (k, s, s', k'): a seam move s -> s' with the skeleton cursor at k
// gives (s, s', k), a skeleton move k -> k' with the seam cursor at s gives (k', k, s) (the new
// position first, so that a planar strip has one normal: the lattice's segment test needs it).
// The single-node fan is (s_j, s_j+1, node).  Triangles of zero area (collinear or repeated
// voxels) are skipped; the others still cover the strip.  Throws InputError("cut geometry", ...)
// when the seam tree does not match the skeleton (number of paths, empty polylines, a
// single-node seam with a skeleton of more than one node).
#include <array>
#include <filesystem>
#include <vector>

#include "strata/cut/seam_tree.h"

namespace strata {

struct CutGeometry {
  Geometry geom;                              ///< the mask's grid (vertices in index space)
  std::vector<Vec3> vertices;                 ///< continuous index coordinates (voxel centres)
  std::vector<std::array<int, 3>> triangles;  ///< indices into vertices
  std::vector<int> triangle_branch;          ///< skeleton branch of each triangle (-1: single node)
  std::vector<std::uint8_t> vertex_on_seam;  ///< 1: vertex is a seam voxel, 0: a skeleton voxel
};

CutGeometry cut_geometry(const SkeletonTree& skeleton, const SeamTree& seam);

/// PLY (ASCII) with world-coordinate vertices, written atomically.
void write_cut_ply(const std::filesystem::path& path, const CutGeometry& cut);

}  // namespace strata
