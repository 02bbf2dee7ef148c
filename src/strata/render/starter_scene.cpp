#include "strata/render/starter_scene.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "strata/render/settings.h"
#include "strata/volume/classify.h"

namespace strata::render {

std::optional<std::vector<double>> iso_thresholds(const std::string& outer,
                                                  const std::vector<std::string>& layers) {
  std::vector<double> t;
  for (std::size_t i = 0; i <= layers.size(); ++i) {
    std::string text = i == 0 ? outer : layers[i - 1];
    if (i > 0) text = text.substr(0, text.find('@'));  // "iso:1500@0.4": the layer's w
    if (text.rfind("iso:", 0) != 0) return std::nullopt;
    t.push_back(parse_spec(text).a);
  }
  std::sort(t.begin() + 1, t.end());
  for (std::size_t i = 1; i < t.size(); ++i)
    if (!(t[i] > t[i - 1])) return std::nullopt;  // a layer at or below the outer surface
  return t;
}

double starter_ramp(const std::vector<double>& thresholds, double value_min, double value_max) {
  double r = 0.02 * std::max(value_max - value_min, 1e-6);
  for (std::size_t i = 1; i < thresholds.size(); ++i)
    r = std::min(r, 0.25 * (thresholds[i] - thresholds[i - 1]));
  return r;
}

namespace {

/// A path as the scene refers to it: relative to the scene's folder when it can be.
std::string scene_relative(const std::filesystem::path& p, const std::filesystem::path& scene) {
  std::error_code ec;
  const auto abs = std::filesystem::absolute(p, ec);
  const auto dir = std::filesystem::absolute(scene, ec).parent_path();
  const auto rel = std::filesystem::relative(abs, dir, ec);
  return ec || rel.empty() ? abs.string() : rel.generic_string();
}

nlohmann::ordered_json tf_point(double value, const std::array<double, 3>& rgb, double a) {
  return {{"value", value}, {"rgba", {rgb[0], rgb[1], rgb[2], a}}};
}

}  // namespace

nlohmann::ordered_json starter_scene_json(const StarterScene& s) {
  using J = nlohmann::ordered_json;
  // Skin-like for the outer surface, bone-like for the innermost layer, others between; the
  // surfaces above the innermost one are a haze it shows through.
  const std::array<double, 3> outer_rgb{0.9, 0.75, 0.65}, inner_rgb{0.95, 0.93, 0.88},
      middle_rgb{0.8, 0.45, 0.4};
  constexpr double outer_alpha = 0.04, middle_alpha = 0.06;
  const char* middle_textures[] = {"grass", "wood"};  // max_layers - 2 of them
  const std::size_t n = s.thresholds.size();
  J tf = J::array(), layers = J::array();
  for (std::size_t i = 0; i < n; ++i) {
    const bool innermost = i + 1 == n;
    const auto& rgb = i == 0 ? outer_rgb : innermost ? inner_rgb : middle_rgb;
    const double alpha = innermost ? 1.0 : i == 0 ? outer_alpha : middle_alpha;
    const auto& below_rgb = i <= 1 ? outer_rgb : middle_rgb;
    const double below = i == 0 ? 0.0 : i == 1 ? outer_alpha : middle_alpha;
    const double t = s.thresholds[i];
    tf.push_back(tf_point(t - s.ramp, below_rgb, below));
    tf.push_back(tf_point(t + s.ramp, rgb, alpha));
    J L;
    // 1e9, not more: the range is stored as a float, and a saved scene must load again.
    L["range"] = {t - s.ramp, innermost ? 1e9 : s.thresholds[i + 1] - s.ramp};
    if (innermost) {
      L["texture"] = n == 1 ? "checker" : "brick";
      L["effect"] = {"color", "bump"};
      L["scale"] = n == 1 ? J{8, 4} : J{6, 4};
    } else if (i == 0) {
      L["w_range"] = {0.95, 1};  // the outermost shell, not the whole haze
      L["texture"] = "checker";
      L["effect"] = {"color"};
      L["scale"] = {8, 4};
    } else if (i - 1 < std::size(middle_textures)) {
      L["texture"] = middle_textures[i - 1];
      L["effect"] = {"color"};
      L["scale"] = {6, 3};
    } else {
      continue;  // beyond max_layers texture layers: the transfer function shows it
    }
    layers.push_back(L);
  }
  static_assert(max_layers == 4, "outer, two middle layers and the innermost");
  J j;
  j["volume"] = scene_relative(s.volume, s.scene);
  j["uvw"] = scene_relative(s.uvw, s.scene);
  j["size"] = {512, 512};
  j["transfer_function"] = tf;
  j["texture_layers"] = layers;
  j["background"] = {0.08, 0.08, 0.1, 1};
  return j;
}

}  // namespace strata::render
