#pragma once
// Step 1 of the paper (§3.1, Fig. 11): the potential-field curve-skeleton of the outer mask
// (Cornea et al.), level 1, merged into one skeleton tree.
//
//   field     = potential_field(mask, m)                 (FFT, double precision)
//   critical  = find_critical_points(field)              (sign test, subdivision, Newton)
//   level 0   = pathlines from saddles                    (RK4, adaptive step)
//   level 1   = + pathlines from the P % lowest-divergence local minima
//   tree      = build_skeleton_tree(level 0 + level 1, critical points)   (modified Prim)
#include "strata/skeleton/pathlines.h"
#include "strata/skeleton/potential_field.h"
#include "strata/skeleton/skeleton_tree.h"
#include "strata/util/progress.h"

namespace strata {

struct SkeletonOptions {
  int order = 6;                   ///< field order m (paper: 6 and 10)
  double divergence_percent = 45;  ///< level 1 seeds (paper's Fig. 11: 45, 55, 60 %)
  bool use_fft = true;
  std::size_t max_bytes = 0;  ///< memory limit for the field, 0 = available memory
  int threads = 0;            ///< field threads, 0 = all cores (results do not depend on it)
  /// Compute the skeleton of the mask opened by a ball of this radius (largest component kept):
  /// thin appendages (a head's ears in a CT) and surface noise then give no branches, while the
  /// tree still lies inside the original mask, whose surface the seam tree uses.  The paper
  /// (§3.2): "where this outermost surface is subject to noise, morphological operators can be
  /// applied".  0 = the mask as it is.
  int open_radius = 0;
  PathlineOptions pathlines{};
  TreeOptions tree{.spur_depth_factor = 1.0, .thin_branch_fraction = 0.1};
};

struct SkeletonResult {
  SkeletonTree tree;
  std::vector<CriticalPoint> critical;  ///< including pseudo critical points
  std::size_t sinks = 0, saddles = 0, sources = 0;
  std::size_t level0_segments = 0, level1_segments = 0, seeds = 0, charges = 0;
  double seconds_field = 0, seconds_critical = 0, seconds_pathlines = 0, seconds_tree = 0;
  double seconds() const {
    return seconds_field + seconds_critical + seconds_pathlines + seconds_tree;
  }
};

/// The whole step; throws InputError for bad options, an empty mask, or too little memory.
SkeletonResult curve_skeleton(const Mask& outer, const SkeletonOptions& opt = {},
                              const ProgressFn& progress = {});

}  // namespace strata
