#pragma once
// Step 1b of the paper (§3.1), second half: the level 0 skeleton (pathlines seeded at saddles
// along their outgoing eigen-directions) and the level 1 skeleton (pathlines from the points of
// lowest divergence, a percentage of them), traced by RK4 with an adaptive step through the unit
// field until they reach a critical point or an earlier pathline (algorithms.md §1.6, §1.7).
#include <vector>

#include "strata/skeleton/critical_points.h"
#include "strata/skeleton/skeleton_tree.h"

namespace strata {

struct PathlineOptions {
  double min_step = 0.05, max_step = 0.4;  ///< adaptive RK4 step range (voxels)
  double capture_radius = 0.5;  ///< a pathline ends within this distance of a critical point or
                                ///< an earlier pathline (pfSkel's step-sized radius is too small
                                ///< once the step range changes, algorithms.md §1.6)
  int max_steps = 6000;
  std::size_t min_points = 5;  ///< level 1 segments with fewer points are dropped
};

/// The divergence seeds of level 1: local minima of the divergence (strictly below all 26
/// neighbours, at voxels whose 26 neighbours are inside), most negative first, the first
/// floor(N * percent / 100) of them (the paper's "45 %", algorithms.md §1.7).
///
/// Strata keeps only minima on the medial ridge of the object: no 26-neighbour is deeper (farther
/// from the background) by more than `medial_tolerance` voxels.  On a voxelized sphere the unit
/// field's divergence has hundreds of shallow local minima (lattice noise, not sinks); traced,
/// each becomes a spoke to the centre.  Medial minima are the ones Cornea's method means: where
/// the flow from opposite sides converges.
///
/// `ridge` (the default) takes minima across the flow rather than in all 26 directions; see the
/// comment in the implementation.  ridge = false with medial_tolerance < 0 is pfSkel's locmin.
std::vector<Vec3> divergence_seeds(const PotentialField& field, double percent,
                                   double medial_tolerance = 0.5, bool ridge = true);

struct Pathlines {
  std::vector<SkeletonSegment> level0, level1;
  std::vector<CriticalPoint> critical;  ///< the input critical points plus pseudo ones found
                                        ///< where a pathline reversed
};

/// Traces level 0 from every saddle of `critical` and level 1 from `seeds`.
Pathlines trace_pathlines(const PotentialField& field, std::vector<CriticalPoint> critical,
                          const std::vector<Vec3>& seeds, const PathlineOptions& opt = {});

}  // namespace strata
