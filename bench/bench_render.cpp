// Renderer benchmark: ms per 512x512 frame of plain DVR and of textured rendering with each
// effect (ratio textured / plain; the design's goal is <= 1.3), on a 128^3 sphere phantom with
// its analytic uvw and, when present, on the cranium CT (with a spherical stand-in uvw: the
// cost of texturing does not depend on where the uvw comes from).  Prints a markdown table for
// docs/benchmarks.md.  Run:  build/release/bench/strata_bench_render [SHARED_DATA_DIR]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "bench_util.h"
#include "strata/render/analytic_uvw.h"
#include "strata/render/gl/context.h"
#include "strata/render/renderer.h"
#include "strata/render/textures.h"

using namespace strata;
using namespace strata::render;
namespace fs = std::filesystem;

namespace {

constexpr int kFrames = 5;

/// Median ms per frame (after one frame that JIT-compiles the shader).
double median_ms(Renderer& r, const RenderSettings& s) {
  r.render(s);
  std::vector<double> t;
  for (int i = 0; i < kFrames; ++i) t.push_back(r.render(s).render_ms);
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

/// Spherical coordinates about the box centre, valid everywhere (a timing stand-in).
UvwVolume spherical_uvw(const Geometry& g) {
  UvwVolume u;
  u.geom = g;
  u.data.resize(g.voxel_count());
  const double cx = double(g.dims[0] - 1) / 2, cy = double(g.dims[1] - 1) / 2,
               cz = double(g.dims[2] - 1) / 2;
  const double R = std::max({cx, cy, cz});
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i) {
        const double x = double(i) - cx, y = double(j) - cy, z = double(k) - cz;
        const double r = std::sqrt(x * x + y * y + z * z);
        double a = std::atan2(y, x) / (2 * std::numbers::pi);
        if (a < 0) a += 1;
        const double v = r > 0 ? std::acos(z / r) / std::numbers::pi : 0.5;
        u.data[g.linear(i, j, k)] = {float(a), float(v), float(std::min(1.0, r / R)), 1.0f};
      }
  return u;
}

struct Variant {
  const char* name;
  unsigned effects;
  SolidKind solid = SolidKind::none;
};

void bench_one(const char* label, const Grid<float>& volume, const UvwVolume& uvw, RenderSettings s,
               float layer_lo) {
  Renderer r;
  r.set_volume(volume);
  r.set_uvw(uvw);
  r.set_textures({*procedural_texture("brick", 256), *procedural_texture("grass", 256)});
  r.set_tam(hatching_tam(256));
  s.width = s.height = 512;
  const double plain = median_ms(r, s);
  std::printf("| %s | plain DVR | %.0f | 1.00 |\n", label, plain);
  const Variant variants[] = {
      {"color", effect_bit(Effect::color)},
      {"color + bump", effect_bit(Effect::color) | effect_bit(Effect::bump)},
      {"color + displacement", effect_bit(Effect::color) | effect_bit(Effect::displacement)},
      {"tonal art map", effect_bit(Effect::tam)},
      {"color + alpha", effect_bit(Effect::color) | effect_bit(Effect::alpha)},
      {"color + 3D brick solid", effect_bit(Effect::color), SolidKind::brick},
  };
  for (const auto& v : variants) {
    RenderSettings t = s;
    TextureLayer L;
    L.value_lo = layer_lo;
    L.value_hi = 1e9f;
    L.effects = v.effects;
    L.solid = v.solid;
    L.scale_u = 4;
    L.scale_v = 2;
    t.layers = {L};
    const double ms = median_ms(r, t);
    std::printf("| %s | %s | %.0f | %.2f |\n", label, v.name, ms, ms / plain);
  }
  RenderSettings nos = s;
  nos.empty_space_skipping = false;
  const double ms = median_ms(r, nos);
  std::printf("| %s | plain DVR, no empty-space skipping | %.0f | %.2f |\n", label, ms, ms / plain);
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  std::printf("renderer: %s; 512x512, sample distance 0.5 voxel, median of %d frames\n\n",
              gl::Context::shared().renderer().c_str(), kFrames);
  std::printf("| volume | variant | ms/frame | ratio to plain |\n|---|---|---|---|\n");
  {
    const PhantomOptions opt{.size = 128};
    RenderSettings s;
    s.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
    bench_one("sphere 128^3", make_phantom(PhantomKind::sphere, opt).volume,
              analytic_uvw(PhantomKind::sphere, opt), s, 400);
  }
  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    const Grid<float> g = bench::read_float_grid(cranium);
    RenderSettings s;
    s.camera.azimuth_deg = -90;
    s.camera.elevation_deg = 10;
    s.tf.points = {{-300, {0.9f, 0.75f, 0.65f, 0}}, {-100, {0.9f, 0.75f, 0.65f, 1}}};
    bench_one("cranium 256x256x108", g, spherical_uvw(g.geom), s, -300);
  } else {
    std::printf("\n(%s not found: cranium rows skipped)\n", cranium.c_str());
  }
  return 0;
}
