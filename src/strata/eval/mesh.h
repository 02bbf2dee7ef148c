#pragma once
// Triangle meshes of the evaluation (§5.2): isosurfaces of a scan, cut along the parametrization's
// seam, and the disc the surface parametrizers of the baselines take.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "strata/volume/grid.h"

namespace strata::eval {

struct TriMesh {
  std::vector<Vec3> points;  ///< positions (voxel index coordinates unless said otherwise)
  std::vector<std::array<std::int32_t, 3>> triangles;  ///< counter-clockwise seen from outside
};

/// Marching tetrahedra (each grid cell split into the 6 Kuhn tetrahedra around its main
/// diagonal, so neighbouring cells share their face diagonals and the surface is closed and
/// consistent without the ambiguous cases of marching cubes) of the isosurface value = iso of
/// `volume`, sampled every `step` voxels.  Inside is value >= iso, as in classify()'s iso:V.
/// Vertices lie on the edges of the tetrahedra, in voxel index coordinates; the interpolation
/// parameter is kept in [0.01, 0.99] so that a sample exactly at the isovalue (common with
/// integer CT values) does not make coincident vertices and zero-area triangles.  Triangles are
/// oriented with their normal towards lower values (outside).  Deterministic: vertices are
/// numbered in the order the cells are scanned.
TriMesh isosurface(const Grid<float>& volume, float iso, int step = 1);

/// Connected components through shared edges: component id per triangle (ids from 0 in order of
/// their first triangle) and the number of components.
std::vector<std::int32_t> triangle_components(const TriMesh& m, int* count = nullptr);

/// The triangles of `keep` with the vertices they use, renumbered in order of first use;
/// `vertex_of` (if given) receives the source vertex of each new vertex.
TriMesh submesh(const TriMesh& m, const std::vector<bool>& keep,
                std::vector<std::int32_t>* vertex_of = nullptr);

/// Splits every non-manifold vertex (one whose triangles form several fans, as where two
/// boundary loops touch) into one vertex per fan, so that the mesh is a manifold with boundary.
/// Returns the number of vertices added; `vertex_of` is extended with the source of each copy.
std::size_t split_nonmanifold_vertices(TriMesh& m, std::vector<std::int32_t>& vertex_of);

/// Boundary loops (vertex cycles along edges used by one triangle, in the triangles' direction).
/// The mesh must be manifold (split_nonmanifold_vertices) with consistently oriented triangles.
std::vector<std::vector<std::int32_t>> boundary_loops(const TriMesh& m);

/// V - E + F.
std::int64_t euler_characteristic(const TriMesh& m);

/// A topological disc for the surface parametrizers: the largest component (by triangles) of the
/// mesh, made manifold, with every boundary loop but the longest closed by a fan around a new
/// vertex at the loop's centroid (the fan triangles are marked `filler` and excluded from the
/// stretch).  `is_disc` when the result has one boundary loop and Euler characteristic 1 (no
/// handles).
struct DiscResult {
  TriMesh mesh;
  std::vector<std::int32_t> vertex_of;    ///< source vertex per vertex (-1 for fan centres)
  std::vector<std::int32_t> triangle_of;  ///< source triangle per triangle (-1 for fillers)
  std::vector<bool> filler;
  int components = 0;                 ///< of the input
  std::size_t dropped_triangles = 0;  ///< in the other components
  double dropped_area_fraction = 0;   ///< their share of the input's area
  std::size_t holes_filled = 0;
  std::size_t vertices_split = 0;
  std::int64_t euler = 0;
  bool is_disc = false;
};
DiscResult largest_disc(const TriMesh& m);

/// Area of triangle t of m.
double triangle_area(const TriMesh& m, std::size_t t);

/// A named array of a mesh file: `components` values per point (point data) or per triangle
/// (cell data).
struct MeshArray {
  std::string name;
  int components = 1;
  std::vector<float> values;
};

/// `m` as a VTK XML PolyData file (.vtp, which ParaView and VTK's vtkXMLPolyDataReader open),
/// binary (the arrays appended raw, little-endian, UInt64 block sizes): Float64 points,
/// Int32 triangles, Float32 point and cell arrays.  `tcoords` names the point array ParaView
/// takes as texture coordinates ("" for none).  Arrays of the wrong length throw
/// std::invalid_argument.
std::string mesh_vtp(const TriMesh& m, const std::vector<MeshArray>& point_data,
                     const std::vector<MeshArray>& cell_data, const std::string& tcoords = "");

}  // namespace strata::eval
