#pragma once
// The baselines of Table 1: five surface parametrizations of CGAL's Surface_mesh_parameterization
// package (Debian's libcgal-dev 5.5), run on the same cut isosurface as Strata's read-back uv.
// All CGAL code lives in cgal_baselines.cpp (CGAL is slow to compile).
#include <string>
#include <vector>

#include "strata/eval/mesh.h"
#include "strata/eval/stretch.h"

namespace strata::eval {

/// Table 1's rows, in its order: Floater's mean value coordinates, discrete conformal map
/// (Eck et al., cotangent weights), Tutte's barycentric map (uniform weights), discrete
/// authalic map (Desbrun et al.), each with the boundary fixed on a circle by arc length
/// (CGAL's default border); and LSCM (Levy et al.), free boundary, two vertices pinned.
const std::vector<std::string>& baseline_methods();  // floater conformal barycentric authalic lscm
/// "strata" and then baseline_methods(): the rows of Table 1, in the report's order.
const std::vector<std::string>& table_methods();

struct BaselineUv {
  std::string method;
  bool ok = false;
  std::string error;     ///< CGAL's message when !ok
  std::vector<Vec2> uv;  ///< per vertex of the disc
  double seconds = 0;
};

/// `disc` must be a topological disc with consistently oriented triangles (largest_disc); its
/// points in world units.  One result per baseline_methods() entry, in that order.
std::vector<BaselineUv> cgal_parametrizations(const TriMesh& disc);

/// CGAL's version, e.g. "5.5.1" (the report's provenance).
std::string cgal_version();

}  // namespace strata::eval
