#pragma once
// Step 2a of the paper (§3.2, Fig. 5): the seam tree on the outer surface, isomorphic to the
// skeleton tree.  One seam node per skeleton node, placed on the outer surface (leaves: the
// branch's end direction extended to the surface; forks: the surface voxel that keeps the seam
// tree short; a single-node skeleton: two surface points across from each other), starting at a
// leaf and proceeding breadth-first; seam nodes joined by Dijkstra's shortest paths over the
// outer-surface voxels, with penalties for flat (low-curvature) and exposed (highly visible)
// voxels, each voxel used by at most one path (except the seam nodes the paths share).
#include <string>
#include <vector>

#include "strata/skeleton/skeleton_tree.h"
#include "strata/volume/grid.h"

namespace strata {

/// Outer-surface voxels: object voxels with a background 6-neighbour (outside the grid counts as
/// background).
Mask outer_surface(const Mask& outer);

struct SeamOptions {
  double curvature_weight = 1.0;   ///< alpha in the edge weight (documented in seam_tree.cpp)
  double visibility_weight = 1.0;  ///< beta in the edge weight
  int start_leaf = -1;  ///< skeleton leaf to start at (InputError if not a leaf); -1: the first
  /// Leaves after the first: candidates are the visible surface voxels within leaf_radius of the
  /// exit point of the extended branch, scored |s - exit| + leaf_previous_weight * |s - previous|.
  double leaf_radius = 2.5;
  double leaf_previous_weight = 0.25;
  /// Forks: the visible surface voxel minimizing |s - node| + fork_previous_weight * |s -
  /// previous|. With weight 1 (the paper's words taken literally) every voxel on the straight line
  /// from the node to a visible previous seam node ties, and the nearest to the previous wins: fork
  /// seam nodes then crowd around the first leaf's seam node and later paths find the surface there
  /// used up (seen on the cranium CT).  Below 1 the node's own nearest surface dominates and the
  /// previous seam node breaks ties toward a short seam tree.
  double fork_previous_weight = 0.5;
  /// Where the seam should run, a direction along the mask's index axes in physical units
  /// (zero: no preference): the side of the object a viewer looks at least (the back of a
  /// head).  A surface voxel v whose direction (in mm) from the surface voxels' centroid makes
  /// angle theta with it costs
  /// side_weight * (1 - cos theta) / 2 more per unit of seam length, and the seam nodes of forks
  /// move towards that side (their score gains side_weight * (1 - cos theta) / 2 times the
  /// object's radius); a single node's two poles move to the side's equator (their score gains
  /// side_weight * |cos theta| times the radius), so that the seam between them can take the
  /// side.  Leaves stay where their branches end: near them the paths cannot move far.
  Vec3 side{0, 0, 0};
  double side_weight = 2.0;
};

/// Flatness of outer-surface voxel v, in [0, 1] (1 = flat): see seam_tree.cpp.
double surface_flatness(const Mask& outer, const Index3& v);
/// Visibility (openness) of outer-surface voxel v, in [0, 1]: the fraction of the 26 ray
/// directions from v that leave the object's bounding box without hitting the object.
double surface_visibility(const Mask& outer, const Index3& v);

/// The seam tree.  nodes[i] is the seam node of skeleton node i.  paths[i] is the seam segment of
/// skeleton branch i, from nodes[branch.a] to nodes[branch.b] (both included), a 26-connected
/// chain of outer-surface voxels.  For a single-node skeleton (no branch) there are two seam
/// nodes and one path between them; `single_node` is then true.
struct SeamTree {
  struct Path {
    int a = -1, b = -1;  ///< indices into nodes
    std::vector<Index3> voxels;
  };
  std::vector<Index3> nodes;
  std::vector<Path> paths;
  bool single_node = false;
  double length = 0;  ///< total Euclidean length of the paths (voxel units)
};

/// Places the seam nodes and connects them.  Throws InputError("seam tree", ...) when a seam node
/// cannot be placed or two seam nodes cannot be connected without reusing a seam voxel.
SeamTree seam_tree(const Mask& outer, const SkeletonTree& skeleton, const SeamOptions& opt = {});

/// True when the seam tree has the skeleton tree's structure: node i <-> node i, path i joins the
/// seam nodes of branch i's ends, paths share no voxel except common end nodes, every voxel is on
/// the outer surface, every path is 26-connected.  `why` (if given) says what fails.
bool seam_is_isomorphic(const SeamTree& seam, const SkeletonTree& skeleton, const Mask& outer,
                        std::string* why = nullptr);

}  // namespace strata
