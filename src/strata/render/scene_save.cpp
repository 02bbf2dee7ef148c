// save_scene (scene.h): the scene as edited in the viewer, with its paint baked into images or
// kept as operations.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include "strata/render/scene.h"
#include "strata/util/atomic_file.h"

namespace strata::render {

namespace {

using nlohmann::json;

/// Every number of `j` that a float holds (all that a scene's settings keep) as the shortest
/// decimal that reads back as that float: 0.3, not the 0.30000001192092896 that the float
/// widened to a double prints.
void tidy_floats(json& j) {
  if (j.is_structured()) {
    for (auto& e : j) tidy_floats(e);
  } else if (j.is_number_float()) {
    const double d = j.get<double>();
    const float f = float(d);
    if (double(f) != d || !std::isfinite(f)) return;  // a double the scene holds as one
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, f).ptr;
    double shortest = d;
    std::from_chars(buf, end, shortest);  // locale-free, as to_chars
    j = shortest;
  }
}

/// `p` as the saved scene refers to it: relative to the saved file's folder when that is the
/// original's folder (so a scene folder stays movable), else absolute.
std::string path_for(const std::filesystem::path& p, const std::filesystem::path& from_dir,
                     bool same_dir) {
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(p, ec);
  if (!same_dir || ec) return abs.string();
  const std::filesystem::path rel = std::filesystem::relative(abs, from_dir, ec);
  return ec || rel.empty() ? abs.string() : rel.string();
}

std::string texture_name(const TextureSource& t, const std::filesystem::path& dir, bool same_dir) {
  return t.procedural.empty() ? path_for(t.path, dir, same_dir) : t.procedural;
}

json effects_json(unsigned bits) {
  json e = json::array();
  const std::pair<Effect, const char*> names[] = {{Effect::color, "color"},
                                                  {Effect::bump, "bump"},
                                                  {Effect::displacement, "displacement"},
                                                  {Effect::tam, "tam"},
                                                  {Effect::alpha, "alpha"}};
  for (const auto& [fx, name] : names)
    if (bits & effect_bit(fx)) e.push_back(name);
  return e;
}

json layer_json(const TextureLayer& L, const Scene& sc, const std::filesystem::path& dir,
                bool same_dir) {
  json j;
  j["range"] = {L.value_lo, L.value_hi};
  j["w_range"] = {L.w_lo, L.w_hi};
  if (L.w_textures > 1 && L.texture >= 0 && L.texture + L.w_textures <= int(sc.textures.size())) {
    j["texture"] = json::array();
    for (int t = L.texture; t < L.texture + L.w_textures; ++t)
      j["texture"].push_back(texture_name(sc.textures[std::size_t(t)], dir, same_dir));
  } else if (L.texture >= 0 && L.texture < int(sc.textures.size())) {
    j["texture"] = texture_name(sc.textures[std::size_t(L.texture)], dir, same_dir);
  }
  j["effect"] = effects_json(L.effects);
  j["scale"] = {L.scale_u, L.scale_v};
  j["rotation"] = L.rotation_deg;
  j["offset"] = {L.offset_u, L.offset_v};
  j["w_layers"] = L.w_layers;
  j["wrap"] = L.repeat ? "repeat" : "clamp";
  j["bump_strength"] = L.bump_strength;
  j["displacement"] = L.displacement;
  j["alpha_strength"] = L.alpha_strength;
  if (L.detail_texture >= 0 && L.detail_texture < int(sc.textures.size()))
    j["detail"] = {
        {"texture", texture_name(sc.textures[std::size_t(L.detail_texture)], dir, same_dir)},
        {"scale", L.detail_scale},
        {"strength", L.detail_strength}};
  if (L.solid != SolidKind::none) {
    const char* kinds[] = {"none", "brick", "wood", "marble"};
    j["solid"] = {{"kind", kinds[int(L.solid)]},
                  {"scale", L.solid_scale},
                  {"w0", L.solid_w0},
                  {"w1", L.solid_w1}};
  }
  return j;
}

json camera_json(const Camera& c) {
  return {{"azimuth", c.azimuth_deg}, {"elevation", c.elevation_deg},
          {"distance", c.distance},   {"fov", c.fov_deg},
          {"ortho", c.ortho},         {"ortho_height", c.ortho_height},
          {"target", c.target}};
}

/// A paint operation as parse_paint_op reads it (every key it has, the view's camera whole).
json paint_op_json(const PaintOp& op) {
  json j;
  j["op"] = op.kind == PaintKind::cutaway ? "cutaway"
            : op.kind == PaintKind::brush ? "brush"
                                          : "label";
  if (op.layer >= 0) j["layer"] = op.layer;
  if (op.kind == PaintKind::label) {
    j["at"] = op.at;
    j["text"] = op.text;
    j["size"] = op.text_size;
  } else {
    j["polyline"] = op.polyline;
    j["radius"] = op.radius;
  }
  if (op.kind != PaintKind::cutaway) j["color"] = op.color;
  if (op.kind == PaintKind::cutaway) {
    j["alpha"] = op.alpha;
    j["bevel"] = op.bevel;
  }
  if (op.kind == PaintKind::brush) j["depth"] = op.depth;
  if (op.view)
    j["view"] = {{"camera", camera_json(op.view->camera)},
                 {"size", {op.view->width, op.view->height}}};
  return j;
}

}  // namespace

void save_scene(const std::filesystem::path& path, const Scene& sc, const RenderSettings& s,
                const PaintSet& paint, const std::vector<PaintOp>* ops) {
  const std::filesystem::path dir = path.parent_path().empty() ? "." : path.parent_path();
  std::error_code ec;
  const bool same_dir =
      std::filesystem::equivalent(dir, sc.base_dir.empty() ? "." : sc.base_dir, ec) && !ec;
  json j = sc.json.is_object() ? sc.json : json::object();
  if (sc.volume.phantom)
    j["volume"] = {{"phantom", std::string(to_string(*sc.volume.phantom))},
                   {"size", sc.volume.size}};
  else
    j["volume"] = path_for(sc.volume.path, dir, same_dir);
  if (sc.uvw) {
    if (sc.uvw->analytic) {
      j["uvw"] = {{"analytic", std::string(to_string(*sc.uvw->analytic))}};
      if (sc.uvw->size > 0) j["uvw"]["size"] = sc.uvw->size;
    } else {
      j["uvw"] = path_for(sc.uvw->path, dir, same_dir);
    }
  }
  j["camera"] = camera_json(s.camera);
  json tf = json::array();
  for (const auto& p : s.tf.points) tf.push_back({{"value", p.value}, {"rgba", p.rgba}});
  j["transfer_function"] = tf;
  json layers = json::array();
  for (const auto& L : s.layers) layers.push_back(layer_json(L, sc, dir, same_dir));
  j["texture_layers"] = layers;
  const Light& l = s.light;
  j["light"] = {{"direction", l.direction},
                {"ambient", l.ambient},
                {"diffuse", l.diffuse},
                {"specular", l.specular},
                {"shininess", l.shininess}};
  j["size"] = {s.width, s.height};
  if (s.displacement_mode == DisplacementMode::baked)
    j["displacement_mode"] = "baked";
  else
    j.erase("displacement_mode");
  j.erase("paint");
  if (ops && !ops->empty()) {
    json list = json::array();
    for (const PaintOp& op : *ops) list.push_back(paint_op_json(op));
    j["paint"] = list;
  }
  json images = json::array();
  for (std::size_t L = 0; L < paint.layers.size() && L < s.layers.size(); ++L) {
    if (paint.layers[L].empty()) continue;
    const std::filesystem::path png =
        dir / (path.stem().string() + ".paint" + std::to_string(L) + ".png");
    write_layer_paint(png, paint.layers[L], s.layers[L].w_layers);
    images.push_back({{"layer", L}, {"file", png.filename().string()}});
  }
  if (images.empty())
    j.erase("paint_images");
  else
    j["paint_images"] = images;
  tidy_floats(j);
  write_text_atomically(path, j.dump(2) + "\n");
}

}  // namespace strata::render
