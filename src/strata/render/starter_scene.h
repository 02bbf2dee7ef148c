#pragma once
// A starter scene for a parametrization just written (strata parametrize --scene): the scene a
// user renders or opens in the viewer first, so that a scan is one command away from a textured
// picture.  Built from the outer and layer specs' isovalues, or from the masks' fixed values.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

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

struct StarterScene {
  std::filesystem::path scene;   ///< where the scene is written (paths are relative to it)
  std::filesystem::path volume;  ///< the object's volume: the blanked scan, or the masks
  std::filesystem::path uvw;     ///< the parametrization
  /// Outer threshold first, then one per layer, strictly increasing.
  std::vector<double> thresholds;
  double ramp = 1;  ///< starter_ramp
};

/// The scene (docs/render.md): with no layer, the outer surface opaque with a bump-mapped
/// checker (the parametrization at a glance); with layers, the outer one a haze with the checker
/// on its outermost shell (w >= 0.95), the innermost opaque with bump-mapped brick, up to two
/// between them translucent with grass and wood (a scene holds max_layers texture layers: the
/// ones beyond are shown by the transfer function alone).  Camera and light at their defaults,
/// 512 x 512.
nlohmann::ordered_json starter_scene_json(const StarterScene& s);

}  // namespace strata::render
