// strata demo [-o DIR] [--scan FILE --outer SPEC [--layer SPEC]]: the gallery of the paper's
// figures on phantoms that are parametrized by the real pipeline (steps 1-5, not the analytic
// uvw) and rendered headless: Fig. 12 (uvw as rgb), Fig. 7 (seam-aware vs trilinear uvw
// filtering), Fig. 2 b-g (the effects on the cylinder), Fig. 1 (a texture per layer), and the same
// kind of panels for a real scan.  DIR/index.md and DIR/index.html show every image with its
// caption and the parametrization quality report.  The index is written last, so a failed run
// leaves none.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <tuple>

#include "commands.h"
#include "outer.h"
#include "strata/param/pipeline.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/paint.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/render/textures.h"
#include "strata/render/uvw.h"
#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"
#include "strata/volume/io.h"
#include "strata/volume/phantom.h"

namespace strata::cli {

namespace {

namespace fs = std::filesystem;
using render::Effect;
using render::effect_bit;
using render::RenderSettings;
using render::TextureLayer;

struct DemoArgs {
  std::string output = "demo-out", scan;
  OuterArgs outer;
  std::vector<std::string> layers;
  int layer_close = 0;
  std::string skeleton_open = "auto";  // R or auto (add_skeleton_open_option)
  std::string downsample = "1";        // N or auto (parse_downsample)
  int size = 96;    ///< the hand phantom's; the others get 2/3 of it (at least 40)
  int image = 256;  ///< pixels per side of every image
};

// The 2D texture array of every panel (TextureLayer::texture indexes it; Gallery fills it).
enum Tex { checker, brick, grass, wood, marble, leaf, holes, skin, flesh, cut_skin };

/// The built-in textures are opaque; alpha mapping (Fig. 2f, the cutaways of Fig. 10) needs one
/// with holes: the checker's light squares kept, its dark squares transparent.
render::Image holes_texture(int size) {
  render::Image img = *render::procedural_texture("checker", size);
  for (std::size_t i = 0; i < img.rgba.size(); i += 4)
    img.rgba[i + 3] = img.rgba[i] + img.rgba[i + 1] + img.rgba[i + 2] > 3 * 128 ? 255 : 0;
  return img;
}

/// A built-in texture recoloured: `rgb` scaled by the texture's luminance, its contrast kept low
/// (the skin and the red soft tissue of Fig. 9, which has photographs there).
render::Image tinted(const char* name, int size, render::Vec3f rgb) {
  render::Image img = *render::procedural_texture(name, size);
  for (std::size_t i = 0; i < img.rgba.size(); i += 4) {
    const float lum =
        (0.2126f * img.rgba[i] + 0.7152f * img.rgba[i + 1] + 0.0722f * img.rgba[i + 2]) / 255;
    for (std::size_t c = 0; c < 3; ++c)
      img.rgba[i + c] =
          std::uint8_t(std::lround(255 * std::clamp(rgb[c] * (0.7f + 0.45f * lum), 0.0f, 1.0f)));
  }
  return img;
}

struct Panel {
  std::string file, title, caption;
};

/// One parametrized object: its intensities, its uvw, and the pipeline's report.
struct Object {
  std::string name;
  Grid<float> volume;
  render::UvwVolume uvw;
  nlohmann::ordered_json report;
};

/// The camera's azimuth and elevation (degrees) towards the centroid of the voxels where u or v
/// wraps between neighbours: the seam, which Fig. 7 looks at.  The cut is where the pipeline put
/// it, so the camera has to find it rather than assume it.
std::pair<float, float> seam_direction(const render::UvwVolume& uvw) {
  const auto& d = uvw.geom.dims;
  double s[3] = {0, 0, 0};
  for (std::int64_t k = 0; k + 1 < d[2]; ++k)
    for (std::int64_t j = 0; j + 1 < d[1]; ++j)
      for (std::int64_t i = 0; i + 1 < d[0]; ++i) {
        const auto& a = uvw(i, j, k);
        if (a[3] < 0.5f) continue;
        for (const auto& b : {uvw(i + 1, j, k), uvw(i, j + 1, k), uvw(i, j, k + 1)})
          if (b[3] > 0.5f && (std::abs(a[0] - b[0]) > 0.5f || std::abs(a[1] - b[1]) > 0.5f)) {
            s[0] += double(i) - 0.5 * double(d[0] - 1);
            s[1] += double(j) - 0.5 * double(d[1] - 1);
            s[2] += double(k) - 0.5 * double(d[2] - 1);
          }
      }
  if (s[0] == 0 && s[1] == 0) return {30, 20};
  const double deg = 180 / std::numbers::pi;
  return {float(std::atan2(s[1], s[0]) * deg),
          float(std::atan2(s[2], std::hypot(s[0], s[1])) * deg)};
}

Object parametrize_phantom(PhantomKind kind, int size, const std::vector<std::string>& layer_isos) {
  Object o;
  o.name = std::string(to_string(kind));
  Phantom ph = make_phantom(kind, {.size = size});
  const Volume v{ph.volume};
  OuterArgs outer;
  outer.spec = "iso:500";
  outer.clean.largest = true;
  outer.clean.fill_cavities = true;
  const OuterMask om = make_outer_mask(v, o.name, outer, {});
  std::vector<LayerOfInterest> layers;
  for (const auto& l : layer_isos) layers.push_back(make_layer_of_interest(v, o.name, l, 0));
  const PipelineResult r = parametrize_volume(om.mask, layers, {}, {});
  o.volume = std::move(ph.volume);
  o.uvw = render::to_uvw(r.param);
  o.report = pipeline_report(r);
  return o;
}

Object parametrize_scan(const DemoArgs& a, const Globals& g) {
  ProgressBar bar(!g.quiet && ProgressBar::stderr_is_terminal());
  Object o;
  o.name = fs::path(a.scan).filename().string();
  const Volume v = read_volume(a.scan);
  OuterMask om = make_outer_mask(
      v, a.scan, a.outer, bar.callback(),
      {.text = a.downsample, .max_bytes = 0, .use_fft = true, .quiet = g.quiet, .bar = &bar});
  std::vector<LayerOfInterest> layers;
  for (const auto& t : a.layers)
    layers.push_back(make_layer_of_interest(v, a.scan, t, a.layer_close));
  // Rendered at the scan's resolution; with --downsample parametrized on the coarser grid over
  // the same box, which the renderer looks up at the same texture coordinates.
  o.volume = mask_volume(om.mask, layers);
  downsample_inputs(om, layers, a.outer, a.scan, bar.callback());
  PipelineOptions opt;
  apply_skeleton_open(a.skeleton_open, opt);
  const PipelineResult r =
      parametrize_with_hint(om.mask, layers, opt, bar.callback(), om.downsample);
  bar.finish();
  for (const auto& w : r.notes) std::cerr << "note: " << w << "\n";
  for (const auto& w : r.warnings) std::cerr << "warning: " << w << "\n";
  o.uvw = render::to_uvw(r.param);
  render::orient_for_display(o.volume, &o.uvw);  // the patient upright, as strata render shows it
  o.report = pipeline_report(r);
  return o;
}

TextureLayer layer(float lo, float hi, Tex tex, unsigned effects, float su, float sv) {
  TextureLayer L;
  L.value_lo = lo;
  L.value_hi = hi;
  L.texture = tex;
  L.effects = effects;
  L.scale_u = su;
  L.scale_v = sv;
  return L;
}

constexpr unsigned color_bit = effect_bit(Effect::color);

class Gallery {
 public:
  Gallery(fs::path dir, int image) : dir_(std::move(dir)), image_(image) {
    std::vector<render::Image> tex;
    for (const char* name : {"checker", "brick", "grass", "wood", "marble", "leaf"})
      tex.push_back(*render::procedural_texture(name, 256));
    tex.push_back(holes_texture(256));
    tex.push_back(tinted("marble", 256, {0.96f, 0.78f, 0.66f}));
    tex.push_back(tinted("leaf", 256, {0.85f, 0.32f, 0.28f}));
    // cut_skin: the skin of the cutaways of Figs. 10 and 14 (its paint spread over 4 w layers).
    tex.push_back(*render::procedural_texture("marble", 256));
    r_.set_textures(tex, 256);
    r_.set_tam(render::hatching_tam(256));
  }

  void use(const Object& o) {
    r_.set_volume(o.volume);
    r_.set_uvw(o.uvw);
  }

  RenderSettings settings() const {
    RenderSettings s;
    s.width = s.height = image_;
    s.background = {1, 1, 1, 1};
    return s;
  }

  void add(const std::string& file, const RenderSettings& s, std::string title,
           std::string caption) {
    const render::Frame f = r_.render(s, /*picking=*/false);
    render::write_png(dir_ / file, f.color);
    panels_.push_back({file, std::move(title), std::move(caption)});
    std::cout << "  " << (dir_ / file).string() << "\n";
  }

  const std::vector<Panel>& panels() const { return panels_; }
  render::Renderer& renderer() { return r_; }

 private:
  fs::path dir_;
  int image_;
  render::Renderer r_;
  std::vector<Panel> panels_;
};

/// Opaque surface at `iso` (the outer object of a phantom or of a mask volume).
render::TransferFunction opaque(float iso) {
  return {{{iso - 100, {0.9f, 0.85f, 0.8f, 0}}, {iso + 100, {0.9f, 0.85f, 0.8f, 1}}}};
}

/// The outer layer as a faint haze, the second one (from 1500) opaque: the cylinder of Fig. 2.
render::TransferFunction haze_and_core() {
  return {{{400, {0.8f, 0.8f, 0.9f, 0}},
           {600, {0.8f, 0.8f, 0.9f, 0.04f}},
           {1400, {0.8f, 0.8f, 0.9f, 0.04f}},
           {1500, {0.9f, 0.7f, 0.5f, 0}},
           {1700, {0.9f, 0.7f, 0.5f, 1}}}};
}

void fig12(Gallery& g, const Object& o, const std::string& what, float elevation) {
  g.use(o);
  RenderSettings s = g.settings();
  s.camera.elevation_deg = elevation;
  s.tf = opaque(500);
  s.debug = render::DebugView::uvw;
  s.layers.push_back(layer(400, 1e9f, checker, color_bit, 1, 1));
  g.add(o.name + "-uvw.png", s, "Fig. 12: <u,v,w> of the " + what,
        "The parametrization computed by `strata parametrize`'s pipeline (steps 1-5) shown as "
        "rgb = <u,v,w> at the first hit on the outer surface (the debug view of the paper's Fig. "
        "12). The colour jumps only across the seam.");
}

void fig7(Gallery& g, const Object& o) {
  g.use(o);
  RenderSettings s = g.settings();
  s.tf = opaque(500);
  std::tie(s.camera.azimuth_deg, s.camera.elevation_deg) = seam_direction(o.uvw);
  s.camera.distance = 1.9f;
  s.layers.push_back(layer(400, 1e9f, checker, color_bit, 4, 4));
  g.add(o.name + "-seam-aware.png", s, "Fig. 7b: seam-aware uvw filtering",
        "A checker texture across the seam of the " + o.name +
            " (the camera looks at the seam the pipeline cut): the seam-aware filter takes the "
            "corners on the other side of the cut one period away (u = 1 against u = 0), so the "
            "checker runs on across the seam as if there were none.");
  s.filter = render::UvwFilter::trilinear;
  g.add(o.name + "-trilinear.png", s, "Fig. 7a: plain trilinear uvw filtering",
        "The same view with plain trilinear interpolation of <u,v,w>: at the seam u jumps from 1 "
        "to 0, and interpolating across the jump squeezes the whole texture into one voxel (the "
        "smear of the paper's Fig. 7a).");
}

void fig2(Gallery& g, const Object& o) {
  g.use(o);
  struct Effect2 {
    const char* file;
    const char* title;
    const char* caption;
    TextureLayer inner;
    render::DisplacementMode mode = render::DisplacementMode::per_sample;
  };
  TextureLayer bump = layer(1500, 1e9f, brick, color_bit | effect_bit(Effect::bump), 3, 2);
  bump.bump_strength = 1.5f;
  TextureLayer disp = layer(1500, 1e9f, leaf, color_bit | effect_bit(Effect::displacement), 3, 2);
  disp.displacement = 2;
  TextureLayer tam = layer(1500, 1e9f, grass, effect_bit(Effect::tam), 6, 3);
  TextureLayer alpha = layer(400, 1499, holes, color_bit | effect_bit(Effect::alpha), 1, 0.5f);
  TextureLayer solid = layer(1500, 1e9f, brick, color_bit, 3, 2);
  solid.solid = render::SolidKind::wood;
  const std::vector<Effect2> effects = {
      {"cylinder-color.png", "Fig. 2b: color texture",
       "The inner cylinder (a layer of interest at iso:1500) with a leaf texture as its diffuse "
       "colour; the outer cylinder is a faint haze.",
       layer(1500, 1e9f, leaf, color_bit, 3, 2)},
      {"cylinder-bump.png", "Fig. 2c: bump mapping",
       "A brick texture's luminance as a height field: the normal is tilted by grad h = h_u grad u "
       "+ h_v grad v, so the mortar reads as grooves without changing the geometry.",
       bump},
      {"cylinder-displacement.png", "Fig. 2d: displacement mapping",
       "The leaf texture's height displaces the volume along grad w (modulated by w): the "
       "silhouette itself changes.",
       disp},
      {"cylinder-displacement-baked.png", "Fig. 2d, baked: displacement computed once",
       "The same displacement with \"displacement_mode\": \"baked\": the displaced volume is "
       "computed once per setting (one displace() per voxel) and frames ray-cast it at the colour "
       "effect's cost. The relief is filtered to a voxel and lit by its own gradient: detail "
       "finer than a voxel softens, and the steps are shaded.",
       disp, render::DisplacementMode::baked},
      {"cylinder-tam.png", "Fig. 2e: tonal art map hatching",
       "Six hatching tones chosen by the Phong intensity (Praun et al.), mapped through <u,v>.",
       tam},
      {"cylinder-alpha.png", "Fig. 2f: alpha mapping",
       "The outer cylinder, opaque here, with a texture whose alpha has holes: alpha scales the "
       "opacity, so the outer layer is cut away in a checker pattern and the inner cylinder shows "
       "through (the cutaways of Fig. 10).",
       alpha},
      {"cylinder-solid.png", "Fig. 2g: 3D solid texture",
       "A procedural 3D wood texture fills the inner region; it would blend into the 2D brick "
       "texture for w from 0.6 to 0.9, but the inner cylinder's surface lies at w = 0.575, so the "
       "solid texture shows on it.",
       solid},
  };
  for (const auto& e : effects) {
    RenderSettings s = g.settings();
    s.tf = haze_and_core();
    if (e.inner.effects & effect_bit(Effect::alpha))
      s.tf.points[1].rgba[3] = s.tf.points[2].rgba[3] = 1;  // an opaque outer layer to cut away
    s.camera.azimuth_deg = 20;
    s.camera.elevation_deg = 30;
    s.layers.push_back(e.inner);
    s.displacement_mode = e.mode;
    g.add(e.file, s, e.title, e.caption);
  }
}

void fig1(Gallery& g, const Object& o) {
  g.use(o);
  RenderSettings s = g.settings();
  // The outer shell opaque but cut away by alpha mapping, the middle one a light veil, the core
  // opaque: every layer visible at once, each with its own texture.
  s.tf = {{{400, {0.9f, 0.9f, 0.9f, 0}},
           {600, {0.9f, 0.9f, 0.9f, 1}},
           {1400, {0.9f, 0.9f, 0.9f, 1}},
           {1500, {0.9f, 0.9f, 0.9f, 0}},
           {1600, {0.9f, 0.9f, 0.9f, 0.25f}},
           {2400, {0.9f, 0.9f, 0.9f, 0.25f}},
           {2500, {0.9f, 0.9f, 0.9f, 0}},
           {2600, {0.9f, 0.9f, 0.9f, 1}}}};
  s.layers.push_back(layer(400, 1499, holes, color_bit | effect_bit(Effect::alpha), 1, 0.5f));
  s.layers.push_back(layer(1500, 2499, grass, color_bit, 4, 2));
  s.layers.push_back(layer(2500, 1e9f, brick, color_bit | effect_bit(Effect::bump), 4, 2));
  g.add("onion-layers.png", s, "Fig. 1: a texture per layer",
        "The onion's three nested shells, parametrized with two layers of interest (iso:1500, "
        "iso:2500) so that their <u,v> are synchronized: the outer shell cut away by alpha "
        "mapping, grass on the veil of the middle shell, bump-mapped brick on the core.");
}

/// Figs. 10 and 14: paint in <u,v> on the onion.  A cutaway stroke removes the outer shell (its
/// opening narrowing with depth over 4 w layers), a second keeps a translucent skin, a colour
/// brush marks the middle shell through the opening (the shells' <u,v> are synchronized), and a
/// label names the outer shell.  The second panel turns the camera: everything stays on its
/// surface point.
void fig10_14(Gallery& g, const Object& o) {
  g.use(o);
  RenderSettings s = g.settings();
  s.tf = {{{400, {0.95f, 0.8f, 0.7f, 0}},
           {600, {0.95f, 0.8f, 0.7f, 1}},
           {1400, {0.95f, 0.8f, 0.7f, 1}},
           {1500, {0.9f, 0.9f, 0.9f, 0}},
           {1800, {0.9f, 0.9f, 0.9f, 0}},
           {2000, {0.9f, 0.9f, 0.9f, 1}}}};
  TextureLayer skin = layer(400, 1499, Tex::cut_skin, color_bit, 3, 1.5f);
  skin.w_layers = 4;
  s.layers.push_back(skin);
  s.layers.push_back(layer(1500, 1e9f, grass, color_bit | effect_bit(Effect::bump), 4, 2));
  // Towards the middle of the pipeline's <u,v> disc, away from the seam, where the map is
  // closest to isotropic: text needs texels along both screen directions.
  s.camera.azimuth_deg = 210;
  const auto px = [&](float f) { return f * float(s.width); };
  std::vector<render::PaintOp> ops(4);
  ops[0].kind = render::PaintKind::cutaway;
  ops[0].layer = 0;
  ops[0].polyline = {{px(0.36f), px(0.52f)}, {px(0.55f), px(0.45f)}};
  ops[0].radius = px(0.09f);
  ops[1] = ops[0];
  ops[1].polyline = {{px(0.62f), px(0.62f)}, {px(0.68f), px(0.70f)}};
  ops[1].radius = px(0.05f);
  ops[1].alpha = 0.3f;  // a translucent skin
  ops[2].kind = render::PaintKind::brush;
  ops[2].layer = 1;
  ops[2].polyline = {{px(0.40f), px(0.56f)}, {px(0.47f), px(0.55f)}};
  ops[2].radius = px(0.02f);
  ops[2].color = {0.9f, 0.1f, 0.1f, 1};
  ops[3].kind = render::PaintKind::label;
  ops[3].layer = 0;
  // Below the opening, away from the pole of the pipeline's map at the upper right, where the
  // texels fan out and the text came out smeared (at 0.45, 0.30 before session 16).
  ops[3].at = {px(0.50f), px(0.74f)};
  ops[3].text = "outer shell";
  ops[3].text_size = px(0.08f);
  ops[3].color = {0.05f, 0.05f, 0.3f, 1};
  render::PaintSet paint;
  render::apply_paint(paint, g.renderer(), s, ops);
  g.renderer().set_paint(render::paint_array(paint, s.layers), paint.size);
  g.add("onion-cutaway-labels.png", s, "Figs. 10, 14: cutaways and labels",
        "Painted in <u,v> (strata render's \"paint\" operations, strata view's tools): a cutaway "
        "stroke through the outer shell, its edge bevelled over 4 w layers, shows the middle "
        "shell; a smaller one leaves a translucent skin; a colour brush marks the middle shell "
        "through the opening; a label rasterized with FreeType names the outer shell.");
  s.camera.azimuth_deg += 35;
  s.camera.elevation_deg += 15;
  g.add("onion-cutaway-turned.png", s, "Figs. 10, 14: the camera turned",
        "The same paint from another direction: cutaways, brush and labels stay on their "
        "surface points, since they live in the layers' <u,v>, not on the screen.");
}

void scan_panels(Gallery& g, const Object& o, bool has_layer) {
  g.use(o);
  RenderSettings s = g.settings();
  s.tf = opaque(500);
  s.debug = render::DebugView::uvw;
  s.layers.push_back(layer(400, 1e9f, checker, color_bit, 1, 1));
  g.add("scan-uvw.png", s, "Fig. 12: <u,v,w> of " + o.name,
        "The scan's outer object parametrized by the pipeline, shown as rgb = <u,v,w>.");
  s = g.settings();
  s.tf = opaque(500);
  s.layers.push_back(layer(400, 1e9f, checker, color_bit | effect_bit(Effect::bump), 8, 8));
  g.add("scan-checker.png", s, "Fig. 4: a checker texture on " + o.name,
        "A checker texture mapped through <u,v> on the scan's outer surface, bump mapped.");
  if (!has_layer) return;
  s = g.settings();
  s.tf = haze_and_core();
  s.layers.push_back(layer(400, 1499, grass, effect_bit(Effect::tam), 6, 3));
  s.layers.push_back(layer(1500, 1e9f, brick, color_bit | effect_bit(Effect::bump), 6, 4));
  g.add("scan-layers.png", s, "Fig. 1: a texture per layer of " + o.name,
        "The outer object as a haze, the layer of interest opaque with bump-mapped brick: the "
        "layer's <u,v> comes from the same parametrization, synchronized with the outer one.");
}

/// Fig. 9 lighting: volumetric illumination from the upper front left of the object, fixed to it.
RenderSettings volumetric(RenderSettings s) {
  s.illumination.mode = render::IlluminationMode::volumetric;
  s.illumination.direction = {0.5f, -0.6f, 0.65f};
  return s;
}

/// Fig. 9 on a phantom (the default gallery, fast): the cylinder's outer layer a denser haze lit
/// from the side through the light volume, the inner cylinder textured.
void fig9_phantom(Gallery& g, const Object& o) {
  g.use(o);
  RenderSettings s = volumetric(g.settings());
  s.tf = haze_and_core();
  s.tf.points[1].rgba[3] = s.tf.points[2].rgba[3] = 0.08f;
  s.camera.azimuth_deg = 20;
  s.camera.elevation_deg = 30;
  s.illumination.direction = {0.6f, -0.7f, 0.4f};
  s.layers.push_back(layer(1500, 1e9f, skin, color_bit, 3, 2));
  g.add(o.name + "-volumetric.png", s, "Fig. 9c: volumetric illumination",
        "The cylinder phantom's outer layer as a haze and its textured core, lit from the right "
        "through the light volume (directional occlusion with a 50 degree cone, Schott et al., "
        "and forward scattering, Kniss et al.): the haze darkens with the depth the light "
        "travels through it, and the core is lit through the haze, which Phong shading cannot "
        "show.");
}

/// The settings' view-space light in model space, for a volumetric panel lit like a Phong one.
render::Vec3f model_light(const RenderSettings& s) {
  const render::CameraBasis b = render::camera_basis(s.camera);
  const render::Vec3f& L = s.light.direction;
  render::Vec3f w{};
  for (std::size_t a = 0; a < 3; ++a)
    w[a] = L[0] * b.right[a] + L[1] * b.up[a] - L[2] * b.forward[a];
  return w;
}

/// Fig. 9 a-d on the scan: the outer object (on the cranium: skin and soft tissue) translucent,
/// the layer of interest (the skull) opaque; Phong without and with textures, then volumetric
/// illumination with one texture for skin and soft tissue and with a texture each (skin: w above
/// 0.95). The mean thickness in voxels of what lies between the outer surface and the layer of
/// interest in a mask volume (mask_volume: 1000 the outer object, 2000 the layer): the voxels
/// between over the outer surface's voxels.  The cranium's soft tissue is about 5 voxels thick, the
/// brain-skull masks' skull about 10.
double tissue_thickness(const Grid<float>& v) {
  const Index3& d = v.geom.dims;
  std::size_t between = 0, surface = 0;
  for (std::int64_t k = 1; k + 1 < d[2]; ++k)
    for (std::int64_t j = 1; j + 1 < d[1]; ++j)
      for (std::int64_t i = 1; i + 1 < d[0]; ++i) {
        const float x = v(i, j, k);
        if (x < 500) continue;
        between += x < 1500 ? 1 : 0;
        surface += v(i - 1, j, k) < 500 || v(i + 1, j, k) < 500 || v(i, j - 1, k) < 500 ||
                           v(i, j + 1, k) < 500 || v(i, j, k - 1) < 500 || v(i, j, k + 1) < 500
                       ? 1
                       : 0;
      }
  return surface ? double(between) / double(surface) : 1.0;
}

void fig9_scan(Gallery& g, const Object& o, bool has_layer) {
  g.use(o);
  RenderSettings s = g.settings();
  // What lies over the layer lets half the light through, however thick it is (the opacity per
  // voxel from the mean thickness; 0.13 on the cranium, as the panels were tuned), so that the
  // layer shows through a thick skull too.
  // Without a layer nothing lies beneath: the outer object as the panels were tuned.
  const auto a =
      has_layer ? float(std::clamp(1 - std::pow(0.5, 1 / tissue_thickness(o.volume)), 0.03, 0.3))
                : 0.12f;
  s.tf = {{{400, {0.95f, 0.8f, 0.7f, 0}},
           {600, {0.95f, 0.8f, 0.7f, has_layer ? 0.3f : 0.6f}},
           {1000, {0.85f, 0.45f, 0.4f, a}},
           {1500, {0.85f, 0.45f, 0.4f, a}},
           {1800, {0.95f, 0.92f, 0.85f, 1}}}};
  if (!has_layer) s.tf.points.resize(3);
  // The face: towards the patient's front left where the file says where the patient is, else
  // the cranium's stored axes' (its face is at azimuth 110).
  s.camera.azimuth_deg = o.volume.geom.anatomical ? -60 : 110;
  s.camera.elevation_deg = 10;
  s.light.direction = {-0.4f, 0.5f, 1};
  g.add("scan-fig9a.png", s, "Fig. 9a: Phong shading without textures of " + o.name,
        "The outer object translucent (on the cranium CT: skin and soft tissue), the layer of "
        "interest opaque (the skull), Phong shading.");
  TextureLayer one = layer(400, 1499, skin, color_bit, 6, 6);
  s.layers = {one};
  g.add("scan-fig9b.png", s, "Fig. 9b: Phong shading with textures of " + o.name,
        "The same with a skin texture mapped through <u,v> on the outer object.");
  RenderSettings v = volumetric(s);
  v.illumination.direction = model_light(s);  // the same light as panels a and b
  g.add("scan-fig9c.png", v, "Fig. 9c: volumetric illumination, one texture, of " + o.name,
        "Volumetric illumination from the light volume (directional occlusion and forward "
        "scattering), the same texture on the outer object.");
  TextureLayer skin_layer = one, tissue = layer(400, 1499, flesh, color_bit, 6, 6);
  skin_layer.w_lo = 0.95f;
  tissue.w_hi = 0.95f;
  v.layers = {skin_layer, tissue};
  g.add("scan-fig9d.png", v, "Fig. 9d: volumetric illumination, a texture each, of " + o.name,
        "The skin texture on the outermost shell (w above 0.95; w is 1 on the boundary), a red "
        "texture on what lies below it (soft tissue): the forward-scattered light passes the "
        "skin tinted by the tissue under it.");
}

std::string fmt(double x, int digits = 3) {
  std::ostringstream os;
  os << std::setprecision(digits) << x;
  return os.str();
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

/// One row per object of the report: the quality figures of NAME.uvw.json.
struct ReportRow {
  std::string object, layers;
  double flipped = 0, residual = 0, seconds = 0;
};

ReportRow report_row(const Object& o) {
  ReportRow r;
  r.object = o.name;
  const auto& q = o.report["quality"];
  r.flipped = q["flipped_fraction"].get<double>();
  r.residual = q["relative_residual"].get<double>();
  r.seconds = o.report["seconds"]["total"].get<double>();
  for (const auto& l : o.report["layers"]) {
    if (!r.layers.empty()) r.layers += ", ";
    r.layers += l["name"].get<std::string>() + " w = " + fmt(l["w"].get<double>());
  }
  return r;
}

void write_index(const fs::path& dir, const std::vector<Panel>& panels,
                 const std::vector<ReportRow>& rows, double seconds) {
  std::ostringstream md, html;
  md << "# Strata demo gallery\n\n"
     << "The figures of *Unified Boundary-Aware Texturing for Interactive Volume Rendering*, "
        "reproduced by `strata demo` on phantoms parametrized by the real pipeline (steps 1-5) and "
        "rendered headless. "
     << panels.size() << " images in " << fmt(seconds, 3) << " s.\n\n"
     << "## Parametrization report\n\n"
     << "| object | layers (w) | flipped fraction | relative residual | seconds |\n"
     << "|---|---|---|---|---|\n";
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Strata demo "
          "gallery</title>\n<style>body{font-family:sans-serif;max-width:70em;margin:auto}"
          "figure{display:inline-block;width:20em;vertical-align:top;margin:0.5em}"
          "img{width:100%}td,th{padding:0 0.6em}</style></head><body>\n"
       << "<h1>Strata demo gallery</h1>\n<p>The figures of <i>Unified Boundary-Aware Texturing "
          "for Interactive Volume Rendering</i>, reproduced by <code>strata demo</code> on "
          "phantoms parametrized by the real pipeline (steps 1-5). "
       << panels.size() << " images in " << fmt(seconds, 3) << " s.</p>\n"
       << "<h2>Parametrization report</h2>\n<table><tr><th>object</th><th>layers (w)</th>"
          "<th>flipped fraction</th><th>relative residual</th><th>seconds</th></tr>\n";
  for (const auto& r : rows) {
    md << "| " << r.object << " | " << r.layers << " | " << fmt(r.flipped) << " | "
       << fmt(r.residual) << " | " << fmt(r.seconds) << " |\n";
    html << "<tr><td>" << html_escape(r.object) << "</td><td>" << html_escape(r.layers)
         << "</td><td>" << fmt(r.flipped) << "</td><td>" << fmt(r.residual) << "</td><td>"
         << fmt(r.seconds) << "</td></tr>\n";
  }
  md << "\n## Images\n\n";
  html << "</table>\n<h2>Images</h2>\n";
  for (const auto& p : panels) {
    // Escaped in Markdown too: a bare <u,v,w> would read as an HTML tag there.
    md << "### " << html_escape(p.title) << "\n\n![" << html_escape(p.title) << "](" << p.file
       << ")\n\n"
       << html_escape(p.caption) << "\n\n";
    html << "<figure><img src=\"" << p.file << "\" alt=\"" << html_escape(p.title)
         << "\"><figcaption><b>" << html_escape(p.title) << "</b>. " << html_escape(p.caption)
         << "</figcaption></figure>\n";
  }
  html << "</body></html>\n";
  write_text_atomically(dir / "index.md", md.str());
  write_text_atomically(dir / "index.html", html.str());
}

int run_demo(const DemoArgs& a, const Globals& globals) {
  const auto t0 = std::chrono::steady_clock::now();
  if (a.scan.empty() && (!a.outer.spec.empty() || !a.layers.empty()))
    throw InputError("--outer", "--outer and --layer describe the --scan FILE; give --scan too");
  if (!a.scan.empty() && a.outer.spec.empty())
    throw InputError("--scan", "--scan FILE needs --outer SPEC");
  if (a.scan.empty() && parse_downsample(a.downsample) != 1)
    throw InputError("--downsample", "parametrizes the --scan FILE coarser; give --scan too");
  std::error_code ec;
  check_writable_folder(a.output);
  // The scan first: a bad file or spec fails before any work, and before any output.
  std::optional<Object> scan;
  if (!a.scan.empty()) scan = parametrize_scan(a, globals);
  fs::create_directories(a.output, ec);
  if (ec) throw InputError(a.output, "cannot create the folder: " + ec.message());

  const int small = std::max(40, a.size * 2 / 3);
  std::cout << "demo: parametrizing the phantoms (hand " << a.size << "^3, others " << small
            << "^3)\n";
  std::vector<Object> objects;
  objects.reserve(4);  // the references below stay valid when the scan joins
  objects.push_back(parametrize_phantom(PhantomKind::hand, a.size, {}));
  objects.push_back(parametrize_phantom(PhantomKind::onion, small, {"iso:1500", "iso:2500"}));
  objects.push_back(parametrize_phantom(PhantomKind::cylinder, small, {"iso:1500"}));
  const Object &hand = objects[0], &onion = objects[1], &cylinder = objects[2];

  std::cout << "demo: rendering\n";
  Gallery g(a.output, a.image);
  fig12(g, hand, "hand phantom (a forked seam tree)", 70);
  fig12(g, onion, "onion phantom", 20);
  fig7(g, cylinder);
  fig2(g, cylinder);
  fig1(g, onion);
  fig9_phantom(g, cylinder);
  fig10_14(g, onion);
  if (scan) {
    objects.push_back(std::move(*scan));
    scan_panels(g, objects.back(), !a.layers.empty());
    fig9_scan(g, objects.back(), !a.layers.empty());
  }
  std::vector<ReportRow> rows;
  for (const auto& o : objects) rows.push_back(report_row(o));
  const double seconds = seconds_since(t0);
  write_index(a.output, g.panels(), rows, seconds);
  std::cout << "demo: " << g.panels().size() << " images and "
            << (fs::path(a.output) / "index.html").string() << " in " << fmt(seconds) << " s\n";
  return 0;
}

}  // namespace

Run add_demo(CLI::App& app, const Globals& g) {
  auto a = std::make_shared<DemoArgs>();
  auto* sub = app.add_subcommand(
      "demo", "Gallery of the paper's figures on parametrized phantoms (and a scan): PNG + index");
  sub->add_option("-o,--output", a->output, "Output folder (index.md, index.html, *.png)");
  sub->add_option("--size", a->size, "Hand phantom size (the others get 2/3 of it, >= 40)")
      ->check(CLI::Range(40, 256));
  sub->add_option("--image", a->image, "Image size in pixels (square)")
      ->check(CLI::Range(16, 2048));
  sub->add_option("--scan", a->scan, "Also parametrize and render this volume (needs --outer)");
  add_outer_options(sub, a->outer, false);
  sub->add_option("--layer", a->layers, "Layer of interest of the scan (as for parametrize)")
      ->check(layer_spec_check());
  sub->add_option("--layer-close", a->layer_close, "Close the scan's layers by this radius")
      ->check(CLI::Range(0, 64));
  add_skeleton_open_option(sub, a->skeleton_open, "the scan's outer mask");
  add_downsample_option(sub, a->downsample,
                        "Parametrize the scan on a grid N times coarser (rendered at full "
                        "resolution); auto: the smallest N whose potential field fits in memory");
  return [a, &g] { return run_demo(*a, g); };
}

}  // namespace strata::cli
