#pragma once
// Binary morphology, distance transforms and connected components on object masks.
//
// Why: the outer mask (see classify.h) feeds the skeleton and the seam tree, and the
// parametrization needs a genus-0 object.  Real segmentations have noise: small gaps that open
// handles, thin spurs, enclosed cavities, stray islands.  These operations clean the mask before
// the topology check (topology.h), and the distance transform is reused by later stages (skeleton,
// boundary-aware distances).
//
// Distances are in voxel units (index space, spacing ignored), measured between voxel centres.
// The structuring element of dilate/erode/open/close is the digital ball {d in Z^3 : |d| <= r};
// each operation costs O(N) independent of r via an exact separable squared Euclidean distance
// transform (Felzenszwalb & Huttenlocher 2012, "Distance transforms of sampled functions").
#include <cstddef>
#include <cstdint>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {

/// Squared Euclidean distance from each voxel to the nearest voxel with m != 0 (0 inside).
/// Exact: values are integers, exactly representable in float up to 2^24 (grids up to ~2300
/// voxels per axis).  +infinity everywhere when m has no nonzero voxel.
Grid<float> squared_distance_to_mask(const Mask& m);

/// sqrt(squared_distance_to_mask(m)): distance to the nearest object voxel, 0 inside.
Grid<float> distance_to_mask(const Mask& m);

/// Depth of each object voxel: the distance to the nearest background voxel inside the grid
/// (0 on the background).  The skeleton's medial tests and spur pruning use it.
Grid<float> depth_in(const Mask& m);

/// Signed distance: outside the object, +distance to the nearest object voxel (>= 1); inside,
/// -distance to the nearest background voxel (<= -1), where everything outside the grid counts as
/// background (so an object touching the border has -1 there).  +infinity everywhere when m is
/// empty.
Grid<float> signed_distance(const Mask& m);

/// Dilation by the ball of radius r: voxels within distance r of the object.  r == 0: copy.
Mask dilate(const Mask& m, int r);
/// Erosion by the ball of radius r: object voxels farther than r from every background voxel.
/// Outside the grid counts as background, so an object touching the border erodes there (the
/// volume's surroundings are unknown; we do not assume the object continues past the border).
Mask erode(const Mask& m, int r);
/// Opening dilate(erode(m, r), r): removes parts thinner than the ball (spurs, thin bridges).
Mask open(const Mask& m, int r);
/// Closing erode(dilate(m, r), r), computed as if the grid extended with background forever (the
/// grid is padded by r internally), so closing never removes a voxel of m: it fills gaps and holes
/// narrower than the ball.  Note: bridging a gap can also *create* a handle (a "C" becomes an "O").
Mask close(const Mask& m, int r);

/// Sets to 1 every 6-connected background component that does not touch the grid border (the
/// cavities of a 26-connected object).  The cavity count of topology.h then becomes 0.
Mask fill_cavities(const Mask& m);

/// Connected components of the voxels with m != 0.
struct Labeling {
  Grid<std::int32_t> labels;       ///< 0 for background, 1..count() for the components
  std::vector<std::size_t> sizes;  ///< sizes[l - 1] = voxel count of component l
  int count() const { return static_cast<int>(sizes.size()); }
};

/// Labels the components with `connectivity` 6, 18 or 26 (std::invalid_argument otherwise).
/// Deterministic: components are numbered in scan order (x fastest) of their first voxel.
Labeling label_components(const Mask& m, int connectivity);

/// Keeps the largest 26-connected component (ties: the first in scan order).  Empty stays empty.
Mask largest_component(const Mask& m);

}  // namespace strata
