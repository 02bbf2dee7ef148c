#pragma once
// Grids over the same box: a clinical CT (512 x 512 x 300 and more) is too large to parametrize
// voxel for voxel, while its <u,v,w> is smooth enough to live on a coarser grid.  `strata
// parametrize --downsample N` parametrizes the object on such a grid, and the renderer textures
// the full-resolution scan with it: both grids cover the same box (the voxels' cells, from the
// first voxel's outer corner to the last one's), so a point has the same texture coordinate in
// both (render/cpu_sampler.h: voxel i's centre at (i + 0.5) / N).
#include "strata/volume/grid.h"

namespace strata {

/// The grid of `dims` voxels over the box of `g`, with g's direction (spacing g.spacing * g.dims
/// / dims, origin moved so that the box's corner stays).
Geometry regridded(const Geometry& g, const Index3& dims);

/// `g` coarsened by `factor` (>= 1): round(n / factor) voxels per axis, at least 1, over the
/// same box.  InputError for a factor below 1.
Geometry coarsened(const Geometry& g, int factor);

/// Whether `a` and `b` cover the same box with the same axes: every corner of the box within
/// `rel_tol` of the box's diagonal, and the same direction.
bool same_box(const Geometry& a, const Geometry& b, double rel_tol = 1e-4);

/// The mask on grid `to` (which must cover the same box, with at most m's voxels per axis): a
/// voxel of `to` is inside when at least half of the voxels of `m` whose centres fall into its
/// cell are inside (a majority vote, the box filter's 0.5 level).
Mask downsample_mask(const Mask& m, const Geometry& to);

/// `m` moved onto the grid `to` by world position (any dims, spacing, origin, direction): a voxel
/// of `to` takes the value of m's voxel nearest to its centre, and is outside where its centre
/// lies outside m's grid.  For a segmentation saved on its own grid (cropped to its extent, or
/// with another origin) to meet the scan it was drawn on.  On the same grid it is `m`.  Positions
/// are rounded to 1/1024 of a voxel first, so that a tie (a grid half a voxel off) goes the same
/// way on every machine.  `lost` receives the number of m's object voxels whose centres lie
/// outside `to`'s grid.  InputError("mask grid", ...) for a geometry that cannot be inverted.
Mask resample_mask_nearest(const Mask& m, const Geometry& to, std::size_t* lost = nullptr);

/// `v` on grid `to` (the same box): trilinear at `to`'s voxel centres, clamped at the edges;
/// for a factor of 2 that is the mean of the 2 x 2 x 2 voxels a coarse voxel covers.
/// InputError for a grid over another box.
Grid<float> resample_trilinear(const Grid<float>& v, const Geometry& to);

}  // namespace strata
