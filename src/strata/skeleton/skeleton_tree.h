#pragma once
// Step 1c of the paper (§3.1): merging the curve-skeleton's pathline segments and critical points
// into one skeleton tree by the modified Prim spanning tree (algorithms.md §3.4): segments and
// critical points are the vertices of a complete graph with Euclidean weights; starting from one
// segment, the closest segment or critical point is added, a segment as a whole.  Cycles are
// broken and short spurs removed, so that step 2 (the seam tree and the cut) gets a tree whose
// nodes are leaves and forks, joined by voxel polylines with end directions.
#include <filesystem>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {

/// A pathline of the curve-skeleton (continuous index coordinates), as traced in step 1b.
struct SkeletonSegment {
  std::vector<Vec3> points;
};

/// A node of the skeleton tree: a leaf (one branch), a fork (three or more), or the single node
/// of a skeleton that degenerated to one point (a sphere: no branch).
struct SkeletonNode {
  Index3 voxel{};
  std::vector<int> branches;  ///< indices into SkeletonTree::branches
  bool is_leaf() const { return branches.size() == 1; }
  bool is_fork() const { return branches.size() >= 3; }
};

/// A branch between two nodes: a 26-connected voxel polyline from node `a` to node `b`
/// (both end voxels included), with the unit direction in which the branch leaves each end
/// (estimated from at least two voxels at that end; step 2 extends leaves along it).
struct SkeletonBranch {
  int a = -1, b = -1;
  std::vector<Index3> voxels;
  Vec3 dir_a{}, dir_b{};  ///< at a: pointing from the branch out through a; likewise at b
  ///< (index space: from the voxel min(3, len - 1) steps inside toward the end voxel, unit)
};

struct SkeletonTree {
  Geometry geom;
  std::vector<SkeletonNode> nodes;
  std::vector<SkeletonBranch> branches;

  std::size_t leaves() const;
  std::size_t forks() const;
  /// Connected, no cycle, every branch's ends are its nodes (nodes = branches + 1).
  bool is_tree() const;
  /// Every voxel of every branch, and the nodes (a voxel may appear once per branch it ends).
  std::vector<Index3> all_voxels() const;
};

struct TreeOptions {
  double min_spur_voxels = 4;  ///< leaf branches shorter than this are removed
  /// Leaf branches shorter than this times the object's depth (distance to the background) at
  /// their fork are removed too: such a branch never leaves the largest ball inside the object
  /// around its fork, so it stands for a bump of the surface (noise in a scan), not for a limb.
  /// 0 (the default here) turns the rule off; curve_skeleton uses 1.
  double spur_depth_factor = 0.0;
  /// Leaf branches that stay thinner than this fraction of the tree's deepest voxel (their
  /// deepest voxel, fork excluded) are removed too, repeatedly, so that whole sub-trees in thin
  /// appendages go (a head's ears and nose tip in a CT: sheet-like flaps a few voxels thick whose
  /// curve-skeleton is a tangle of short branches).  0 turns the rule off; curve_skeleton uses 0.1.
  double thin_branch_fraction = 0.0;
  double join_distance =
      1.5;  ///< a segment whose both ends lie this close to the tree closes a cycle: skipped
};

/// Builds the tree from the traced segments and the critical points (continuous index coords).
/// `mask` gives the grid; voxels are rounded and joined by 26-connected lines.  With no segment
/// the tree is one node at the critical point nearest the mask's deepest voxel (largest distance
/// to the background), or at that voxel when there is no critical point either.
///
/// Details: a segment is split where it leaves the grid or the mask (pieces under 2 voxels are
/// dropped); critical points outside the mask, or within one voxel of a segment, are ignored.
/// Items are added closest first (the longest piece starts); an item's voxels within
/// max(sqrt 3, join_distance) of the tree touch it: parts between two touching places would
/// close a cycle and are dropped (so is a segment whose two ends both touch), the other parts
/// hang from the tree by a straight connector (or the shortest path in the mask where the line
/// leaves it).  Leaf branches with fewer than min_spur_voxels voxels beyond their fork are
/// pruned, the shortest first, never below one branch.  Output is independent of the order of
/// the inputs up to ties; nodes are sorted by voxel (k, j, i).  Throws InputError for an empty
/// mask.
SkeletonTree build_skeleton_tree(const std::vector<SkeletonSegment>& segments,
                                 const std::vector<Vec3>& critical_points, const Mask& mask,
                                 const TreeOptions& opt = {});

/// VTK XML PolyData (.vtp, ParaView): world-coordinate points, one line per branch, a vertex per
/// node, and point data "node_degree".  Written atomically.
void write_skeleton_vtp(const std::filesystem::path& path, const SkeletonTree& tree);

}  // namespace strata
