#pragma once
// Plots and slices of the evaluation report, drawn into RGBA images; the plots with their axes'
// names, tick values, a legend and a title (FreeType, render/annotation.h), so that a figure
// reads on its own, outside the report.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "strata/render/image.h"
#include "strata/volume/grid.h"

namespace strata::eval {

using Rgb = std::array<std::uint8_t, 3>;

struct Series {
  std::vector<double> x, y;
  std::vector<double> err;  ///< optional half-width of a band around y (e.g. one std deviation)
  Rgb color{0, 0, 0};
  std::string name;  ///< its legend entry; none when empty
};

/// A plot's words: each left out when empty.
struct PlotText {
  std::string title, x, y;  ///< the title above, the axes' names
};

/// Lines (and translucent bands) of every series on [x0, x1] x [y0, y1], white background, a
/// frame and a light grid of 10 x 10 divisions, the values at every other grid line, the axes'
/// names, the title and a legend of the named series (in the corner the curves cross least, top
/// right on a tie).  Without the label font
/// (render::label_font) the plot is drawn without its words.
render::Image line_plot(const std::vector<Series>& series, double x0, double x1, double y0,
                        double y1, const PlotText& text = {}, int width = 560, int height = 380);

/// Where line_plot puts the plot area's edges in its image (pixels): x of x0 and x1, y of y1
/// (top) and y0 (bottom).
struct PlotArea {
  int left, right, top, bottom;
};
PlotArea plot_area(const PlotText& text, int width, int height);

/// The rainbow map of Fig. 17 ([UBAT] after Li et al.): 0 red, through yellow, green and cyan,
/// to 1 blue.
Rgb rainbow(double t);

/// The smallest of 1, 1.2, 1.5, 2, 2.5, 3, 4, 5, 6, 8 x 10^k at least v (1 for v <= 0): an axis
/// top whose tick labels (fifths) are short numbers.
double nice_ceiling(double v);

/// Writes `text` into the top left corner of `img` (dark, 14 px), so that a picture names what
/// it shows outside the report; nothing without the label font.
void caption_image(render::Image& img, const std::string& text);

/// Slice `index` across axis `axis` of a per-voxel field (NaN: black), coloured by rainbow(),
/// in the slice's physical proportions (`spacing` per axis: a CT's thick slices are not drawn
/// squashed), its longer side `long_side` pixels, each voxel a block; the lower-numbered
/// in-slice axis to the right, the other one up.  Below it a colour bar from 0 to 1 named
/// `quantity` (without the label font, the bar alone).
render::Image slice_image(const std::vector<float>& field, const Index3& dims,
                          const std::array<double, 3>& spacing, int axis, std::int64_t index,
                          const std::string& quantity = "w", int long_side = 320);

}  // namespace strata::eval

namespace strata::eval {

/// Figs. 15/16: the mesh with a checkerboard of `checks` x `checks` squares over the unit uv
/// square, seen orthographically from (azimuth, elevation) in degrees, z-buffered, shaded by the
/// facing of each triangle; triangles with draw[t] false (the seam band, fillers) are grey, drawn
/// triangles whose uv winding is against the map's overall orientation (flipped) red.  A
/// software rasterizer, so that it runs wherever the tests run (no GL context).
render::Image checker_render(const std::vector<Vec3>& points,
                             const std::vector<std::array<double, 2>>& uv,
                             const std::vector<std::array<std::int32_t, 3>>& triangles,
                             const std::vector<bool>& draw, double azimuth_deg,
                             double elevation_deg, int size = 320, int checks = 16);

}  // namespace strata::eval
