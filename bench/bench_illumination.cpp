// Volumetric illumination benchmark ([UBAT] Fig. 9): the light volume's update (classification
// onto its grid, then the plane-by-plane propagation, on 1 thread and on all; the renderer's
// whole update including the upload) and the ms per 512x512 frame with Phong shading and with
// volumetric illumination (camera orbiting, light volume cached), on the cranium CT (a 128^3
// sphere phantom when it is absent).  Prints a markdown table for docs/benchmarks.md.  Run:
//   build/release/bench/strata_bench_illumination [SHARED_DATA_DIR]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>
#include <vector>

#include "bench_util.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/gl/context.h"
#include "strata/render/illumination.h"
#include "strata/render/renderer.h"
#include "strata/volume/phantom.h"

using namespace strata;
using namespace strata::render;
namespace fs = std::filesystem;

namespace {

constexpr int kRuns = 5;

double median(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

double median_ms(const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < kRuns; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return median(t);
}

void bench_one(const char* label, const Grid<float>& g, RenderSettings s) {
  // The CPU side on its own: the renderer's 16-bit texels, as set_volume makes them.
  const auto [mn, mx] = std::minmax_element(g.data.begin(), g.data.end());
  const float span = *mx > *mn ? *mx - *mn : 1.0f;
  std::vector<std::uint16_t> q(g.data.size());
  for (std::size_t i = 0; i < q.size(); ++i)
    q[i] = std::uint16_t(std::lround((g.data[i] - *mn) / span * 65535.0f));
  const QuantizedVolume qv{q, g.dims(), model_extent(g.geom), *mn, span};
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  for (float res : {0.5f, 1.0f}) {
    Illumination il = s.illumination;
    il.resolution = res;
    Extinction e;
    const double classify = median_ms([&] { e = classify_for_light(qv, s.tf, res); });
    const double one = median_ms([&] { propagate_light(e, il, 1); });
    const double all = median_ms([&] { propagate_light(e, il, hw); });
    std::printf("| %s | light volume %lldx%lldx%lld (%.2gx): classify | %.1f | |\n", label,
                static_cast<long long>(e.dims[0]), static_cast<long long>(e.dims[1]),
                static_cast<long long>(e.dims[2]), double(res), classify);
    std::printf("| %s | light volume (%.2gx): propagate, 1 thread / %d threads | %.1f / %.1f | |\n",
                label, double(res), hw, one, all);
  }
  Renderer r;
  r.set_volume(g);
  s.width = s.height = 512;
  s.illumination.mode = IlluminationMode::volumetric;
  r.render(s);  // JIT-compiles the program
  // The renderer's whole update (classification, propagation, upload): alternate the light
  // between two directions so that every frame recomputes.
  std::vector<double> update;
  for (int i = 0; i < kRuns; ++i) {
    RenderSettings t = s;
    t.illumination.direction[0] += i % 2 == 0 ? 0.2f : -0.2f;
    update.push_back(r.render(t).light_ms);
  }
  std::printf("| %s | renderer light volume update (0.5x, incl. upload) | %.1f | |\n", label,
              median(update));
  // Phong and volumetric frames interleaved along a camera orbit (the light volume stays
  // cached), so that a change of the machine's load hits both alike.
  RenderSettings ph = s, vo = s;
  ph.illumination.mode = IlluminationMode::phong;
  r.render(ph);
  r.render(vo);
  std::vector<double> phong_ms, vol_ms;
  const int before = r.light_volume_updates();
  for (int i = 0; i < kRuns; ++i) {
    ph.camera.azimuth_deg = vo.camera.azimuth_deg = s.camera.azimuth_deg + 5.0f * float(i);
    phong_ms.push_back(r.render(ph).render_ms);
    vol_ms.push_back(r.render(vo).render_ms);
  }
  if (r.light_volume_updates() != before) std::printf("(the camera orbit recomputed!)\n");
  const double phong = median(phong_ms), vol = median(vol_ms);
  std::printf("| %s | frame, Phong | %.0f | 1.00 |\n", label, phong);
  std::printf("| %s | frame, volumetric illumination (light volume cached) | %.0f | %.2f |\n",
              label, vol, vol / phong);
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  std::printf(
      "renderer: %s; %u hardware threads; 512x512, sample distance 0.5 voxel, median of %d\n\n",
      gl::Context::shared().renderer().c_str(), std::thread::hardware_concurrency(), kRuns);
  std::printf("| volume | what | ms | ratio to Phong |\n|---|---|---|---|\n");
  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    const Grid<float> g = bench::read_float_grid(cranium);
    RenderSettings s;
    s.camera.azimuth_deg = -90;
    s.camera.elevation_deg = 10;
    // Fig. 9's classification: skin translucent, soft tissue fainter, bone opaque.
    s.tf.points = {{-400, {0.95f, 0.8f, 0.7f, 0}},
                   {-100, {0.95f, 0.8f, 0.7f, 0.5f}},
                   {100, {0.85f, 0.45f, 0.4f, 0.15f}},
                   {300, {0.85f, 0.45f, 0.4f, 0.15f}},
                   {500, {0.95f, 0.92f, 0.85f, 1}}};
    bench_one("cranium 256x256x108", g, s);
  } else {
    std::printf("(%s not found: a 128^3 sphere phantom instead)\n", cranium.c_str());
    RenderSettings s;
    s.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
    bench_one("sphere 128^3", make_phantom(PhantomKind::sphere, {.size = 128}).volume, s);
  }
  return 0;
}
