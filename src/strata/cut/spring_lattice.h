#pragma once
// The mass-spring lattice of §3.3, cut open: one mass per object voxel, zero-rest-length springs
// to the 18-neighbourhood (6 face + 12 in-plane diagonal neighbours), and every spring whose
// segment crosses a triangle of the cut geometry removed (exact segment-triangle test, with the
// triangles voxelized into a grid of buckets so each spring is tested against few triangles).
// Step 4 (the relaxation) solves on this lattice.
#include <cstdint>
#include <vector>

#include "strata/cut/cut_geometry.h"
#include "strata/volume/grid.h"

namespace strata {

/// The 18 neighbour offsets, each direction once per pair: the 9 with a positive leading
/// non-zero component (so every spring is listed once).
const std::array<Index3, 9>& spring_offsets();

/// A spring the cut removed, with the cut triangle it crosses (the first one found).  Step 3
/// reads the side and the seam position of the voxels next to the cut from it.
struct CutSpring {
  std::int32_t a = -1, b = -1;  ///< mass indices, a < b
  std::int32_t triangle = -1;   ///< index into CutGeometry::triangles
};

struct SpringLattice {
  Geometry geom;
  std::vector<std::int32_t> mass_of_voxel;           ///< per grid voxel: mass index, or -1 outside
  std::vector<Index3> masses;                        ///< voxel of each mass, in scan order
  std::vector<std::array<std::int32_t, 2>> springs;  ///< kept springs (mass indices, a < b)
  std::size_t springs_total = 0;                     ///< springs before cutting
  std::size_t springs_cut = 0;                       ///< removed because they cross the cut
  std::vector<CutSpring> cut_springs;                ///< the removed springs (springs_cut of them)
};

/// Does the segment p-q cross triangle (a, b, c)?  Exact orientation predicates on the
/// coordinates; a point on the triangle's plane counts as lying on its positive side, so a
/// closed loop of springs that crosses the cut sheet is cut exactly once even where it passes
/// through a voxel on the sheet.  The triangle is closed (edges and vertices included, so the
/// triangles of a strip leave no gap); a segment in the triangle's plane never crosses; a
/// degenerate (zero-area) triangle is never crossed.  The signs are exact for coordinates that
/// are multiples of 1/2 (voxel centres) with differences below 2^15.
bool segment_crosses_triangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                              const Vec3& c);

/// The lattice of `outer` with the springs crossing `cut` removed.  Springs are listed in scan
/// order of their first voxel, then in spring_offsets() order; each is tested only against the
/// triangles bucketed (4^3-voxel cells, bounding boxes grown by one voxel) in the cells it
/// touches.  Deterministic.
SpringLattice cut_lattice(const Mask& outer, const CutGeometry& cut);

/// Where cut sheets meet at a steep angle (at forks, and in the fans that finish a strip), a few
/// voxels can end up with every spring crossing some triangle: pockets cut off from the object.
/// They carry no meaning for the parametrization (the cut is meant to open the object, not to
/// split it), so this restores the removed springs of every component of at most `max_pocket`
/// masses that is not the largest.  Returns the number of springs restored (springs_cut is
/// reduced by as much).
std::size_t reattach_pockets(SpringLattice& lattice, std::size_t max_pocket = 64);

/// Connected components of the kept springs (mass -> component id, ids from 0 in scan order).
std::vector<std::int32_t> lattice_components(const SpringLattice& lattice, int* count = nullptr);

}  // namespace strata
