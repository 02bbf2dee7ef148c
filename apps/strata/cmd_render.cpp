// strata render SCENE.json -o out.png: the textured volume ray caster ([UBAT] §4), headless
// through EGL (Mesa llvmpipe without a GPU).  --phantom KIND renders a built-in scene instead.
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <regex>
#include <tuple>
#include <utility>

#include "commands.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/render/textures.h"
#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/util/progress.h"

namespace strata::cli {

namespace {

struct RenderArgs {
  std::string scene, output, size, phantom, save_uvw, save_scene;
  int phantom_size = 64;
  int turntable = 0;
};

/// out.png -> out-003.png for frame 3 of a turntable.
std::filesystem::path frame_path(const std::filesystem::path& out, int i) {
  char num[16];
  std::snprintf(num, sizeof num, "-%03d", i);
  std::filesystem::path p = out;
  p.replace_filename(out.stem().string() + num + out.extension().string());
  return p;
}

int run_render(const RenderArgs& a, const Globals& g) {
  if (a.scene.empty() == a.phantom.empty())
    throw InputError("render", "give either SCENE.json or --phantom KIND");
  // Only PNG is written: a picture named .jpg holding PNG bytes would mislead whatever opens it.
  std::string ext = std::filesystem::path(a.output).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".png")
    throw InputError(a.output, "strata render writes PNG images: name the output NAME.png");
  check_writable(a.output);
  if (!a.save_scene.empty()) check_writable(a.save_scene);
  if (!a.save_uvw.empty()) check_writable(a.save_uvw);
  render::Scene scene;
  if (!a.phantom.empty()) {
    const auto kind = parse_phantom_kind(a.phantom);
    if (!kind) throw InputError("--phantom", "unknown kind \"" + a.phantom + "\"");
    scene = render::phantom_scene(*kind, a.phantom_size);
  } else {
    scene = render::load_scene(a.scene);
  }
  std::optional<std::array<int, 2>> size;  // --size, checked before any work
  if (!a.size.empty()) {
    std::smatch m;
    if (!std::regex_match(a.size, m, std::regex(R"((\d{1,4})x(\d{1,4}))")))
      throw InputError("--size", "expected WxH, e.g. 512x512, got \"" + a.size + "\"");
    size = {std::stoi(m[1]), std::stoi(m[2])};
    if (size->at(0) < 1 || size->at(1) < 1)
      throw InputError("--size", "width and height must be positive");
  }
  render::SceneData data = render::load_scene_data(scene);
  for (const std::string& w : data.warnings)
    std::cerr << "warning: " << (a.phantom.empty() ? a.scene : "--phantom") << ": " << w << "\n";
  if (!a.save_uvw.empty()) {
    if (!data.uvw) throw InputError("--save-uvw", "the scene has no uvw volume");
    render::write_uvw(a.save_uvw, *data.uvw);
  }
  render::orient_for_display(data, scene);
  // Framed for the scene's own size, whatever --size says, and the paint operations are
  // screen positions of the scene's own camera and size.
  render::frame_camera(scene, data.volume);
  const render::RenderSettings paint_settings = scene.settings;
  if (size)
    std::tie(scene.settings.width, scene.settings.height) = std::pair(size->at(0), size->at(1));
  render::Renderer r;
  r.set_volume(data.volume);
  if (data.uvw) r.set_uvw(*data.uvw);
  if (!data.textures.empty()) r.set_textures(data.textures, scene.texture_size);
  for (const auto& L : scene.settings.layers)
    if (L.effects & render::effect_bit(render::Effect::tam)) {
      r.set_tam(render::hatching_tam(256));
      break;
    }
  render::PaintSet paint = data.paint;
  const std::string scene_name =
      a.phantom.empty() ? a.scene : "--phantom";  // what paint errors name
  try {
    for (const std::string& w : render::apply_paint(paint, r, paint_settings, scene.paint))
      std::cerr << "warning: " << scene_name << ": " << w << "\n";
  } catch (const InputError& e) {
    throw InputError(scene_name, e.subject() + ": " + e.reason());
  }
  const std::vector<render::Image> overlays = render::paint_array(paint, scene.settings.layers);
  if (!overlays.empty()) r.set_paint(overlays, paint.size);
  if (!a.save_scene.empty()) render::save_scene(a.save_scene, scene, scene.settings, paint);
  const int frames = std::max(1, a.turntable);
  ProgressBar bar(!g.quiet && ProgressBar::stderr_is_terminal());
  double total_ms = 0, bake_ms = 0, light_ms = 0;
  int bakes = 0;  // the camera is not baked: a turntable bakes once
  for (int i = 0; i < frames; ++i) {
    render::RenderSettings s = scene.settings;
    s.camera.azimuth_deg += 360.0f * float(i) / float(frames);
    bar.update("render", double(i) / frames);
    // A huge frame is drawn in bands, each one moving the bar.
    const render::Frame f = r.render(s, /*picking=*/false, [&](std::string_view, double done) {
      bar.update("render", (double(i) + done) / frames);
    });
    total_ms += f.render_ms;
    bake_ms += f.bake_ms;
    light_ms += f.light_ms;
    bakes += f.bake_ms > 0 ? 1 : 0;
    render::write_png(a.turntable > 0 ? frame_path(a.output, i) : std::filesystem::path(a.output),
                      f.color);
  }
  bar.finish();
  if (a.turntable > 0)
    std::cout << frame_path(a.output, 0).string() << " .. "
              << frame_path(a.output, frames - 1).filename().string() << ": ";
  else
    std::cout << a.output << ": ";
  std::cout << frames << " frame" << (frames > 1 ? "s" : "") << " of " << scene.settings.width
            << "x" << scene.settings.height << ", " << std::lround(total_ms / frames)
            << " ms/frame";
  if (bakes > 0)
    std::cout << " (displacement bake: " << std::lround(bake_ms) << " ms"
              << (bakes > 1 ? ", " + std::to_string(bakes) + " bakes" : std::string()) << ")";
  if (light_ms > 0) std::cout << " (light volume: " << std::lround(light_ms) << " ms)";
  std::cout << "\n";
  return 0;
}

}  // namespace

Run add_render(CLI::App& app, const Globals& g) {
  auto a = std::make_shared<RenderArgs>();
  auto* sub = app.add_subcommand(
      "render", "Textured volume rendering of a scene (JSON) to PNG, headless (EGL)");
  sub->add_option("SCENE", a->scene,
                  "Scene file (.json, see docs/render.md): volume, uvw, camera, transfer function, "
                  "texture layers and effects (color, bump, displacement, tam = pen hatching, "
                  "alpha), illumination, and \"paint\": cutaways, brush strokes and text labels");
  sub->add_option("-o,--output", a->output, "Output PNG")->required();
  sub->add_option("--size", a->size, "Image size WxH (overrides the scene's)");
  sub->add_option("--turntable", a->turntable,
                  "Render N frames around the object, out-000.png ...: frame i at the scene's "
                  "azimuth + 360 i / N degrees (the camera orbits counter-clockwise seen from "
                  "above)")
      ->check(CLI::Range(1, 3600))
      ->default_str("");  // none: one picture (0 is no valid N)
  sub->add_option("--phantom", a->phantom,
                  "Built-in scene: this phantom; sphere, onion and cylinder with their "
                  "analytic uvw and a brick texture, the others untextured");
  sub->add_option("--save-uvw", a->save_uvw,
                  "Also write the scene's uvw volume (e.g. an analytic one) as a NRRD file");
  sub->add_option("--save-scene", a->save_scene,
                  "Also write the scene with its paint baked into images (NAME.paint<L>.png)");
  sub->add_option("--phantom-size", a->phantom_size, "Phantom size for --phantom")
      ->check(CLI::Range(8, 512));
  return [a, &g] { return run_render(*a, g); };
}

}  // namespace strata::cli
