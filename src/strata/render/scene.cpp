#include "strata/render/scene.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "strata/render/analytic_uvw.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/starter_scene.h"
#include "strata/render/textures.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "strata/volume/orientation.h"
#include "strata/volume/resample.h"

namespace strata::render {

namespace {

using nlohmann::json;

/// A JSON value with its key path, for errors that name the key.
class Node {
 public:
  Node(const json& j, std::string file, std::string path)
      : j_(j), file_(std::move(file)), path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& reason) const {
    throw InputError(file_, (path_.empty() ? "" : path_ + ": ") + reason);
  }
  const json& raw() const { return j_; }
  const std::string& path() const { return path_; }

  Node operator[](const std::string& key) const {
    return Node(j_.at(key), file_, path_.empty() ? key : path_ + "." + key);
  }
  Node operator[](std::size_t i) const {
    return Node(j_.at(i), file_, path_ + "[" + std::to_string(i) + "]");
  }
  bool has(const std::string& key) const { return j_.contains(key); }

  void require_object(const std::set<std::string>& allowed) const {
    if (!j_.is_object()) fail("expected an object, got " + type_name());
    for (const auto& [k, v] : j_.items())
      if (!allowed.count(k)) fail_key(k);
  }
  void require_array() const {
    if (!j_.is_array()) fail("expected an array, got " + type_name());
  }
  std::size_t size() const { return j_.size(); }

  double number(double lo = -1e300, double hi = 1e300) const {
    if (!j_.is_number()) fail("expected a number, got " + type_name());
    const double v = j_.get<double>();
    if (v < lo || v > hi) {
      std::ostringstream s;
      s << v << " is outside [" << lo << ", " << hi << "]";
      fail(s.str());
    }
    return v;
  }
  float f(double lo = -1e30, double hi = 1e30) const { return float(number(lo, hi)); }
  int integer(int lo, int hi) const {
    const double v = number(lo, hi);
    if (v != double(int(v))) fail("expected an integer, got " + j_.dump());
    return int(v);
  }
  bool boolean() const {
    if (!j_.is_boolean()) fail("expected true or false, got " + type_name());
    return j_.get<bool>();
  }
  std::string string() const {
    if (!j_.is_string()) fail("expected a string, got " + type_name());
    return j_.get<std::string>();
  }
  /// The value of the option whose name the string is; else "expected "a", "b" or "c", got
  /// "x"".
  template <class T>
  T choice(std::initializer_list<std::pair<const char*, T>> options) const {
    const std::string v = string();
    std::string names;
    std::size_t k = 0;
    for (const auto& [name, value] : options) {
      if (v == name) return value;
      if (k > 0) names += k + 1 == options.size() ? " or " : ", ";
      names += std::string("\"") + name + "\"";
      ++k;
    }
    fail("expected " + names + ", got \"" + v + "\"");
  }
  template <std::size_t N>
  std::array<float, N> floats(double lo = -1e30, double hi = 1e30) const {
    require_array();
    if (j_.size() != N)
      fail("expected " + std::to_string(N) + " numbers, got " + std::to_string(j_.size()));
    std::array<float, N> out{};
    for (std::size_t i = 0; i < N; ++i) out[i] = (*this)[i].f(lo, hi);
    return out;
  }

 private:
  [[noreturn]] void fail_key(const std::string& k) const {
    throw InputError(file_, (path_.empty() ? k : path_ + "." + k) + ": unknown key");
  }
  std::string type_name() const {
    if (j_.is_null()) return "null";
    if (j_.is_boolean()) return "a boolean";
    if (j_.is_number()) return "a number";
    if (j_.is_string()) return "a string";
    if (j_.is_array()) return "an array";
    return "an object";
  }
  const json& j_;
  std::string file_, path_;
};

std::filesystem::path existing_file(const Node& n, const std::filesystem::path& base) {
  std::filesystem::path p = n.string();
  if (p.is_relative()) p = base / p;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) n.fail("file \"" + p.string() + "\" not found");
  return p;
}

PhantomKind phantom_kind(const Node& n) {
  const std::string s = n.string();
  const auto k = parse_phantom_kind(s);
  if (!k) n.fail("unknown phantom \"" + s + "\"");
  return *k;
}

VolumeSource parse_volume(const Node& n, const std::filesystem::path& base) {
  VolumeSource v;
  if (n.raw().is_string()) {
    // A folder is a DICOM series (read_volume's), any other path must be a file.
    std::filesystem::path p = n.string();
    if (p.is_relative()) p = base / p;
    std::error_code ec;
    v.path = std::filesystem::is_directory(p, ec) ? p : existing_file(n, base);
    return v;
  }
  n.require_object({"phantom", "size"});
  if (!n.has("phantom")) n.fail("expected a file name or {\"phantom\": KIND}");
  v.phantom = phantom_kind(n["phantom"]);
  if (n.has("size")) v.size = n["size"].integer(8, 512);
  return v;
}

UvwSource parse_uvw(const Node& n, const std::filesystem::path& base) {
  UvwSource u;
  if (n.raw().is_string()) {
    u.path = existing_file(n, base);
    return u;
  }
  n.require_object({"analytic", "size"});
  if (!n.has("analytic")) n.fail("expected a file name or {\"analytic\": KIND}");
  u.analytic = phantom_kind(n["analytic"]);
  if (*u.analytic != PhantomKind::sphere && *u.analytic != PhantomKind::onion &&
      *u.analytic != PhantomKind::cylinder)
    n["analytic"].fail("no analytic uvw for \"" + n["analytic"].string() +
                       "\" (sphere, onion or cylinder)");
  if (n.has("size")) u.size = n["size"].integer(8, 512);
  return u;
}

/// "size": [width, height], each in [1, max].
std::array<int, 2> parse_size(const Node& sz, int max) {
  sz.require_array();
  if (sz.size() != 2) sz.fail("expected [width, height]");
  return {sz[0].integer(1, max), sz[1].integer(1, max)};
}

void parse_camera(const Node& n, Camera& c) {
  n.require_object({"azimuth", "elevation", "distance", "fov", "ortho", "ortho_height", "target"});
  if (n.has("azimuth")) c.azimuth_deg = n["azimuth"].f();
  if (n.has("elevation")) c.elevation_deg = n["elevation"].f(-89, 89);
  if (n.has("distance")) c.distance = n["distance"].f(0.01, 1000);
  if (n.has("fov")) c.fov_deg = n["fov"].f(1, 170);
  if (n.has("ortho")) c.ortho = n["ortho"].boolean();
  if (n.has("ortho_height")) c.ortho_height = n["ortho_height"].f(1e-3, 1000);
  if (n.has("target")) c.target = n["target"].floats<3>(-100, 100);
}

TransferFunction parse_tf(const Node& n) {
  n.require_array();
  if (n.size() < 1) n.fail("needs at least one point");
  TransferFunction tf;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const Node p = n[i];
    p.require_object({"value", "rgba"});
    if (!p.has("value") || !p.has("rgba"))
      p.fail("expected {\"value\": V, \"rgba\": [r, g, b, a]}");
    TransferFunction::Point q;
    q.value = p["value"].f();
    q.rgba = p["rgba"].floats<4>(0, 1);
    if (!tf.points.empty() && q.value < tf.points.back().value)
      p["value"].fail("points must be sorted by value");
    tf.points.push_back(q);
  }
  return tf;
}

std::optional<Effect> parse_effect_name(const std::string& s) {
  if (s == "color") return Effect::color;
  if (s == "bump") return Effect::bump;
  if (s == "displacement") return Effect::displacement;
  if (s == "tam" || s == "hatching") return Effect::tam;
  if (s == "alpha") return Effect::alpha;
  return std::nullopt;
}

unsigned parse_effects(const Node& n) {
  auto one = [](const Node& e) {
    const std::string s = e.string();
    const auto k = parse_effect_name(s);
    if (!k) e.fail("unknown effect \"" + s + "\" (expected color, bump, displacement, tam, alpha)");
    return effect_bit(*k);
  };
  if (n.raw().is_string()) return one(n);
  n.require_array();
  unsigned bits = 0;
  for (std::size_t i = 0; i < n.size(); ++i) bits |= one(n[i]);
  return bits;
}

int add_texture(const TextureSource& src, std::vector<TextureSource>& list) {
  for (std::size_t i = 0; i < list.size(); ++i)
    if (list[i] == src) return int(i);
  list.push_back(src);
  return int(list.size() - 1);
}

int texture_index(const Node& n, const std::filesystem::path& base,
                  std::vector<TextureSource>& list) {
  const std::string s = n.string();
  TextureSource src;
  const auto names = procedural_texture_names();
  if (std::find(names.begin(), names.end(), s) != names.end())
    src.procedural = s;
  else if (s.find('.') != std::string::npos || s.find('/') != std::string::npos)
    src.path = existing_file(n, base);
  else
    n.fail("unknown texture \"" + s +
           "\" (a file name, or checker, brick, grass, wood, marble, leaf)");
  return add_texture(src, list);
}

TextureLayer parse_layer(const Node& n, const std::filesystem::path& base,
                         std::vector<TextureSource>& list) {
  n.require_object({"range", "w_range", "texture", "effect", "scale", "rotation", "offset",
                    "w_layers", "wrap", "bump_strength", "displacement", "alpha_strength", "detail",
                    "solid"});
  TextureLayer L;
  if (!n.has("range")) n.fail("missing key \"range\" ([lo, hi] intensities)");
  const auto r = n["range"].floats<2>();
  // A reversed range holds nothing: the layer would silently never show.
  if (r[0] > r[1]) n["range"].fail("expected [lo, hi] with lo <= hi");
  L.value_lo = r[0];
  L.value_hi = r[1];
  if (n.has("w_range")) {
    const auto w = n["w_range"].floats<2>(0, 1);
    if (w[0] > w[1]) n["w_range"].fail("expected [lo, hi] with lo <= hi");
    L.w_lo = w[0];
    L.w_hi = w[1];
  }
  if (!n.has("texture")) {
    L.texture = add_texture({"checker", {}}, list);
  } else if (n["texture"].raw().is_array()) {
    // One texture per depth slab, outermost last (w = 1): consecutive array layers, so each is
    // added anew (add_texture would reuse an earlier one out of the run).
    const Node t = n["texture"];
    if (t.size() < 1 || t.size() > 16) t.fail("expected 1 to 16 textures, one per depth slab");
    L.w_textures = int(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
      std::vector<TextureSource> one;
      texture_index(t[i], base, one);
      list.push_back(one[0]);
      if (i == 0) L.texture = int(list.size() - 1);
    }
  } else {
    L.texture = texture_index(n["texture"], base, list);
  }
  if (n.has("effect")) L.effects = parse_effects(n["effect"]);
  if (n.has("scale")) {
    const auto s = n["scale"].floats<2>(1e-3, 1e3);
    L.scale_u = s[0];
    L.scale_v = s[1];
  }
  if (n.has("rotation")) L.rotation_deg = n["rotation"].f();
  if (n.has("offset")) {
    const auto o = n["offset"].floats<2>();
    L.offset_u = o[0];
    L.offset_v = o[1];
  }
  if (n.has("w_layers")) L.w_layers = n["w_layers"].integer(1, 64);
  if (n.has("wrap")) L.repeat = n["wrap"].choice({std::pair{"repeat", true}, {"clamp", false}});
  if (n.has("bump_strength")) L.bump_strength = n["bump_strength"].f(-100, 100);
  if (n.has("displacement")) L.displacement = n["displacement"].f(-16, 16);
  if (n.has("alpha_strength")) L.alpha_strength = n["alpha_strength"].f(0, 1);
  if (n.has("detail")) {
    const Node d = n["detail"];
    d.require_object({"texture", "scale", "strength"});
    if (!d.has("texture")) d.fail("missing key \"texture\"");
    L.detail_texture = texture_index(d["texture"], base, list);
    if (d.has("scale")) L.detail_scale = d["scale"].f(1e-3, 1e3);
    if (d.has("strength")) L.detail_strength = d["strength"].f(0, 1);
  }
  if (n.has("solid")) {
    const Node s = n["solid"];
    s.require_object({"kind", "scale", "w0", "w1"});
    if (!s.has("kind")) s.fail("missing key \"kind\" (brick, wood, marble)");
    const std::string k = s["kind"].string();
    if (k == "brick")
      L.solid = SolidKind::brick;
    else if (k == "wood")
      L.solid = SolidKind::wood;
    else if (k == "marble")
      L.solid = SolidKind::marble;
    else
      s["kind"].fail("unknown solid texture \"" + k + "\" (expected brick, wood, marble)");
    if (s.has("scale")) L.solid_scale = s["scale"].f(1e-3, 1e3);
    if (s.has("w0")) L.solid_w0 = s["w0"].f(0, 1);
    if (s.has("w1")) L.solid_w1 = s["w1"].f(0, 1);
    if (!(L.solid_w0 < L.solid_w1))  // smoothstep(w0, w1, w) needs w0 < w1
      s.fail("w0 (" + std::to_string(L.solid_w0) + ") is not below w1 (" +
             std::to_string(L.solid_w1) +
             "): the 3D texture shows below w0 and blends into the 2D one up to w1");
  }
  return L;
}

std::array<float, 2> point(const Node& n) { return n.floats<2>(-1e6, 1e6); }

PaintOp parse_paint_op(const Node& n) {
  n.require_object({"op", "layer", "polyline", "at", "radius", "color", "alpha", "depth", "bevel",
                    "text", "size", "view"});
  if (!n.has("op")) n.fail("missing key \"op\" (cutaway, brush or label)");
  const std::string k = n["op"].string();
  PaintOp op;
  if (k == "cutaway")
    op.kind = PaintKind::cutaway;
  else if (k == "brush")
    op.kind = PaintKind::brush;
  else if (k == "label")
    op.kind = PaintKind::label;
  else
    n["op"].fail("unknown paint op \"" + k + "\" (expected cutaway, brush, label)");
  if (n.has("layer")) op.layer = n["layer"].integer(0, max_layers - 1);
  if (op.kind == PaintKind::label) {
    if (!n.has("at") || !n.has("text")) n.fail("a label needs \"at\": [x, y] and \"text\"");
    if (n.has("polyline")) n["polyline"].fail("a label takes \"at\", not a polyline");
    op.at = point(n["at"]);
    op.text = n["text"].string();
    if (op.text.empty()) n["text"].fail("empty text");
    if (n.has("size")) op.text_size = n["size"].f(4, 512);
  } else {
    if (!n.has("polyline")) n.fail("a stroke needs \"polyline\": [[x, y], ...]");
    const Node pl = n["polyline"];
    pl.require_array();
    if (pl.size() < 1) pl.fail("needs at least one point");
    for (std::size_t i = 0; i < pl.size(); ++i) op.polyline.push_back(point(pl[i]));
    if (n.has("at") || n.has("text")) n.fail("\"at\" and \"text\" are for labels");
  }
  if (n.has("radius")) op.radius = n["radius"].f(0.5, 4096);
  if (n.has("color")) op.color = n["color"].floats<4>(0, 1);
  if (n.has("alpha")) op.alpha = n["alpha"].f(0, 1);
  if (n.has("depth")) op.depth = n["depth"].integer(0, 64);
  if (n.has("bevel")) op.bevel = n["bevel"].f(0, 1);
  if (n.has("view")) {
    // The viewer's: the camera as the scene's key says it (every key written) and the frame's
    // size in pixels.
    const Node v = n["view"];
    v.require_object({"camera", "size"});
    if (!v.has("camera") || !v.has("size"))
      v.fail("expected {\"camera\": {...}, \"size\": [width, height]}");
    PaintView pv;
    parse_camera(v["camera"], pv.camera);
    const auto [w, h] = parse_size(v["size"], 16384);  // a window at --render-scale 2, HiDPI
    pv.width = w;
    pv.height = h;
    op.view = pv;
  }
  return op;
}

void parse_paint(const Node& root, Scene& s, const std::filesystem::path& base) {
  if (root.has("paint")) {
    const Node ops = root["paint"];
    ops.require_array();
    for (std::size_t i = 0; i < ops.size(); ++i) {
      s.paint.push_back(parse_paint_op(ops[i]));
      if (s.paint.back().layer >= int(s.settings.layers.size()))
        ops[i]["layer"].fail("no such texture layer");
    }
    if (!s.paint.empty() && !s.uvw) ops.fail("painting needs a \"uvw\" volume");
  }
  if (root.has("paint_images")) {
    const Node imgs = root["paint_images"];
    imgs.require_array();
    for (std::size_t i = 0; i < imgs.size(); ++i) {
      const Node e = imgs[i];
      e.require_object({"layer", "file"});
      if (!e.has("layer") || !e.has("file")) e.fail("expected {\"layer\": L, \"file\": PNG}");
      Scene::PaintImage pi;
      pi.layer = e["layer"].integer(0, max_layers - 1);
      if (pi.layer >= int(s.settings.layers.size())) e["layer"].fail("no such texture layer");
      for (const auto& other : s.paint_images)
        if (other.layer == pi.layer) e["layer"].fail("layer already has a paint image");
      pi.path = existing_file(e["file"], base);
      s.paint_images.push_back(pi);
    }
  }
}

void parse_light(const Node& n, Light& l) {
  n.require_object({"direction", "ambient", "diffuse", "specular", "shininess"});
  if (n.has("direction")) l.direction = n["direction"].floats<3>();
  if (n.has("ambient")) l.ambient = n["ambient"].f(0, 10);
  if (n.has("diffuse")) l.diffuse = n["diffuse"].f(0, 10);
  if (n.has("specular")) l.specular = n["specular"].f(0, 10);
  if (n.has("shininess")) l.shininess = n["shininess"].f(1, 1000);
}

void parse_illumination(const Node& n, Illumination& il) {
  n.require_object({"mode", "direction", "occlusion", "cone_angle", "scattering", "scatter_angle",
                    "chroma", "resolution"});
  if (n.has("mode"))
    il.mode = n["mode"].choice({std::pair{"phong", IlluminationMode::phong},
                                {"volumetric", IlluminationMode::volumetric}});
  if (n.has("direction")) {
    il.direction = n["direction"].floats<3>();
    if (il.direction == Vec3f{0, 0, 0}) n["direction"].fail("must not be [0, 0, 0]");
  }
  if (n.has("occlusion")) il.occlusion = n["occlusion"].f(0, 1);
  if (n.has("cone_angle")) il.cone_angle_deg = n["cone_angle"].f(0, 80);
  if (n.has("scattering")) il.scattering = n["scattering"].f(0, 1);
  if (n.has("scatter_angle")) il.scatter_angle_deg = n["scatter_angle"].f(0, 45);
  if (n.has("chroma")) il.chroma = n["chroma"].f(0, 1);
  if (n.has("resolution")) il.resolution = n["resolution"].f(0.125, 1);
}

}  // namespace

Scene parse_scene(const json& j, const std::string& name, const std::filesystem::path& base) {
  // The report beside a parametrization (NAME.uvw.json) is the JSON file most often given by
  // mistake: say what it is rather than name its first key as unknown.
  if (j.is_object() && !j.contains("volume") && j.contains("input") && j.contains("options") &&
      j.contains("layers"))
    throw InputError(name,
                     "is the report of strata parametrize, not a scene; a scene names a "
                     "\"volume\" (parametrize --scene NAME.json writes one for the scan)");
  const Node root(j, name, "");
  root.require_object({"volume",
                       "uvw",
                       "camera",
                       "transfer_function",
                       "texture_layers",
                       "light",
                       "background",
                       "size",
                       "sample_distance",
                       "filter",
                       "displacement_mode",
                       "seam_tau",
                       "debug",
                       "jitter",
                       "empty_space_skipping",
                       "early_termination",
                       "hit_threshold",
                       "texture_size",
                       "paint_size",
                       "illumination",
                       "paint",
                       "paint_images",
                       "orientation"});
  Scene s;
  RenderSettings& r = s.settings;
  if (root.has("orientation")) {
    const Node o = root["orientation"];
    const std::string v = o.string();
    s.stored_axes = direction_of_code(v);
    if (!s.stored_axes && v != "patient" && v != "stored")
      o.fail(
          "expected \"patient\", \"stored\" or three letters saying where the stored axes "
          "point (\"LPI\": i towards the patient's left, j posterior, k inferior), got \"" +
          v + "\"");
    s.patient_orientation = v != "stored";
  }
  if (!root.has("volume")) root.fail("missing key \"volume\"");
  s.volume = parse_volume(root["volume"], base);
  if (root.has("uvw")) s.uvw = parse_uvw(root["uvw"], base);
  if (root.has("camera")) {
    const Node c = root["camera"];
    parse_camera(c, r.camera);
    s.frame_distance = !c.has(r.camera.ortho ? "ortho_height" : "distance");
    s.frame_target = !c.has("target");
  }
  if (!root.has("transfer_function")) root.fail("missing key \"transfer_function\"");
  r.tf = parse_tf(root["transfer_function"]);
  if (root.has("texture_layers")) {
    const Node layers = root["texture_layers"];
    layers.require_array();
    if (layers.size() > std::size_t(max_layers))
      layers.fail("at most " + std::to_string(max_layers) + " layers, got " +
                  std::to_string(layers.size()));
    for (std::size_t i = 0; i < layers.size(); ++i)
      r.layers.push_back(parse_layer(layers[i], base, s.textures));
    if (!r.layers.empty() && !s.uvw) layers.fail("texture layers need a \"uvw\" volume");
  }
  if (root.has("light")) parse_light(root["light"], r.light);
  if (root.has("background")) r.background = root["background"].floats<4>(0, 1);
  if (root.has("size")) {
    const auto [w, h] = parse_size(root["size"], 8192);
    r.width = w;
    r.height = h;
  }
  if (root.has("sample_distance")) r.sample_distance = root["sample_distance"].f(0.01, 16);
  if (root.has("filter"))
    r.filter = root["filter"].choice(
        {std::pair{"seam_aware", UvwFilter::seam_aware}, {"trilinear", UvwFilter::trilinear}});
  if (root.has("displacement_mode"))
    r.displacement_mode =
        root["displacement_mode"].choice({std::pair{"per_sample", DisplacementMode::per_sample},
                                          {"baked", DisplacementMode::baked}});
  if (root.has("seam_tau")) r.seam_tau = root["seam_tau"].f(1e-4, 1);
  if (root.has("debug")) {
    r.debug = root["debug"].choice({std::pair{"none", DebugView::none},
                                    {"uvw", DebugView::uvw},
                                    {"checker", DebugView::checker}});
    if (r.debug != DebugView::none && !s.uvw)
      root["debug"].fail("debug views need a \"uvw\" volume");
  }
  if (root.has("jitter")) r.jitter = root["jitter"].boolean();
  if (root.has("empty_space_skipping"))
    r.empty_space_skipping = root["empty_space_skipping"].boolean();
  if (root.has("early_termination")) r.early_termination = root["early_termination"].boolean();
  if (root.has("hit_threshold")) r.hit_threshold = root["hit_threshold"].f();
  if (root.has("texture_size")) s.texture_size = root["texture_size"].integer(4, 4096);
  if (root.has("paint_size")) s.paint_size = root["paint_size"].integer(64, 4096);
  if (root.has("illumination")) parse_illumination(root["illumination"], r.illumination);
  parse_paint(root, s, base);
  s.json = j;
  s.base_dir = base;
  return s;
}

Scene load_scene(const std::filesystem::path& path) {
  std::ifstream f(path);
  if (!f) throw InputError(path.string(), "cannot open scene file");
  json j;
  try {
    j = json::parse(f);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    throw InputError(path.string(), "invalid JSON: " + what);
  }
  return parse_scene(j, path.string(), path.parent_path());
}

namespace {

/// A uvw file of the volume's dims whose grid, as its header places it, lies more than half a
/// voxel from the volume's somewhere (or is turned against it): made for another scan, another
/// crop or a segmentation on its own grid.  Its voxels are taken as the volume's (the scenes of
/// files without a place depend on it), so a warning, not an error.  Files that say nothing of
/// their place (origin 0, spacing 1, identity: raw exports, the phantoms) are not compared.
std::optional<std::string> misplaced_uvw(const Geometry& uvw, const Geometry& volume,
                                         const std::string& path) {
  const Geometry blank{uvw.dims};
  if (uvw.same_grid(blank) || volume.same_grid(Geometry{volume.dims})) return std::nullopt;
  // The largest distance between a box corner as the uvw places it and as the volume does, in
  // millimetres and in the volume's voxels (index units).
  double mm = 0, voxels = 0;
  for (int c = 0; c < 8; ++c) {
    Vec3 x;
    for (int a = 0; a < 3; ++a) x[a] = (c >> a & 1) ? double(uvw.dims[a]) - 0.5 : -0.5;
    const Vec3 p = uvw.index_to_world(x), q = volume.index_to_world(x);
    const Vec3 i = volume.world_to_index(p);
    double d2 = 0, i2 = 0;
    for (int a = 0; a < 3; ++a) {
      d2 += (p[a] - q[a]) * (p[a] - q[a]);
      i2 += (i[a] - x[a]) * (i[a] - x[a]);
    }
    mm = std::max(mm, std::sqrt(d2));
    voxels = std::max(voxels, std::sqrt(i2));
  }
  if (!(voxels > 0.5)) return std::nullopt;
  std::ostringstream os;
  os.precision(3);
  os << "uvw " << path << ": its grid lies up to " << mm << " mm (" << voxels
     << " voxels) from the volume's, as the two files place them: a parametrization of another "
        "scan or crop? Its voxels are taken as the volume's, voxel for voxel";
  return os.str();
}

}  // namespace

SceneData load_scene_data(const Scene& scene) {
  SceneData d;
  int phantom_size = scene.volume.size;
  if (scene.volume.phantom) {
    d.volume = make_phantom(*scene.volume.phantom, {.size = scene.volume.size}).volume;
  } else {
    const Volume v = read_volume(scene.volume.path);
    d.volume = v.as_float();
    phantom_size = int(v.geom().dims[0]);
  }
  if (scene.uvw) {
    if (scene.uvw->analytic) {
      const int size = scene.uvw->size > 0 ? scene.uvw->size : phantom_size;
      d.uvw = analytic_uvw(*scene.uvw->analytic, {.size = size});
    } else {
      d.uvw = read_uvw(scene.uvw->path);
    }
    // The volume's grid (the parametrization of this scan, or an analytic uvw of its size), or
    // another grid over the same box: the parametrization of a coarsened copy (strata
    // parametrize --downsample), which the renderer looks up at the same texture coordinates.
    if (d.uvw->geom.dims == d.volume.geom.dims) {
      if (!scene.uvw->analytic)
        if (auto w = misplaced_uvw(d.uvw->geom, d.volume.geom, scene.uvw->path.string()))
          d.warnings.push_back(*w);
      d.uvw->geom = d.volume.geom;
    } else if (scene.uvw->analytic)
      throw InputError("uvw", "uvw dims differ from the volume's");
    else if (!same_box(d.uvw->geom, d.volume.geom))
      throw InputError(scene.uvw->path.string(),
                       "its " + dims_text(d.uvw->geom.dims) + " voxels cover another box than " +
                           "the volume's " + dims_text(d.volume.geom.dims) +
                           " (parametrize this volume, or a --downsample of it; the scene's "
                           "uvw)");
  }
  for (std::size_t k = 0; k < scene.textures.size(); ++k) {
    const TextureSource& t = scene.textures[k];
    if (!t.procedural.empty()) {
      d.textures.push_back(*procedural_texture(t.procedural, scene.texture_size));
      continue;
    }
    try {
      d.textures.push_back(load_image(t.path));
    } catch (const InputError& e) {
      // The file's own reason, and which key of the scene named it.
      std::string key;
      const auto& layers = scene.settings.layers;
      for (std::size_t i = 0; i < layers.size() && key.empty(); ++i) {
        const int lo = layers[i].texture, hi = lo + std::max(1, layers[i].w_textures);
        if (int(k) >= lo && int(k) < hi)
          key = "texture_layers[" + std::to_string(i) + "].texture";
        else if (layers[i].detail_texture == int(k))
          key = "texture_layers[" + std::to_string(i) + "].detail.texture";
      }
      throw InputError(e.subject(), e.reason() + (key.empty() ? "" : " (the scene's " + key + ")"));
    }
  }
  d.paint.size = scene.paint_size;
  int paint_size = 0;
  for (const auto& pi : scene.paint_images) {
    if (d.paint.layers.size() < scene.settings.layers.size())
      d.paint.layers.resize(scene.settings.layers.size());
    d.paint.layers[std::size_t(pi.layer)] = read_layer_paint(
        pi.path, std::max(1, scene.settings.layers[std::size_t(pi.layer)].w_layers), paint_size);
  }
  if (paint_size > 0 && paint_size != d.paint.size && scene.json.contains("paint_size"))
    d.warnings.push_back("paint_size " + std::to_string(d.paint.size) +
                         " is not used: the scene's paint images are " +
                         std::to_string(paint_size) +
                         " texels a side, and the paint stays on "
                         "them (remove the paint images to paint at another size)");
  if (paint_size > 0) d.paint.size = paint_size;
  return d;
}

void orient_for_display(Grid<float>& volume, UvwVolume* uvw, const Mat3* axes) {
  const AxisOrder order = nearest_world_axes(axes ? *axes : volume.geom.direction);
  if (order.identity()) return;
  volume.data = reordered(volume.geom, volume.data, order);
  volume.geom = reordered(volume.geom, order);
  if (uvw) {
    uvw->data = reordered(uvw->geom, uvw->data, order);
    uvw->geom = reordered(uvw->geom, order);
  }
}

void frame_camera(Scene& scene, const Grid<float>& shown) {
  Camera& cam = scene.settings.camera;
  if (!scene.frame_distance && !scene.frame_target) return;
  const float thr = hit_threshold(scene.settings);
  const Index3& n = shown.dims();
  if (!std::isfinite(thr) || n[0] * n[1] * n[2] == 0) return;
  // Occupancy of cells of c voxels per side: which hold a visible voxel.
  const std::int64_t c = std::max<std::int64_t>(1, (std::max({n[0], n[1], n[2]}) + 31) / 32);
  const Index3 m{(n[0] + c - 1) / c, (n[1] + c - 1) / c, (n[2] + c - 1) / c};
  std::vector<char> occupied(std::size_t(m[0] * m[1] * m[2]), 0);
  auto cell = [&](std::int64_t i, std::int64_t j, std::int64_t k) -> char& {
    return occupied[std::size_t((k * m[1] + j) * m[0] + i)];
  };
  bool any = false;
  for (std::int64_t z = 0; z < n[2]; ++z)
    for (std::int64_t y = 0; y < n[1]; ++y)
      for (std::int64_t x = 0; x < n[0]; ++x)
        if (shown(x, y, z) >= thr) {
          cell(x / c, y / c, z / c) = 1;
          any = true;
        }
  if (!any) return;
  // The corners of the occupied cells on the occupancy's boundary, in model space (the box
  // centred at 0, longest side 1; voxel i spans [i, i + 1) / N of it).
  const Vec3f ext = model_extent(shown.geom);
  auto model = [&](std::int64_t i, int a) {
    return (float(std::min(i * c, n[a])) / float(n[a]) - 0.5f) * ext[a];
  };
  auto is_occupied = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return i >= 0 && j >= 0 && k >= 0 && i < m[0] && j < m[1] && k < m[2] && cell(i, j, k);
  };
  std::vector<Vec3f> points;
  Vec3f lo{ext[0], ext[1], ext[2]}, hi{-ext[0], -ext[1], -ext[2]};
  for (std::int64_t k = 0; k < m[2]; ++k)
    for (std::int64_t j = 0; j < m[1]; ++j)
      for (std::int64_t i = 0; i < m[0]; ++i) {
        if (!cell(i, j, k)) continue;
        if (is_occupied(i - 1, j, k) && is_occupied(i + 1, j, k) && is_occupied(i, j - 1, k) &&
            is_occupied(i, j + 1, k) && is_occupied(i, j, k - 1) && is_occupied(i, j, k + 1))
          continue;
        for (int q = 0; q < 8; ++q) {
          const Vec3f p{model(i + (q & 1), 0), model(j + ((q >> 1) & 1), 1),
                        model(k + ((q >> 2) & 1), 2)};
          points.push_back(p);
          for (std::size_t a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[a]);
            hi[a] = std::max(hi[a], p[a]);
          }
        }
      }
  if (scene.frame_target)
    for (std::size_t a = 0; a < 3; ++a) cam.target[a] = 0.5f * (lo[a] + hi[a]);
  if (!scene.frame_distance) return;
  for (Vec3f& p : points)
    for (std::size_t a = 0; a < 3; ++a) p[a] -= cam.target[a];
  const float aspect = float(scene.settings.width) / float(std::max(1, scene.settings.height));
  constexpr float margin = 0.04f;
  if (cam.ortho) {
    // Orthographic: the picture's height that holds every point at every azimuth.
    float h = 0;
    for (int step = 0; step < 72; ++step) {
      Camera turned = cam;
      turned.azimuth_deg += 5.0f * float(step);
      turned.target = {0, 0, 0};
      turned.distance = 1;
      const CameraBasis b = camera_basis(turned);
      for (const Vec3f& p : points) {
        const float x = p[0] * b.right[0] + p[1] * b.right[1] + p[2] * b.right[2];
        const float y = p[0] * b.up[0] + p[1] * b.up[1] + p[2] * b.up[2];
        h = std::max({h, 2 * std::abs(y), 2 * std::abs(x) / aspect});
      }
    }
    cam.ortho_height = std::max(h / (1 - margin), 1e-3f);
  } else {
    cam.distance = std::max(framing_distance(points, cam, 72, aspect, margin), 0.05f);
  }
}

Scene phantom_scene(PhantomKind kind, int size) {
  Scene s;
  s.volume.phantom = kind;
  s.volume.size = size;
  if (kind == PhantomKind::sphere || kind == PhantomKind::onion || kind == PhantomKind::cylinder)
    s.uvw = UvwSource{{}, kind, 0};
  RenderSettings& r = s.settings;
  r.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
  if (s.uvw) {
    s.textures.push_back({"brick", {}});
    TextureLayer L;
    L.value_lo = 400;
    L.value_hi = 1e9f;
    L.texture = 0;
    L.effects = effect_bit(Effect::color) | effect_bit(Effect::bump);
    L.scale_u = 4;
    L.scale_v = 2;
    r.layers.push_back(L);
  }
  return s;
}

}  // namespace strata::render
