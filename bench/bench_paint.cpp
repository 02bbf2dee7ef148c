// Picking and painting latency (paint.h, Figs. 10 and 14): the one-pixel picking pass against a
// full frame, and the cost of a cutaway stroke, a brush stroke, a label and the overlay upload,
// at 512x512 on the 128^3 onion phantom with its analytic uvw.  Prints a markdown table for
// docs/benchmarks.md.  Run:  build/release/bench/strata_bench_paint
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <vector>

#include "bench_util.h"
#include "strata/render/analytic_uvw.h"
#include "strata/render/gl/context.h"
#include "strata/render/paint.h"
#include "strata/render/renderer.h"
#include "strata/render/textures.h"

using namespace strata;
using namespace strata::render;

namespace {

/// Median wall-clock ms of `f` over n runs (after one warm-up run).
double median_ms(int n, const std::function<void()>& f) {
  f();
  std::vector<double> t;
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_paint
The one-pixel picking pass against a full frame, and a cutaway stroke, a brush stroke, a label
and the overlay upload, at 512x512 on the 128^3 onion phantom.
See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  const int size = 128, px = 512;
  Renderer r;
  const Grid<float> volume = make_phantom(PhantomKind::onion, {.size = size}).volume;
  r.set_volume(volume);
  r.set_uvw(analytic_uvw(PhantomKind::onion, {.size = size}));
  r.set_textures({*procedural_texture("brick", 256), *procedural_texture("grass", 256)}, 256);
  RenderSettings s;
  s.width = s.height = px;
  s.tf.points = {{400, {1, 1, 1, 0}}, {600, {1, 1, 1, 1}}};
  TextureLayer L;
  L.value_lo = 400;
  L.value_hi = 1e9f;
  L.w_layers = 4;
  L.scale_u = 4;
  L.scale_v = 2;
  s.layers = {L};

  Frame frame;
  const double full = median_ms(5, [&] { frame = r.render(s); });
  int k = 0;
  const double pick = median_ms(21, [&] {
    const int x = px / 4 + (k * 37) % (px / 2), y = px / 4 + (k * 53) % (px / 2);
    ++k;
    r.pick(s, x, y);
  });
  PaintSet paint;
  PaintOp cut;
  cut.kind = PaintKind::cutaway;
  cut.polyline = {{200, 260}, {320, 240}};
  cut.radius = 20;
  const double cut_ms = median_ms(5, [&] { apply_paint(paint, s, frame, cut); });
  PaintOp brush = cut;
  brush.kind = PaintKind::brush;
  brush.radius = 8;
  brush.color = {0, 0, 1, 1};
  const double brush_ms = median_ms(5, [&] { apply_paint(paint, s, frame, brush); });
  PaintOp label;
  label.kind = PaintKind::label;
  label.at = {256, 200};
  label.text = "Label";
  label.text_size = 32;
  const double label_ms = median_ms(5, [&] { apply_paint(paint, s, frame, label); });
  std::vector<TextureLayer> layers = s.layers;
  const std::vector<Image> imgs = paint_array(paint, layers);
  const double upload_ms = median_ms(5, [&] { r.set_paint(imgs, paint.size); });
  s.layers = layers;
  const double painted = median_ms(5, [&] { r.render(s); });

  // The first hit where the parametrized region begins (session 17): with uvw only inside the
  // parametrized isovalue (iso:500, as strata parametrize gives it) and the transfer function
  // from 400, every ray's crossing lies in the band without uvw and searches past it.  Frames
  // with and without the picking attachments, and the analytic uvw's (valid everywhere, no
  // search), side by side.
  UvwVolume masked = analytic_uvw(PhantomKind::onion, {.size = size});
  for (std::size_t i = 0; i < masked.data.size(); ++i)
    if (volume.data[i] < 500) masked.data[i] = {0, 0, 0, 0};
  Renderer rm;
  rm.set_volume(volume);
  rm.set_uvw(masked);
  rm.set_textures({*procedural_texture("brick", 256), *procedural_texture("grass", 256)}, 256);
  RenderSettings plain = s;
  plain.layers = {L};
  const double analytic_picks = median_ms(5, [&] { r.render(plain, true); });
  const double analytic_nopicks = median_ms(5, [&] { r.render(plain, false); });
  const double masked_picks = median_ms(5, [&] { rm.render(plain, true); });
  const double masked_nopicks = median_ms(5, [&] { rm.render(plain, false); });

  std::printf("GL renderer: %s\n\n", gl::Context::shared().renderer().c_str());
  std::printf("| onion %d^3, %dx%d | ms |\n|---|---|\n", size, px, px);
  std::printf("| full frame (render + readback of colour, uvw, layer) | %.1f |\n", full);
  std::printf("| picking pass (one pixel: scissored draw + readback) | %.2f |\n", pick);
  std::printf("| cutaway stroke, radius 20 px, 4 w layers | %.2f |\n", cut_ms);
  std::printf("| brush stroke, radius 8 px, depth 2 | %.2f |\n", brush_ms);
  std::printf("| label, 32 px text (FreeType + splat) | %.2f |\n", label_ms);
  std::printf("| overlay upload, %zu images of %d^2 | %.2f |\n", imgs.size(), paint.size,
              upload_ms);
  std::printf("| full frame with the overlay | %.1f |\n", painted);
  std::printf(
      "\n| first hit in the parametrized region | with picks, ms | without, ms | "
      "ratio |\n|---|---|---|---|\n");
  std::printf("| analytic uvw (valid everywhere: no search) | %.1f | %.1f | %.2f |\n",
              analytic_picks, analytic_nopicks, analytic_picks / analytic_nopicks);
  std::printf("| uvw only from iso:500, TF from 400 (every ray searches) | %.1f | %.1f | %.2f |\n",
              masked_picks, masked_nopicks, masked_picks / masked_nopicks);
  return 0;
}
