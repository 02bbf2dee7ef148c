#include "strata/render/starter_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <tuple>
#include <utility>

#include "strata/render/cpu_sampler.h"
#include "strata/render/settings.h"
#include "strata/volume/classify.h"
#include "strata/volume/orientation.h"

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

double starter_haze_alpha(double thickness) {
  return std::clamp(1 - std::pow(0.7, 1 / std::max(thickness, 1.0)), 0.02, 0.3);
}

double starter_checker_w0(double layer_w) {
  return std::max(0.95, 0.5 * (1 + std::clamp(layer_w, 0.0, 1.0)));
}

std::array<Vec3f, 2> display_box(const Geometry& g, const Index3& lo, const Index3& hi) {
  const AxisOrder order = nearest_world_axes(g.direction);
  const Geometry shown = reordered(g, order);
  const Vec3f extent = model_extent(shown);
  std::array<Vec3f, 2> box;
  for (std::size_t a = 0; a < 3; ++a) {
    // The shown axis a is the grid's axis order.from[a], reversed or not; voxel i spans
    // [i, i + 1] / dims of the texture's [0, 1].
    const auto from = std::size_t(order.from[a]);
    const double n = double(g.dims[from]);
    double t0 = double(lo[from]) / n, t1 = double(hi[from] + 1) / n;
    if (order.reversed[a]) std::tie(t0, t1) = std::pair(1 - t1, 1 - t0);
    box[0][a] = float((t0 - 0.5) * extent[a]);
    box[1][a] = float((t1 - 0.5) * extent[a]);
  }
  return box;
}

Camera framing_camera(const std::array<Vec3f, 2>& box, bool anatomical) {
  Camera c;
  if (anatomical) {
    c.azimuth_deg = -60;  // in front (-y) and towards the patient's left (+x)
    c.elevation_deg = 15;
  }
  for (std::size_t a = 0; a < 3; ++a) c.target[a] = 0.5f * (box[0][a] + box[1][a]);
  // The nearest distance at which every corner of the box lies within the field of view, for
  // the camera turned all round (a turntable, the viewer's orbit).  The box's corners are
  // margin enough: a scan's object is rounder than its box.
  std::vector<Vec3f> corners;
  for (int k = 0; k < 8; ++k) {
    Vec3f p;
    for (std::size_t a = 0; a < 3; ++a) p[a] = box[(k >> a) & 1][a] - c.target[a];
    corners.push_back(p);
  }
  const float d = framing_distance(corners, c);
  c.distance = std::max(d, 0.05f);
  return c;
}

float framing_distance(const std::vector<Vec3f>& points, const Camera& c, int steps, float aspect,
                       float margin) {
  // A point at x across and z along the view (from the target) needs |x| <= T (d + z).
  const float T = (1 - margin) * std::tan(0.5f * c.fov_deg * float(std::numbers::pi / 180));
  const auto dot = [](const Vec3f& a, const Vec3f& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  float d = 0;
  // Each point's need is a sinusoid in the azimuth, whose peak 1 degree steps miss by at most
  // 1 - cos(0.5 deg), a 4e-5 of the distance (5 degrees: 1e-3).
  for (int step = 0; step < steps; ++step) {
    Camera turned = c;
    turned.azimuth_deg += 360.0f * float(step) / float(steps);
    turned.target = {0, 0, 0};
    turned.distance = 1;
    const CameraBasis b = camera_basis(turned);
    for (const Vec3f& p : points) {
      const float x = std::abs(dot(p, b.right)), y = std::abs(dot(p, b.up)), z = dot(p, b.forward);
      d = std::max({d, x / (T * aspect) - z, y / T - z, 1.5f * std::sqrt(dot(p, p))});
    }
  }
  return d;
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
  // To a thousandth: the file is for people to read and edit.
  const auto r = [](double x) { return std::round(x * 1000) / 1000; };
  const double outer_alpha = r(s.outer_alpha);
  constexpr double middle_alpha = 0.06;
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
      L["w_range"] = {r(s.checker_w0), 1};  // the outermost shell, not the whole haze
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
  const Camera& c = s.camera;
  j["camera"] = {{"azimuth", r(c.azimuth_deg)},
                 {"elevation", r(c.elevation_deg)},
                 {"distance", r(c.distance)},
                 {"target", {r(c.target[0]), r(c.target[1]), r(c.target[2])}}};
  j["transfer_function"] = tf;
  j["texture_layers"] = layers;
  j["background"] = {0.08, 0.08, 0.1, 1};
  return j;
}

}  // namespace strata::render
