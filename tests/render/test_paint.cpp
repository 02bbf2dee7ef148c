// Picking, cutaways, the colour brush and labels (paint.h, Figs. 10 and 14) on the onion phantom
// with its analytic uvw: picks against the CPU oracle, what a cutaway changes and what it leaves,
// labels that follow the surface when the camera turns, and paint saved with the scene.
#include <gtest/gtest.h>

#include <cmath>

#include "strata/render/analytic_uvw.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/paint.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/util/error.h"
#include "support/support.h"

namespace strata::render {
namespace {

constexpr int kSize = 48;  // phantom voxels per side
constexpr int kPx = 96;    // image pixels per side

Image solid(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Image img{16, 16, {}};
  for (int i = 0; i < 16 * 16; ++i) img.rgba.insert(img.rgba.end(), {r, g, b, 255});
  return img;
}

/// The onion with an opaque outer shell (red) and an opaque middle shell (green) beneath.
struct Onion {
  Grid<float> volume;
  UvwVolume uvw;
  Renderer renderer;
  Onion() {
    volume = make_phantom(PhantomKind::onion, {.size = kSize}).volume;
    uvw = analytic_uvw(PhantomKind::onion, {.size = kSize});
    renderer.set_volume(volume);
    renderer.set_uvw(uvw);
    renderer.set_textures({solid(230, 30, 30), solid(30, 220, 30)}, 16);
  }
};

Onion& onion() {
  static Onion o;
  return o;
}

RenderSettings settings() {
  RenderSettings s;
  s.width = s.height = kPx;
  s.background = {0, 0, 0, 1};
  s.tf.points = {{400, {1, 1, 1, 0}},  {600, {1, 1, 1, 1}},  {1400, {1, 1, 1, 1}},
                 {1500, {1, 1, 1, 0}}, {1800, {1, 1, 1, 0}}, {2000, {1, 1, 1, 1}}};
  TextureLayer outer, middle;
  outer.value_lo = 400;
  outer.value_hi = 1499;
  outer.texture = 0;
  middle.value_lo = 1500;
  middle.value_hi = 1e9f;
  middle.texture = 1;
  s.layers = {outer, middle};
  return s;
}

/// Renders with the paint uploaded (TextureLayer::paint set on a copy of s).
/// A cutaway stroke through the outer shell (layer 0), opacity 0 in the region.
PaintOp cutaway_of_outer(std::vector<std::array<float, 2>> polyline, float radius) {
  PaintOp op;
  op.kind = PaintKind::cutaway;
  op.layer = 0;
  op.polyline = std::move(polyline);
  op.radius = radius;
  return op;
}

Frame render_painted(const PaintSet& p, RenderSettings s) {
  const std::vector<Image> imgs = paint_array(p, s.layers);
  if (!imgs.empty()) onion().renderer.set_paint(imgs, p.size);
  return onion().renderer.render(s);
}

int max_diff(const Image& a, const Image& b, int x, int y) {
  int m = 0;
  for (int c = 0; c < 3; ++c) m = std::max(m, std::abs(int(a.at(x, y)[c]) - int(b.at(x, y)[c])));
  return m;
}

float segment_distance(float x, float y, float ax, float ay, float bx, float by) {
  const float dx = bx - ax, dy = by - ay;
  const float t = std::clamp(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0f, 1.0f);
  return std::hypot(x - ax - t * dx, y - ay - t * dy);
}

TEST(Paint, PickingMatchesTheCpuFirstHitAndLayer) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  int compared = 0, close = 0, layers_agree = 0, pass_agree = 0;
  for (int y = 3; y < kPx; y += 6)
    for (int x = 3; x < kPx; x += 6) {
      const Pick p = onion().renderer.pick(s, x, y);
      const Pick q = pick_at(f, x, y);
      // The one-pixel picking pass sees what the full frame sees.
      pass_agree += p.hit == q.hit && p.uvw == q.uvw && p.layer == q.layer ? 1 : 0;
      const FirstHit cpu = first_hit(onion().volume, &onion().uvw, s, x, y);
      if (!p.hit || !cpu.hit || !cpu.uvw.valid) continue;
      ++compared;
      float du = std::abs(p.uvw[0] - cpu.uvw.uvw[0]);
      du = std::min(du, 1.0f - du);  // u is periodic on the onion's shells
      const float e =
          std::max({du, std::abs(p.uvw[1] - cpu.uvw.uvw[1]), std::abs(p.uvw[2] - cpu.uvw.uvw[2])});
      close += e < 0.01f ? 1 : 0;
      const Vec3f ext = model_extent(onion().volume.geom);
      Vec3f tc{};
      for (int a = 0; a < 3; ++a) tc[a] = cpu.position[a] / ext[a] + 0.5f;
      const int cpu_layer =
          select_layer(s.layers, sample_volume(onion().volume, tc), cpu.uvw.uvw[2]);
      layers_agree += cpu_layer == p.layer ? 1 : 0;
    }
  EXPECT_GT(compared, 100);
  EXPECT_EQ(pass_agree, 16 * 16);
  EXPECT_GE(close, compared * 97 / 100) << close << " of " << compared << " within 0.01";
  EXPECT_GE(layers_agree, compared * 97 / 100);
  EXPECT_EQ(onion().renderer.pick(s, -1, 5).hit, false);
}

struct CutawayCounts {
  int inside = 0, inside_green = 0;   ///< the opening's core: red before, green now
  int outside = 0, outside_same = 0;  ///< beyond its edge: unchanged
  int wall = 0, wall_green = 0;       ///< within 1.5 px of its edge: the layer beneath shows
  bool picks_unchanged = false;
};

/// A cutaway of the onion's outer shell along a segment, on an overlay of `size` texels.
CutawayCounts cutaway_counts(int size) {
  const RenderSettings s = settings();
  const Frame before = onion().renderer.render(s);
  PaintSet p;
  p.size = size;
  const PaintOp op = cutaway_of_outer({{34, 50}, {62, 44}}, 8);
  apply_paint(p, s, before, op);
  const Frame after = render_painted(p, s);
  CutawayCounts c;
  for (int y = 0; y < kPx; ++y)
    for (int x = 0; x < kPx; ++x) {
      const float d = segment_distance(float(x) + 0.5f, float(y) + 0.5f, 34, 50, 62, 44);
      const auto* b = before.color.at(x, y);
      const auto* a = after.color.at(x, y);
      // The cut is radial (in <u,v>), the rays are not: its walls through the shell's thickness
      // show around the opening (most at the ends, seen from the side), so "inside" is its core.
      const float core = segment_distance(float(x) + 0.5f, float(y) + 0.5f, 40, 48.7f, 56, 45.3f);
      if (core < 0.5f * op.radius) {
        ++c.inside;
        c.inside_green += b[0] > b[1] && a[1] > a[0] + 40 ? 1 : 0;
      } else if (d > op.radius + 2.5f) {
        ++c.outside;
        c.outside_same += max_diff(before.color, after.color, x, y) == 0 ? 1 : 0;
      }
      if (d <= op.radius - 1.5f) {
        ++c.wall;
        c.wall_green += a[1] > a[0] + 40 ? 1 : 0;
      }
    }
  // The picks do not change: the first hit depends on the intensity and the uvw, not the paint.
  c.picks_unchanged = after.first_hit.rgba == before.first_hit.rgba;
  return c;
}

TEST(Paint, CutawayShowsTheLayerBeneathOnlyInTheRegion) {
  const CutawayCounts c = cutaway_counts(512);
  EXPECT_GT(c.inside, 100);
  EXPECT_GE(c.inside_green, c.inside * 95 / 100) << c.inside_green << " of " << c.inside;
  EXPECT_EQ(c.outside_same, c.outside);
  EXPECT_TRUE(c.picks_unchanged);
}

// A finer overlay (a scene's "paint_size", for sharper labels) cuts at least as cleanly: a ray's
// uv drifts through the shell's thickness by more texels of it, and the footprint grows with it
// inside the opening, not beyond its edge.  Without the growth, fewer of the opening's pixels
// near its walls show the layer beneath at 2048 than at 512 (measured 327 against 329 of 496;
// 363 with it).
TEST(Paint, ACutawayOnAFinerOverlayIsAsCleanAndNoWider) {
  const CutawayCounts fine = cutaway_counts(2048), plain = cutaway_counts(512);
  EXPECT_GE(fine.inside_green, fine.inside * 95 / 100);
  EXPECT_EQ(fine.outside_same, fine.outside);
  EXPECT_GE(fine.wall_green, plain.wall_green + plain.wall / 50)
      << fine.wall_green << " against " << plain.wall_green << " of " << plain.wall;
}

/// Uncut texels of `opacity` enclosed by cut ones (opacity below 128): those no flood fill from
/// the image's border over uncut texels reaches.  An opening painted through a map without
/// folds is a disc's image: it has none.
int holes_in_cut(const Image& opacity) {
  const int W = opacity.width, H = opacity.height;
  std::vector<char> seen(std::size_t(W) * std::size_t(H), 0);
  std::vector<std::pair<int, int>> todo;
  auto visit = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= W || y >= H) return;
    char& v = seen[std::size_t(y) * std::size_t(W) + std::size_t(x)];
    if (v || opacity.at(x, y)[0] < 128) return;
    v = 1;
    todo.push_back({x, y});
  };
  for (int x = 0; x < W; ++x) visit(x, 0), visit(x, H - 1);
  for (int y = 0; y < H; ++y) visit(0, y), visit(W - 1, y);
  while (!todo.empty()) {
    const auto [x, y] = todo.back();
    todo.pop_back();
    visit(x + 1, y), visit(x - 1, y), visit(x, y + 1), visit(x, y - 1);
  }
  int holes = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      holes +=
          !seen[std::size_t(y) * std::size_t(W) + std::size_t(x)] && opacity.at(x, y)[0] >= 128;
  return holes;
}

// strata parametrize gives uvw only inside its isovalue's object, and a transfer function
// usually starts below it (the starter scenes ramp up to it): the intensity crosses the hit
// threshold in a band of voxels without uvw, where the lookup has one corner's <u,v> (a flat
// patch) or none (no pick).  A cutaway painted through such picks had holes in the overlay and
// chunks of the shell left in the opening (the demo's Fig. 10).  The first hit is now where the
// parametrized region begins.
TEST(Paint, PicksBelowTheParametrizedIsovalueLandInsideItAndCutCleanly) {
  // The onion's uvw only where the intensity is at least 500 (its outer shell's iso:500), the
  // transfer function's opacity from 400.
  Onion o;
  for (std::size_t i = 0; i < o.uvw.data.size(); ++i)
    if (o.volume.data[i] < 500) o.uvw.data[i] = {0, 0, 0, 0};
  o.renderer.set_uvw(o.uvw);
  const RenderSettings s = settings();
  const Frame before = o.renderer.render(s);
  int object = 0, picked = 0, compared = 0, close = 0, inside = 0;
  for (int y = 0; y < kPx; ++y)
    for (int x = 0; x < kPx; ++x) {
      const FirstHit cpu = first_hit(o.volume, &o.uvw, s, x, y);
      if (!cpu.hit) continue;
      ++object;
      const Pick p = pick_at(before, x, y);
      picked += p.hit ? 1 : 0;
      if (!p.hit || !cpu.uvw.valid) continue;
      ++compared;
      // At the pick the parametrized region has begun (but at grazing rays along the
      // silhouette, which do not reach it within pick_reach of the crossing).
      inside += cpu.uvw.weight_valid >= 0.5f - 1e-3f ? 1 : 0;
      float du = std::abs(p.uvw[0] - cpu.uvw.uvw[0]);
      du = std::min(du, 1.0f - du);
      const float e =
          std::max({du, std::abs(p.uvw[1] - cpu.uvw.uvw[1]), std::abs(p.uvw[2] - cpu.uvw.uvw[2])});
      close += e < 0.01f ? 1 : 0;
    }
  EXPECT_GT(object, 3000);
  EXPECT_GE(picked, object - object / 200) << picked << " of " << object << " pixels picked";
  EXPECT_GE(close, compared * 97 / 100) << close << " of " << compared << " within 0.01";
  EXPECT_GE(inside, compared * 97 / 100) << inside << " of " << compared << " inside";
  PaintSet p;
  p.size = 512;
  const PaintOp op = cutaway_of_outer({{34, 50}, {62, 44}}, 8);
  apply_paint(p, s, before, op);
  EXPECT_EQ(holes_in_cut(p.layers.at(0).opacity.at(0)), 0);
  RenderSettings painted = s;
  const std::vector<Image> imgs = paint_array(p, painted.layers);
  o.renderer.set_paint(imgs, p.size);
  const Frame after = o.renderer.render(painted);
  int core = 0, green = 0;
  for (int y = 0; y < kPx; ++y)
    for (int x = 0; x < kPx; ++x)
      if (segment_distance(float(x) + 0.5f, float(y) + 0.5f, 40, 48.7f, 56, 45.3f) <
          0.5f * op.radius) {
        ++core;
        const auto* a = after.color.at(x, y);
        green += a[1] > a[0] + 40 ? 1 : 0;
      }
  EXPECT_GT(core, 100);
  EXPECT_GE(green, core * 95 / 100) << green << " of " << core << " show the layer beneath";
}

// The search for the parametrized region ends pick_reach past the crossing, whatever lies
// between: a thin sheet without uvw in front of the object (its crossing's lookup has no valid
// corner) stays the first hit, so nothing is painted on the object behind it, on the GPU as in
// the CPU oracle.  The search checked the reach only at samples above the threshold, so past
// the sheet it went on to the object.
TEST(Paint, PastThePickReachTheCrossingStands) {
  Onion o;
  for (std::size_t i = 0; i < o.uvw.data.size(); ++i)
    if (o.volume.data[i] < 500) o.uvw.data[i] = {0, 0, 0, 0};
  // A one-voxel sheet across the box near its +x face, in front of the onion for a camera at
  // azimuth 30 (the eye towards +x and +y), where no voxel has uvw.
  // The onion is cut flat at x = kSize - 10, so that 7 voxels of air (more than pick_reach's
  // 3) lie between the sheet and the object.
  for (std::int64_t k = 0; k < kSize; ++k)
    for (std::int64_t j = 0; j < kSize; ++j) {
      for (std::int64_t i = kSize - 10; i < kSize; ++i) {
        o.volume(i, j, k) = 0;
        o.uvw.data[std::size_t(o.volume.geom.linear(i, j, k))] = {0, 0, 0, 0};
      }
      o.volume(kSize - 3, j, k) = 1000;
    }
  o.renderer.set_volume(o.volume);
  o.renderer.set_uvw(o.uvw);
  RenderSettings s = settings();
  s.camera.azimuth_deg = 30;
  s.camera.elevation_deg = 10;
  // Above the parametrized isovalue: the onion's uvw is valid at its own crossing, so only the
  // reach keeps the search from it.
  s.hit_threshold = 700;
  const Frame f = o.renderer.render(s);
  const Vec3f ext = model_extent(o.volume.geom);
  int sheet = 0, agree = 0, gpu_picked = 0, cpu_picked = 0;
  for (int y = 0; y < kPx; y += 3)
    for (int x = 0; x < kPx; x += 3) {
      // Rays whose intensity crosses first on the sheet (the crossing without uvw: within a
      // voxel of the sheet's x), then the oracle's pick with uvw.
      const FirstHit crossing = first_hit(o.volume, nullptr, s, x, y);
      if (!crossing.hit) continue;
      const float vx = (crossing.position[0] / ext[0] + 0.5f) * float(kSize) - 0.5f;
      if (std::abs(vx - float(kSize - 3)) > 1.5f) continue;
      const FirstHit cpu = first_hit(o.volume, &o.uvw, s, x, y);
      ++sheet;
      const bool gpu_hit = pick_at(f, x, y).hit;
      gpu_picked += gpu_hit ? 1 : 0;
      cpu_picked += cpu.uvw.valid ? 1 : 0;
      agree += gpu_hit == cpu.uvw.valid ? 1 : 0;
    }
  EXPECT_GT(sheet, 100);
  EXPECT_EQ(cpu_picked, 0) << "the CPU oracle picked behind the sheet";
  EXPECT_LE(gpu_picked, sheet / 100) << "the GPU picked behind the sheet";
  EXPECT_GE(agree, sheet - sheet / 100);
}

/// A picking frame whose first hits' u is a staircase along x: `per_px` texels a pixel within a
/// step of `step_px` pixels, then a jump of `jump` texels; v grows smoothly along y.  What a
/// segmentation gives: its labels are steps, so the first hit's depth jumps a voxel every few
/// pixels, and the ray's uv with it (uv drifts through a layer's thickness).
Frame staircase_picks(int size, float per_px, int step_px, float jump) {
  Frame f;
  f.first_hit = {kPx, kPx, std::vector<float>(std::size_t(4 * kPx * kPx))};
  f.hit_layer.assign(std::size_t(kPx * kPx), 0);
  for (int y = 0; y < kPx; ++y)
    for (int x = 0; x < kPx; ++x) {
      float* h = &f.first_hit.rgba[4 * std::size_t(y * kPx + x)];
      const float texel_u = 40.3f + float(x / step_px) * jump + float(x % step_px) * per_px;
      h[0] = texel_u / float(size);
      h[1] = (60.2f + 0.4f * float(y)) / float(size);
      h[2] = 0.99f;
      h[3] = 1;
    }
  return f;
}

// Footprints sized by central differences of such picks left lines of texels between the steps
// that no pixel cleared; the layer's deeper samples landed there and showed through the opening
// as rows of specks (the brain-skull labels' cranium at 512 texels: white dashes).  The pick
// mesh covers every texel between neighbouring picks.
TEST(Paint, ACutawayOverAStaircaseOfPicksLeavesNoTexelBetweenThem) {
  const RenderSettings s = settings();
  for (const float jump : {1.5f, 2.6f, 4.0f}) {
    PaintSet p;
    p.size = 512;
    const Frame f = staircase_picks(p.size, 0.1f, 4, jump);
    apply_paint(p, s, f, cutaway_of_outer({{48, 48}}, 20));
    const Image& opacity = p.layers.at(0).opacity.at(0);
    int between = 0, left = 0;
    // Rows and columns well inside the opening: the picks of pixels 36..60 along x.
    for (int y = 38; y <= 58; ++y) {
      const int ty = int(std::floor(pick_at(f, 48, y).uvw[1] * float(p.size)));
      const int tx0 = int(std::ceil(pick_at(f, 36, y).uvw[0] * float(p.size)));
      const int tx1 = int(std::floor(pick_at(f, 60, y).uvw[0] * float(p.size)));
      for (int tx = tx0; tx < tx1; ++tx) {
        ++between;
        left += opacity.at(tx, ty)[0] == 255 ? 1 : 0;
      }
    }
    EXPECT_GT(between, 150);
    EXPECT_EQ(left, 0) << left << " of " << between << " texels uncut with jumps of " << jump;
  }
}

// The same mesh writes labels: a label over a staircase of picks is written without gaps.
TEST(Paint, ALabelOverAStaircaseOfPicksHasNoGaps) {
  RenderSettings s = settings();
  PaintSet p;
  p.size = 512;
  const Frame f = staircase_picks(p.size, 0.1f, 4, 2.6f);
  PaintOp op;
  op.kind = PaintKind::label;
  op.layer = 0;
  op.text = "IIIIIIII";
  op.text_size = 40;
  op.at = {48, 48};
  op.color = {0, 0, 0, 1};
  apply_paint(p, s, f, op);
  const Image& color = p.layers.at(0).color.at(0);
  // Along the row through the label's middle, between its first and last covered texel, a
  // texel is uncovered only where a glyph is not: runs of uncovered texels within a glyph's
  // stem do not appear.  The stems of "I" are solid: count the covered runs; gaps would split
  // them.
  const int ty = int(std::floor(pick_at(f, 48, 48).uvw[1] * float(p.size)));
  int runs = 0;
  bool in = false;
  for (int tx = 0; tx < p.size; ++tx) {
    const bool c = color.at(tx, ty)[3] > 64;
    runs += c && !in ? 1 : 0;
    in = c;
  }
  EXPECT_EQ(runs, 8);
}

TEST(Paint, CutawayNarrowsWithDepthAndKeepsATranslucentSkin) {
  RenderSettings s = settings();
  s.layers[0].w_layers = 4;
  const Frame f = onion().renderer.render(s);
  PaintSet p;
  PaintOp op = cutaway_of_outer({{48, 48}}, 10);
  op.alpha = 0.4f;
  apply_paint(p, s, f, op);
  ASSERT_EQ(p.layers.at(0).opacity.size(), 4u);
  std::vector<int> cleared;
  for (const Image& img : p.layers[0].opacity) {
    int n = 0;
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) {
      EXPECT_TRUE(img.rgba[i] == 255 || img.rgba[i] == 102) << int(img.rgba[i]);
      n += img.rgba[i] == 102 ? 1 : 0;
    }
    cleared.push_back(n);
  }
  // The first hit is on the shell's outer side: the opening is widest there.
  EXPECT_GT(cleared[0], 0);
  EXPECT_LT(cleared[0], cleared[3] * 3 / 4);
  for (std::size_t i = 0; i + 1 < cleared.size(); ++i) EXPECT_LE(cleared[i], cleared[i + 1]);
  // Translucent: the outer colour and the layer beneath mix in the region.
  const Frame after = render_painted(p, s);
  const auto* c = after.color.at(48, 48);
  EXPECT_GT(int(c[0]), 40);
  EXPECT_GT(int(c[1]), 40);
}

TEST(Paint, BrushShrinksIntoDeeperWLayers) {
  RenderSettings s = settings();
  s.layers[0].w_layers = 4;
  const Frame f = onion().renderer.render(s);
  PaintSet p;
  PaintOp op;
  op.kind = PaintKind::brush;
  op.polyline = {{40, 40}, {56, 52}};
  op.radius = 9;
  op.depth = 2;
  op.color = {0, 0, 1, 1};
  apply_paint(p, s, f, op);  // layer picked: the outer one
  ASSERT_FALSE(p.layers.at(0).empty());
  std::vector<int> painted;
  for (const Image& img : p.layers[0].color) {
    int n = 0;
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) n += img.rgba[i + 3] > 0 ? 1 : 0;
    painted.push_back(n);
  }
  EXPECT_EQ(painted[0], 0);  // depth 2 below the hit's w layer 3
  EXPECT_GT(painted[1], 0);
  EXPECT_LT(painted[1], painted[2]);
  EXPECT_LT(painted[2], painted[3]);
  EXPECT_TRUE(p.layers.size() < 2 || p.layers[1].empty());
  const Frame after = render_painted(p, s);
  const auto* c = after.color.at(48, 46);
  EXPECT_GT(int(c[2]), int(c[0]) + 40);
}

// A translucent brush covers each texel once, however many pixels' footprints reach it: one
// stroke of alpha 0.5 leaves coverage 0.5 everywhere it painted, not 0.75 where footprints
// overlap.
TEST(Paint, ATranslucentBrushBlendsEachTexelOnce) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  PaintSet p;
  PaintOp op;
  op.kind = PaintKind::brush;
  op.layer = 0;
  op.polyline = {{40, 40}, {56, 52}};
  op.radius = 6;
  op.color = {0, 0, 1, 0.5f};
  apply_paint(p, s, f, op);
  int painted = 0, other = 0;
  for (const Image& img : p.layers.at(0).color)
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) {
      if (img.rgba[i] == 0) continue;
      ++painted;
      other += img.rgba[i] == 128 ? 0 : 1;
    }
  EXPECT_GT(painted, 100);
  EXPECT_EQ(other, 0) << other << " of " << painted << " texels blended more than once";
}

struct Centroid {
  double x = 0, y = 0;
  int n = 0;
};
Centroid changed_centroid(const Image& a, const Image& b) {
  Centroid c;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      if (max_diff(a, b, x, y) > 30) {
        c.x += x + 0.5;
        c.y += y + 0.5;
        ++c.n;
      }
  if (c.n) {
    c.x /= c.n;
    c.y /= c.n;
  }
  return c;
}

TEST(Paint, LabelAppearsAtThePixelAndFollowsTheSurface) {
  RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  PaintSet p;
  PaintOp op;
  op.kind = PaintKind::label;
  op.at = {50.5f, 44.5f};
  op.text = "H";
  op.text_size = 22;
  op.color = {0, 0, 1, 1};
  apply_paint(p, s, f, op);
  const Frame labelled = render_painted(p, s);
  const Centroid c1 = changed_centroid(f.color, labelled.color);
  EXPECT_GT(c1.n, 20);
  EXPECT_NEAR(c1.x, 50.5, 2.0);
  EXPECT_NEAR(c1.y, 44.5, 2.0);
  // The surface point under the label, by the CPU oracle, and where it goes when the camera turns.
  const FirstHit hit = first_hit(onion().volume, &onion().uvw, s, 50, 44);
  ASSERT_TRUE(hit.hit);
  RenderSettings turned = s;
  turned.camera.azimuth_deg += 25;
  turned.camera.elevation_deg += 10;
  const auto q = project(turned.camera, kPx, kPx, hit.position);
  ASSERT_GT(std::hypot(q[0] - 50.5, q[1] - 44.5), 6.0) << "the turn must move the point";
  const Frame plain = onion().renderer.render(turned);
  const Frame moved = render_painted(p, turned);
  const Centroid c2 = changed_centroid(plain.color, moved.color);
  EXPECT_GT(c2.n, 10);
  EXPECT_NEAR(c2.x, q[0], 2.0);
  EXPECT_NEAR(c2.y, q[1], 2.0);
}

// A label on an overlay coarser than the screen (fewer texels than pixels under its text) says
// it will look blurred and which paint size would not; at the default size, this one is sharp.
TEST(Paint, ALabelOnTooCoarseAnOverlaySaysItWillBlurAndWhatSharpensIt) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  PaintOp op;
  op.kind = PaintKind::label;
  op.at = {50.5f, 44.5f};
  op.text = "H";
  op.text_size = 22;
  PaintSet sharp;
  EXPECT_TRUE(apply_paint(sharp, s, f, op).empty());
  PaintSet coarse;
  coarse.size = 64;
  const auto w = apply_paint(coarse, s, f, op);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("will look blurred"), std::string::npos) << w[0];
  const auto at = w[0].find("a paint size of ");
  ASSERT_NE(at, std::string::npos) << w[0];
  const int suggested = std::stoi(w[0].substr(at + 16));
  EXPECT_GT(suggested, 64);
  // The size it suggests is one where the label says nothing.
  PaintSet enough;
  enough.size = suggested;
  EXPECT_TRUE(apply_paint(enough, s, f, op).empty()) << suggested;
}

TEST(Paint, LabelWithoutSurfaceIsAnInputError) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  PaintSet p;
  PaintOp op;
  op.kind = PaintKind::label;
  op.at = {1, 1};  // background
  op.text = "x";
  EXPECT_THROW(apply_paint(p, s, f, op), InputError);
}

// A stroke off the object paints nothing and says so; one that touches the object says nothing.
TEST(Paint, AStrokeOffTheObjectSaysItReachesNoSurface) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  for (const PaintKind kind : {PaintKind::cutaway, PaintKind::brush}) {
    PaintSet p;
    PaintOp op;
    op.kind = kind;
    op.radius = 3;
    op.polyline = {{2, 2}, {12, 4}};  // the background's corner
    const auto w = apply_paint(p, s, f, op);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].find("reaches no parametrized surface"), std::string::npos) << w[0];
    EXPECT_TRUE(p.empty());
    op.polyline = {{2, 2}, {float(s.width / 2), float(s.height / 2)}};  // into the object
    EXPECT_TRUE(apply_paint(p, s, f, op).empty());
  }
}

TEST(Paint, ALabelInsideACutawaySaysItWillNotShowAndShowsOnTheLayerBeneath) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  PaintSet p;
  const PaintOp cut = cutaway_of_outer({{48, 48}}, 22);
  EXPECT_TRUE(apply_paint(p, s, f, cut).empty());
  const Frame opened = render_painted(p, s);
  PaintOp label;
  label.kind = PaintKind::label;
  label.at = {48.5f, 48.5f};
  label.text = "H";
  label.text_size = 22;
  label.color = {0, 0, 1, 1};
  PaintSet on_skin = p;
  const auto warnings = apply_paint(on_skin, s, f, label);  // picked: the outer shell, cut away
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("texture layer 0"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("\"layer\""), std::string::npos) << warnings[0];
  // The warning is true: the picture does not change.
  EXPECT_EQ(changed_centroid(opened.color, render_painted(on_skin, s).color).n, 0);
  // As it suggests, on the layer beneath (the middle shell, seen through the opening).
  PaintSet beneath = p;
  label.layer = 1;
  EXPECT_TRUE(apply_paint(beneath, s, f, label).empty());
  const Centroid c = changed_centroid(opened.color, render_painted(beneath, s).color);
  EXPECT_GT(c.n, 20);
  EXPECT_NEAR(c.x, 48.5, 3.0);
  EXPECT_NEAR(c.y, 48.5, 3.0);
  // A label beside the opening (above it, small enough to stay inside the outline) says nothing.
  label.layer = -1;
  label.at = {48.5f, 20.5f};  // the outline's top is at row 13, the opening's at 26
  label.text_size = 10;
  PaintSet beside = p;
  const auto wb = apply_paint(beside, s, f, label);
  EXPECT_TRUE(wb.empty()) << (wb.empty() ? "" : wb[0]);
}

// A label on a deeper layer is placed through that layer's own picks (layer_picking: the hit
// threshold raised to its range), not the outer surface's: their <u,v> differ by the drift
// through the shell between, most where the rays cross it obliquely, and the label landed off
// its pixel and smeared (the cranium's "frontal bone" on the skull through a cut in the skin).
TEST(Paint, ALabelOnADeeperLayerIsPlacedThroughThatLayersPicks) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  ASSERT_FALSE(layer_picking(s, 0));  // the outer layer's range starts at the threshold
  const auto deep = layer_picking(s, 1);
  ASSERT_TRUE(deep);
  EXPECT_EQ(deep->hit_threshold, 1500);
  PaintSet p;
  EXPECT_TRUE(apply_paint(p, s, f, cutaway_of_outer({{34, 42}}, 16)).empty());
  const Frame opened = render_painted(p, s);
  PaintOp label;
  label.kind = PaintKind::label;
  label.layer = 1;
  label.at = {34.5f, 42.5f};
  label.text = "H";
  label.text_size = 14;
  label.color = {0, 0, 1, 1};
  auto error = [&](const Frame& picks) {
    PaintSet q = p;
    apply_paint(q, s, picks, label);
    const Centroid c = changed_centroid(opened.color, render_painted(q, s).color);
    EXPECT_GT(c.n, 10);
    return std::hypot(c.x - 34.5, c.y - 42.5);
  };
  const Frame df = onion().renderer.render(*deep);
  const double through_outer = error(f), own = error(df);  // measured 0.51 and 5.39 px
  EXPECT_LT(own, 1.5);
  EXPECT_LT(own, through_outer - 1.0) << "own " << own << ", through the outer " << through_outer;
  // The renderer's apply_paint picks the same way.
  PaintSet q = p;
  apply_paint(q, onion().renderer, s, {label});
  const Centroid c = changed_centroid(opened.color, render_painted(q, s).color);
  EXPECT_NEAR(std::hypot(c.x - 34.5, c.y - 42.5), own, 1e-9);
}

// Text past the object's outline has no texel to go to: the label is written without it and
// says how much is lost (turning the camera showed a stub, "tal edge").
TEST(Paint, ALabelHangingOffTheOutlineSaysHowMuchIsNotWritten) {
  const RenderSettings s = settings();
  const Frame f = onion().renderer.render(s);
  int left = kPx;  // the outline's leftmost pixel on row 48
  for (int x = 0; x < kPx && left == kPx; ++x)
    if (pick_at(f, x, 48).hit) left = x;
  ASSERT_LT(left, kPx / 3);
  PaintOp label;
  label.kind = PaintKind::label;
  label.layer = 0;
  label.text = "HHHH";
  label.text_size = 14;
  label.at = {float(left) + 4.5f, 48.5f};  // about half of it beyond the outline
  PaintSet p;
  const auto w = apply_paint(p, s, f, label);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("of its text lies off the layer (past the object's outline)"),
            std::string::npos)
      << w[0];
  const int pct = std::stoi(w[0].substr(w[0].find("]: ") + 3));
  EXPECT_GT(pct, 25);
  EXPECT_LT(pct, 75);
  label.at = {48.5f, 48.5f};  // inside: nothing to say
  PaintSet q;
  EXPECT_TRUE(apply_paint(q, s, f, label).empty());
}

TEST(Paint, ProjectInvertsTheCameraRay) {
  Camera c;
  c.azimuth_deg = 70;
  c.target = {0.1f, -0.05f, 0.02f};
  for (const bool ortho : {false, true}) {
    c.ortho = ortho;
    const Ray r = camera_ray(c, 64, 48, 17, 30);
    const Vec3f p{r.origin[0] + 1.7f * r.dir[0], r.origin[1] + 1.7f * r.dir[1],
                  r.origin[2] + 1.7f * r.dir[2]};
    const auto q = project(c, 64, 48, p);
    EXPECT_NEAR(q[0], 17.5, 1e-3);
    EXPECT_NEAR(q[1], 30.5, 1e-3);
  }
}

/// A scene file with paint operations; --save-scene bakes them into images, and rendering the
/// saved scene gives the same picture.
TEST(Paint, CliPaintIsSavedWithTheScene) {
  test::ScratchDir dir;
  const std::string scene = R"({
    "volume": {"phantom": "onion", "size": 40},
    "uvw": {"analytic": "onion"},
    "size": [80, 80],
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]}, {"value": 600, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 1e9], "texture": "checker", "w_layers": 2}],
    "paint": [
      {"op": "cutaway", "polyline": [[30, 40], [50, 40]], "radius": 6},
      {"op": "brush", "polyline": [[40, 25], [40, 32]], "radius": 4, "color": [0, 0, 1, 1]},
      {"op": "label", "at": [40, 55], "text": "Hi", "size": 14, "color": [1, 0, 0, 1]}
    ]})";
  test::write_file(dir / "scene.json", scene);
  auto r = test::run_cli("render " + test::quoted(dir / "scene.json") + " -o " +
                         test::quoted(dir / "a.png") + " --save-scene " +
                         test::quoted(dir / "saved.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(std::filesystem::exists(dir / "saved.paint0.png"));
  const Scene saved = load_scene(dir / "saved.json");
  EXPECT_TRUE(saved.paint.empty());
  ASSERT_EQ(saved.paint_images.size(), 1u);
  r = test::run_cli("render " + test::quoted(dir / "saved.json") + " -o " +
                    test::quoted(dir / "b.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("paint_size"), std::string::npos) << r.err;
  const Image a = load_image(dir / "a.png"), b = load_image(dir / "b.png");
  EXPECT_EQ(a.rgba, b.rgba);
  // A paint size other than the saved paint images' is not used, and says so.
  nlohmann::json other = nlohmann::json::parse(test::read_file(dir / "saved.json"));
  other["paint_size"] = 1024;
  test::write_file(dir / "other.json", other.dump());
  r = test::run_cli("render " + test::quoted(dir / "other.json") + " -o " +
                    test::quoted(dir / "c.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("paint_size 1024 is not used: the scene's paint images are 512 texels"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(load_image(dir / "c.png").rgba, a.rgba);
  // And the paint changed the picture (so the comparison above means something).
  test::write_file(dir / "plain.json", R"({"volume": {"phantom": "onion", "size": 40},
    "uvw": {"analytic": "onion"}, "size": [80, 80],
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]}, {"value": 600, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 1e9], "texture": "checker", "w_layers": 2}]})");
  r = test::run_cli("render " + test::quoted(dir / "plain.json") + " -o " +
                    test::quoted(dir / "plain.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(load_image(dir / "plain.png").rgba, a.rgba);
}

TEST(Paint, BadPaintKeysExit2NamingTheKey) {
  test::ScratchDir dir;
  test::write_file(dir / "bad.json", R"({"volume": {"phantom": "onion", "size": 24},
    "uvw": {"analytic": "onion"},
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 1e9]}],
    "paint": [{"op": "label", "at": [4, 4], "txt": "x"}]})");
  const auto r = test::run_cli("render " + test::quoted(dir / "bad.json") + " -o " +
                               test::quoted(dir / "x.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("paint[0].txt: unknown key"), std::string::npos) << r.err;
  EXPECT_EQ(test::line_count(r.err), 1u);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  // A view (the viewer's) needs its camera and its size.
  test::write_file(dir / "view.json", R"({"volume": {"phantom": "onion", "size": 24},
    "uvw": {"analytic": "onion"},
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 1e9]}],
    "paint": [{"op": "brush", "polyline": [[4, 4]], "view": {"camera": {"azimuth": 10}}}]})");
  const auto v = test::run_cli("render " + test::quoted(dir / "view.json") + " -o " +
                               test::quoted(dir / "x.png"));
  EXPECT_EQ(v.exit_code, 2);
  EXPECT_NE(v.err.find("paint[0].view: expected {\"camera\""), std::string::npos) << v.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
  // A label where the picture has no surface: a warning naming the scene file and the
  // operation's key, and the picture is still rendered (a scene whose camera or transfer
  // function changed since it was painted must still open).
  test::write_file(dir / "off.json", R"({"volume": {"phantom": "onion", "size": 24},
    "uvw": {"analytic": "onion"}, "size": [64, 64],
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 1e9]}],
    "paint": [{"op": "brush", "polyline": [[32, 32]]}, {"op": "label", "at": [2, 2], "text": "x"}]})");
  const auto off = test::run_cli("render " + test::quoted(dir / "off.json") + " -o " +
                                 test::quoted(dir / "x.png"));
  EXPECT_EQ(off.exit_code, 0) << off.err;
  EXPECT_NE(off.err.find("off.json: paint[1]: label \"x\" at [2, 2]: no parametrized surface at "
                         "this pixel: not written"),
            std::string::npos)
      << off.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "x.png"));
}

}  // namespace
}  // namespace strata::render
