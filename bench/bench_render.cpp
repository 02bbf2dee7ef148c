// Renderer benchmark: ms per 512x512 frame of plain DVR and of textured rendering with each
// effect (ratio textured / plain; the design's goal is <= 1.3), on a 128^3 sphere phantom with
// its analytic uvw and, when present, on the cranium CT with its own parametrization (computed
// first by the whole pipeline, about 20 s).  Prints a markdown table for
// docs/benchmarks.md.  Run:  build/release/bench/strata_bench_render [SHARED_DATA_DIR [FILTER]]
// FILTER keeps only the variants whose name contains it or one of its '|'-separated parts, e.g.
// "color + alpha|solid" (plain DVR always runs); with
// $STRATA_BENCH_UVW set, the cranium's parametrization is read from that file when it exists
// and written there otherwise (to time renderer changes without rerunning the pipeline).
// For a GPU machine (the issue's 1024^2 and 512^3): $STRATA_BENCH_FRAME sets the frame's side
// (default 512) and $STRATA_BENCH_VOXELS=N renders an N^3 sphere phantom and the cranium
// resampled to N^3 (intensities trilinear, uvw through the seam-aware filter, bench_resample.h).
// $STRATA_BENCH_FRAMES (default 11) frames per variant, more for a finer A/B of one change.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "bench_resample.h"
#include "bench_util.h"
#include "strata/param/pipeline.h"
#include "strata/render/analytic_uvw.h"
#include "strata/render/gl/context.h"
#include "strata/render/renderer.h"
#include "strata/render/textures.h"
#include "strata/render/uvw.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"

using namespace strata;
using namespace strata::render;
namespace fs = std::filesystem;

namespace {

int g_frames = 11;  // frames per variant ($STRATA_BENCH_FRAMES)

struct Timing {
  double ms;        ///< median ms per frame of the variant
  double plain_ms;  ///< median ms of the plain frames it was paired with
  double ratio;     ///< median over the pairs of the variant's frame / the plain frame next to it
  double ratio_lo, ratio_hi;  ///< the middle half of the pairs' ratios (quartiles)
};

/// The variant `s` against `base`, their frames interleaved (after one frame each that
/// JIT-compiles the shaders): each frame's ratio is to the plain frame right after it, and the
/// median of those is robust to this VM's speed, which drifts by 10-20 % within a minute.
Timing time_against(Renderer& r, const RenderSettings& s, const RenderSettings& base) {
  r.render(s, false);
  r.render(base, false);
  std::vector<double> t, p, q;
  for (int i = 0; i < g_frames; ++i) {
    const double a = r.render(s, false).render_ms, b = r.render(base, false).render_ms;
    t.push_back(a);
    p.push_back(b);
    q.push_back(a / b);
  }
  for (auto* v : {&t, &p, &q}) std::sort(v->begin(), v->end());
  const std::size_t n = q.size();
  return {t[n / 2], p[n / 2], q[n / 2], q[n / 4], q[(3 * n) / 4]};
}

/// The cranium's own parametrization, by the whole pipeline with the README's options (skin as
/// the outer surface, the skull as a layer of interest; about 20 s), so that the textured layers
/// cover what they cover in a real scene.
UvwVolume cranium_uvw(const fs::path& file) {
  const char* cache = std::getenv("STRATA_BENCH_UVW");
  if (cache && fs::exists(cache)) return read_uvw(cache);
  const Volume v = read_volume(file);
  const Mask outer = clean_mask(classify(v, parse_spec("iso:-142")),
                                {.largest = true, .fill_cavities = true, .close_radius = 6});
  LayerOfInterest bone{"iso:226",
                       clean_mask(classify(v, parse_spec("iso:226")),
                                  {.largest = true, .fill_cavities = true, .close_radius = 3}),
                       {}};
  PipelineOptions opt;
  opt.skeleton.open_radius = 6;
  const PipelineResult r = parametrize_volume(outer, {bone}, opt);
  UvwVolume uvw = to_uvw(r.param);
  if (cache) write_uvw(cache, uvw);
  return uvw;
}

struct Variant {
  const char* name;
  unsigned effects;
  SolidKind solid = SolidKind::none;
  DisplacementMode mode = DisplacementMode::per_sample;
};

std::string g_filter;  // variants whose name contains it or one of its '|'-separated parts

bool selected(const std::string& name) {
  for (std::size_t a = 0;;) {
    const std::size_t b = g_filter.find('|', a);
    if (name.find(g_filter.substr(a, b - a)) != std::string::npos) return true;
    if (b == std::string::npos) return false;
    a = b + 1;
  }
}
int g_frame = 512;  // frame side ($STRATA_BENCH_FRAME)
int g_voxels = 0;   // resample to this^3 ($STRATA_BENCH_VOXELS), 0: as read

int env_int(const char* name, int fallback, int lo, int hi) {
  const char* e = std::getenv(name);
  if (!e || !*e) return fallback;
  const int v = std::atoi(e);
  if (v < lo || v > hi) {
    std::fprintf(stderr, "strata_bench_render: %s=%s is not in [%d, %d]\n", name, e, lo, hi);
    std::exit(2);
  }
  return v;
}

void bench_one(const char* label, const Grid<float>& volume, const UvwVolume& uvw, RenderSettings s,
               float layer_lo) {
  Renderer r;
  r.set_volume(volume);
  r.set_uvw(uvw);
  r.set_textures({*procedural_texture("brick", 256), *procedural_texture("grass", 256)});
  r.set_tam(hatching_tam(256));
  s.width = s.height = g_frame;
  const Timing plain = time_against(r, s, s);
  std::printf("| %s | plain DVR | %.0f | %.0f | 1.00 | %.2f-%.2f |\n", label, plain.ms,
              plain.plain_ms, plain.ratio_lo, plain.ratio_hi);
  const Variant variants[] = {
      {"color", effect_bit(Effect::color)},
      {"color + bump", effect_bit(Effect::color) | effect_bit(Effect::bump)},
      {"color + displacement", effect_bit(Effect::color) | effect_bit(Effect::displacement)},
      {"color + displacement, baked", effect_bit(Effect::color) | effect_bit(Effect::displacement),
       SolidKind::none, DisplacementMode::baked},
      {"tonal art map", effect_bit(Effect::tam)},
      {"color + alpha", effect_bit(Effect::color) | effect_bit(Effect::alpha)},
      {"color + 3D brick solid", effect_bit(Effect::color), SolidKind::brick},
      {"color + 3D marble solid", effect_bit(Effect::color), SolidKind::marble},
  };
  for (const auto& v : variants) {
    if (!selected(v.name)) continue;
    RenderSettings t = s;
    TextureLayer L;
    L.value_lo = layer_lo;
    L.value_hi = 1e9f;
    L.effects = v.effects;
    L.solid = v.solid;
    L.scale_u = 4;
    L.scale_v = 2;
    t.layers = {L};
    t.displacement_mode = v.mode;
    if (v.mode == DisplacementMode::baked) {
      // A bake, once per displacement setting: the first also links its shader, so the figure
      // is the second's (another texture scale: the bake reads it).
      t.layers[0].scale_u = 4.001f;
      r.render(t, false);
      t.layers[0].scale_u = 4.002f;
      const double bake = r.render(t, false).bake_ms;
      t.layers[0].scale_u = 4;
      std::printf("| %s | displacement bake (once per setting) | %.0f | | | |\n", label, bake);
    }
    const Timing m = time_against(r, t, s);
    std::printf("| %s | %s | %.0f | %.0f | %.2f | %.2f-%.2f |\n", label, v.name, m.ms, m.plain_ms,
                m.ratio, m.ratio_lo, m.ratio_hi);
  }
  if (!selected("no empty-space skipping")) return;
  RenderSettings nos = s;
  nos.empty_space_skipping = false;
  const Timing m = time_against(r, nos, s);
  std::printf("| %s | plain DVR, no empty-space skipping | %.0f | %.0f | %.2f | %.2f-%.2f |\n",
              label, m.ms, m.plain_ms, m.ratio, m.ratio_lo, m.ratio_hi);
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_render [SHARED_DATA_DIR [FILTER]]
ms per frame of plain DVR and of each texturing effect, and their ratio (frames interleaved
with plain ones), on a sphere phantom and the cranium CT (default: ../shared/data). FILTER
keeps the variants whose name contains it or one of its '|'-separated parts, e.g.
"color + alpha|solid".
Environment: STRATA_BENCH_FRAMES (frames per variant, 11), STRATA_BENCH_FRAME (frame side,
512), STRATA_BENCH_VOXELS (resample to N^3), STRATA_BENCH_UVW (a cache of the cranium's
parametrization). See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  if (argc > 2) g_filter = argv[2];
  g_frame = env_int("STRATA_BENCH_FRAME", 512, 16, 8192);
  g_voxels = env_int("STRATA_BENCH_VOXELS", 0, 0, 1024);
  g_frames = env_int("STRATA_BENCH_FRAMES", 11, 1, 1001);
  std::printf(
      "renderer: %s; %dx%d, sample distance 0.5 voxel, median of %d frames, each variant's "
      "interleaved with plain frames (ratio)\n\n",
      gl::Context::shared().renderer().c_str(), g_frame, g_frame, g_frames);
  // The plain frames' ms beside each variant's: the machine's speed drifts between variants,
  // so a variant's ms divided by the first row's need not be its ratio.
  std::printf(
      "| volume | variant | ms/frame | its plain frames, ms | ratio to plain (median of pairs) | "
      "middle half of the pairs' ratios |\n|---|---|---|---|---|---|\n");
  {
    const PhantomOptions opt{.size = g_voxels > 0 ? g_voxels : 128};
    RenderSettings s;
    s.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
    const std::string label = "sphere " + std::to_string(opt.size) + "^3";
    bench_one(label.c_str(), make_phantom(PhantomKind::sphere, opt).volume,
              analytic_uvw(PhantomKind::sphere, opt), s, 400);
  }
  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    Grid<float> g = bench::read_float_grid(cranium);
    UvwVolume uvw = cranium_uvw(cranium);
    std::string label = "cranium 256x256x108";
    if (g_voxels > 0) {
      const Index3 dims{g_voxels, g_voxels, g_voxels};
      g = bench::resample_volume(g, dims);
      uvw = bench::resample_uvw(uvw, dims);
      label = "cranium resampled to " + std::to_string(g_voxels) + "^3";
    }
    RenderSettings s;
    s.camera.azimuth_deg = -90;
    s.camera.elevation_deg = 10;
    s.tf.points = {{-300, {0.9f, 0.75f, 0.65f, 0}}, {-100, {0.9f, 0.75f, 0.65f, 1}}};
    bench_one(label.c_str(), g, uvw, s, -300);
  } else {
    std::printf("\n(%s not found: cranium rows skipped)\n", cranium.c_str());
  }
  return 0;
}
