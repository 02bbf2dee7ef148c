#pragma once
// Painting into texture layers ([UBAT] §8, Figs. 10 and 14): cutaways (opacity), a colour brush
// and text labels, all written in a layer's own <u,v> space, so that what is painted stays on the
// surface point under any camera and, because <u,v> is synchronized across nested layers, a
// cutaway of an outer layer lines up with the layer beneath.  Each layer spreads its paint over
// TextureLayer::w_layers images by w (its depth slabs): a brush footprint shrinks
// in the deeper w layers, and a cutaway's opening narrows with depth (a bevelled, volumetric cut
// edge instead of a paper-thin hole).
//
// Operations are given in screen space (a pixel, a polyline of pixels) and resolved through the
// picking attachments of a frame rendered with the scene's camera (Frame::first_hit, hit_layer).
#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "strata/render/image.h"
#include "strata/render/renderer.h"
#include "strata/render/settings.h"
#include "strata/util/error.h"

namespace strata::render {

/// One layer's overlay: colour over the texture (alpha = coverage) and opacity factors (R), one
/// image of each per w layer.
struct LayerPaint {
  std::vector<Image> color, opacity;
  bool empty() const { return color.empty(); }
};

/// The overlays of a scene, indexed like RenderSettings::layers (empty ones are unpainted).
struct PaintSet {
  int size = 512;  ///< texels per side of every overlay image
  std::vector<LayerPaint> layers;
  bool empty() const;
};

enum class PaintKind { cutaway, brush, label };

/// The view an operation was painted in, where it is not the scene's own (the viewer's orbited
/// camera and window): its pixels are those of a frame of this camera and size.
struct PaintView {
  Camera camera;
  int width = 0, height = 0;
  bool operator==(const PaintView& o) const {
    const Camera &a = camera, &b = o.camera;
    return width == o.width && height == o.height && a.azimuth_deg == b.azimuth_deg &&
           a.elevation_deg == b.elevation_deg && a.distance == b.distance &&
           a.fov_deg == b.fov_deg && a.ortho == b.ortho && a.ortho_height == b.ortho_height &&
           a.target == b.target;
  }
};

struct PaintOp {
  PaintKind kind = PaintKind::brush;
  int layer = -1;  ///< texture layer to paint into; -1: the layer picked at each pixel
  std::vector<std::array<float, 2>> polyline;  ///< cutaway and brush: pixels, origin top left
  std::array<float, 2> at{0, 0};               ///< label: its centre
  float radius = 6;                            ///< cutaway and brush: footprint radius, pixels
  Rgba color{1, 1, 1, 1};                      ///< brush and label
  /// Cutaway: the opacity left in the region; 0 removes the layer, e.g. 0.3 keeps a translucent
  /// skin.
  float alpha = 0;
  int depth = 2;         ///< brush: w layers below the hit's that get the shrinking footprint
  float bevel = 0.5f;    ///< cutaway: how much narrower the opening is at the layer's inner side
  std::string text;      ///< label
  float text_size = 16;  ///< label: glyph height in pixels at the time of painting
  /// Key "view": the camera and size it was painted in (the viewer's saves); without one, the
  /// scene's own.
  std::optional<PaintView> view;
};

/// The images uploaded with Renderer::set_paint; sets TextureLayer::paint of the painted layers
/// (-1 for the others).
std::vector<Image> paint_array(const PaintSet& p, std::vector<TextureLayer>& layers);

/// A label whose pixel has no parametrized surface, or whose text covers no pixel of its layer:
/// nothing is written.  The viewer says so and goes on; a scene's replay (apply_paint of its
/// operations) warns, since a camera or transfer function changed since painting can cause it
/// and the scene must still open.
struct LabelMissed : InputError {
  using InputError::InputError;
};

/// Applies one operation, picking through `picks` (a frame rendered with `s`).  LabelMissed when
/// a label's pixel has no surface or layer to write on; strokes skip pixels without one.
/// `painted`, when given, says whether anything was written (false: a stroke off the object).
/// Returns warnings: a label written where an earlier cutaway removed its layer (the pick does not
/// depend on the paint, so it lands on the layer that no longer shows), and a
/// stroke that reaches no texel at all (drawn off the object).
std::vector<std::string> apply_paint(PaintSet& p, const RenderSettings& s, const Frame& picks,
                                     const PaintOp& op, bool* painted = nullptr);

/// The settings of the picking frame for an operation on texture layer `layer` (-1: the layer
/// picked at each pixel): `s`, with the hit threshold raised to the layer's lowest intensity
/// when that lies above it, so that the first hit is on the layer's own surface (the skull under
/// the skin) rather than on the outer one whose <u,v> it shares only up to the drift through
/// what lies between, and without early ray termination (the rays reach it through an opaque
/// outer layer); nullopt when the scene's own picks are the layer's (its range starts at or
/// below the threshold, or it has no lower bound).
std::optional<RenderSettings> layer_picking(const RenderSettings& s, int layer);

/// Renders the picking frame of `s` and applies `ops` in order (picking does not depend on the
/// paint: the first hit is where the intensity crosses the hit threshold inside the parametrized
/// region, cpu_sampler.h's first_hit).  An operation with a view picks in a frame of `s` with
/// the view's camera and size instead (one frame per run of operations in the same view).
/// Warnings start with the operation's key, "paint[i]: ".
/// `before_each(i)`, when given, is called before operation i is applied (the viewer keeps an
/// undo step per operation).
std::vector<std::string> apply_paint(PaintSet& p, Renderer& r, const RenderSettings& s,
                                     const std::vector<PaintOp>& ops,
                                     const std::function<void(std::size_t)>& before_each = {});

/// One PNG per painted layer: its colour images, then its opacity images, stacked vertically
/// (size x 2 * w_layers * size; re-spread by nearest image if the layer's w_layers changed since
/// it was painted).  Written atomically.
void write_layer_paint(const std::filesystem::path& path, const LayerPaint& lp, int w_layers);
/// Reads write_layer_paint's image for a layer with `w_layers`; InputError(path) when its shape
/// does not fit.  Sets `size` when it is 0, else requires the same size.
LayerPaint read_layer_paint(const std::filesystem::path& path, int w_layers, int& size);

/// The CPU twin of the shader's select_layer: the first layer whose intensity and w ranges
/// contain the sample, -1 for none.
int select_layer(const std::vector<TextureLayer>& layers, float value, float w);

/// Pixel (x, y), row 0 at the top, where model-space point p projects with camera `c` on a
/// width x height image (continuous: pixel (i, j) covers [i, i + 1) x [j, j + 1)).
std::array<float, 2> project(const Camera& c, int width, int height, const Vec3f& p);

}  // namespace strata::render
