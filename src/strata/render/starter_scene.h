#pragma once
// A starter scene for a parametrization just written (strata parametrize --scene): the scene a
// user renders or opens in the viewer first, so that a scan is one command away from a textured
// picture.  Built from the outer and layer specs' isovalues, or from the masks' fixed values.
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "strata/render/settings.h"
#include "strata/volume/grid.h"

namespace strata::render {

/// The intensities where the scene's transfer function steps up: the outer spec's and the
/// layers' thresholds in increasing order, when every spec is "iso:V" (a layer's "@W" ignored)
/// and each layer's lies above the outer one's and no two are equal; else nothing (the scene
/// then shows the cleaned masks at 1000, 2000, ..., strata demo's mask_volume).
std::optional<std::vector<double>> iso_thresholds(const std::string& outer,
                                                  const std::vector<std::string>& layers);

/// The half-width of each opacity step: 2 % of the value range, at most a quarter of the
/// closest gap between thresholds (so that the steps do not overlap).
double starter_ramp(const std::vector<double>& thresholds, double value_min, double value_max);

/// The box of voxels lo..hi (inclusive) of grid `g`, in the model space the renderer shows `g`
/// in (the grid turned by orient_for_display, its box centred at 0, longest side 1): its
/// lowest and highest corners.
std::array<Vec3f, 2> display_box(const Geometry& g, const Index3& lo, const Index3& hi);

/// A camera that looks at the centre of `box` (model space) from the nearest distance at which
/// the box's corners stay within the (vertical, square-picture) field of view at every azimuth
/// of this elevation, so that a small object in a large scan fills the picture and a turntable
/// does not clip it.  Where the scan names its patient axes (`anatomical`) it faces the
/// patient from the front and a little from the patient's left (LPS: anterior is -y), else it
/// keeps the default angles (a raw volume's anterior is unknown).
Camera framing_camera(const std::array<Vec3f, 2>& box, bool anatomical);

/// The nearest distance from the target at which every point (model space, relative to the
/// camera's target) stays within the field of view of camera `c`'s elevation and fov at every
/// azimuth, in `steps` equal turns, on a picture `aspect` times as wide as high; `margin` is
/// the fraction of the half-picture kept free at its edges.  Never closer than 1.5 times the
/// farthest point (the eye stays outside).
float framing_distance(const std::vector<Vec3f>& points, const Camera& c, int steps = 360,
                       float aspect = 1, float margin = 0);

struct StarterScene {
  std::filesystem::path scene;   ///< where the scene is written (paths are relative to it)
  std::filesystem::path volume;  ///< the object's volume: the blanked scan, or the masks
  std::filesystem::path uvw;     ///< the parametrization
  /// Outer threshold first, then one per layer, strictly increasing.
  std::vector<double> thresholds;
  double ramp = 1;  ///< starter_ramp
  Camera camera;    ///< framing_camera of the object
  /// With layers: the haze's opacity per voxel (starter_haze_alpha) and the lowest w of the
  /// checker's outermost shell (starter_checker_w0).
  double outer_alpha = 0.04, checker_w0 = 0.95;
};

/// The outer haze's opacity per voxel of ray: a ray straight through the shell between the outer
/// surface and the outermost layer (`thickness` voxels on average) keeps about 70 % of what lies
/// beneath, so a thin enamel shows as well as a thick scalp (0.044 for 8 voxels, 0.16 for 2; the
/// cranium's scalp gives 0.025, the tooth's enamel 0.22); within [0.02, 0.3].
double starter_haze_alpha(double thickness);

/// The checker's shell: the outer half of the w between the outermost layer (`layer_w`) and the
/// surface, at least w >= 0.95, so that it lies on the outer layer and not on the one below.
double starter_checker_w0(double layer_w);

/// The scene (docs/render.md): with no layer, the outer surface opaque with a bump-mapped
/// checker (the parametrization at a glance); with layers, the outer one a haze with the checker
/// on its outermost shell (w >= checker_w0), the innermost opaque with bump-mapped brick, up to two
/// between them translucent with grass and wood (a scene holds max_layers texture layers: the
/// ones beyond are shown by the transfer function alone).  `s.camera`, the default light,
/// 512 x 512.
nlohmann::ordered_json starter_scene_json(const StarterScene& s);

}  // namespace strata::render
