#pragma once
// strata parametrize --scene: a scene file for strata render and strata view of the
// parametrization just written, so that a scan is one command away from a textured picture.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace strata::cli {

/// The intensities where the scene's transfer function steps up: the outer spec's and the
/// layers' thresholds in increasing order, when every spec is "iso:V" (a layer's "@W" ignored)
/// and each layer's lies above the outer one's; else nothing (the scene then shows the cleaned
/// masks, mask_volume).
std::optional<std::vector<double>> iso_thresholds(const std::string& outer,
                                                  const std::vector<std::string>& layers);

struct StarterScene {
  std::filesystem::path scene;   ///< where the scene is written (paths are relative to it)
  std::filesystem::path volume;  ///< the object's volume: the masked scan, or the masks
  std::filesystem::path uvw;     ///< the parametrization
  /// Outer threshold first, then one per layer, increasing (the masks' volume: 500, 1500, ...).
  std::vector<double> thresholds;
  double ramp = 1;  ///< half-width of each opacity step, in intensity units
};

/// The scene: the outer surface opaque with a bump-mapped checker (the parametrization at a
/// glance) when there is no layer, else a translucent haze over the layers (the checker on its
/// outermost shell, w >= 0.95), the innermost opaque with bump-mapped brick and the ones between
/// with their own textures; camera, light and a 512^2 frame at their defaults.
nlohmann::ordered_json starter_scene_json(const StarterScene& s);

/// The ramp's half-width: 2 % of the value range, at most a quarter of the closest gap between
/// thresholds (so the steps do not overlap).
double starter_ramp(const std::vector<double>& thresholds, double value_min, double value_max);

}  // namespace strata::cli
