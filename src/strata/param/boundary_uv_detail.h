#pragma once
// Internals shared by the two halves of step 3 (boundary_uv.cpp: the single seam path;
// boundary_uv_tree.cpp: seam trees with forks).  Not part of the library's interface.
#include <array>
#include <cstdint>
#include <exception>
#include <functional>
#include <thread>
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
/// neighbours (Eigen SimplicialLDLT for small systems, CG from x above).  Free vertices not
/// connected to any fixed vertex are pinned at 0.5 and counted in `islands`.  `tolerance`: CG's
/// relative residual (the reweighting's first solve only needs sigma, not 1e-10).
Solved solve_dirichlet(std::size_t n, const std::vector<Edge>& edges, std::vector<char> fixed,
                       std::vector<double> x, double tolerance = 1e-10);

/// CG's tolerance for the solve before reweighting round `round` (0: the uniform map): 1e-6
/// while a round follows (the solution only gives sigma), 1e-10 for the final solve.
inline double reweighting_tolerance(int round, int rounds) { return round < rounds ? 1e-6 : 1e-10; }

/// Two independent solves at once (the u and the v system), one on a second thread when
/// `threads` (BoundaryUvOptions::threads; 0: all cores) and the machine allow two; the results
/// do not depend on it.
template <class F, class G>
void solve_both(int threads, F&& f, G&& g) {
  if (threads == 1 || std::thread::hardware_concurrency() < 2) {
    f();
    g();
    return;
  }
  std::exception_ptr err_f, err_g;
  std::thread t([&] {
    try {
      g();
    } catch (...) {
      err_g = std::current_exception();
    }
  });
  try {
    f();
  } catch (...) {
    err_f = std::current_exception();
  }
  t.join();
  if (err_f) std::rethrow_exception(err_f);
  if (err_g) std::rethrow_exception(err_g);
}

/// Step 3's stretch reweighting (boundary_uv.h, 6.): per surface voxel the factor
/// (sigma / geometric mean, clamped to [0.1, 10])^eta, sigma the rms ratio of 3D to uv length
/// over the voxel's edges; 1 for a voxel without edges, 10^eta for one whose edges have no uv
/// extent (neither counts in the mean).  Independent of the spacing's units.  A graph vertex i
/// stands for voxel voxel_of(i) (copies and visits of seam voxels for theirs) and has the
/// coordinates uv_of(i).  Dividing every edge's weight by the factors of both ends is, in row a,
/// Yoshizawa, Belyaev and Seidel's (2004) w_ab / sigma_b (the row's own factor cancels in the
/// convex combination) and keeps the system symmetric.
std::vector<double> stretch_factors(
    const std::vector<Index3>& voxels, const Vec3& spacing, const std::vector<Edge>& edges,
    const std::function<std::int32_t(std::int32_t)>& voxel_of, double eta,
    const std::function<std::array<double, 2>(std::int32_t)>& uv_of);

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

/// Per surface voxel (index_surface's order) the direction to the outside: the sum of the
/// offsets (in world units) to its 26-neighbours outside the object or the grid.  On a structure
/// two or more voxels thick the two sides' directions point apart; on a one-voxel flap they
/// cancel to about the flap's rim direction.
std::vector<Vec3> outside_directions(const Mask& outer, const std::vector<Index3>& voxels);

/// True when surface voxels a and b lie on opposite sides of a thin structure: their outside
/// directions (outside_directions) make an angle above 120 degrees.  Their spring joins the
/// two sides through the object, not along the surface, so it is no edge of the surface graph
/// (BoundaryUvOptions::separate_sides).
bool opposite_sides(const Vec3& na, const Vec3& nb);

/// Per surface voxel (surf_of_voxel's numbering), bit o set when its spring to the voxel at
/// +spring_offsets()[o] is kept (both ends on the surface).
std::vector<std::uint16_t> kept_offsets(const SpringLattice& lat,
                                        const std::vector<std::int32_t>& surf_of_voxel);

/// Step 3 for a seam tree with forks (two or more paths): see boundary_uv.h.
BoundaryUv tree_uv(const Mask& outer, const Cut& cut, const BoundaryUvOptions& opt);

}  // namespace strata::uv_detail
