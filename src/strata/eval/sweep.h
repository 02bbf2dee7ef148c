#pragma once
// Fig. 11: the curve-skeleton's two parameters, the field order m and the share of
// low-divergence seeds of level 1, on a phantom: the skeleton tree and the cut geometry each
// setting gives (one image per setting) and the tree's size.  The paper's settings are
// (m, %) = (6, 45), (6, 55), (6, 60), (10, 45).
#include <string>
#include <vector>

#include "strata/render/image.h"
#include "strata/volume/grid.h"

namespace strata::eval {

struct SweepCell {
  int order = 0;
  double divergence_percent = 0;
  std::size_t leaves = 0, forks = 0, branches = 0;
  std::size_t skeleton_voxels = 0;
  std::size_t outside_voxels = 0;  ///< skeleton voxels outside the mask (0 for a sound run)
  std::size_t cut_triangles = 0;   ///< 0 where the cut failed (error says why)
  std::string error;
  double seconds = 0;
  render::Image image;  ///< projection along the mask's thinnest axis (see skeleton_sweep)
};

struct SweepSetting {
  int order = 6;
  double divergence_percent = 45;
};

/// One cell per setting, in order.  Each image: the mask's silhouette (grey) along the axis of
/// its bounding box's smallest extent, the cut geometry's triangles over it (translucent blue)
/// and the skeleton tree's voxels (red), `scale` pixels per voxel.
std::vector<SweepCell> skeleton_sweep(const Mask& mask, const std::vector<SweepSetting>& settings,
                                      int scale = 3);

}  // namespace strata::eval
