#include "strata/render/paint.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "strata/render/annotation.h"
#include "strata/render/cpu_sampler.h"
#include "strata/util/error.h"

namespace strata::render {

namespace {

/// A <u,v> step larger than this between neighbouring pixels crosses the cut (a seam), like
/// RenderSettings::seam_tau: such neighbours say nothing about the local texel footprint.
constexpr float seam_jump = 0.25f;

int w_layers_of(const TextureLayer& L) { return std::max(1, L.w_layers); }

LayerPaint blank_layer(int size, int wl) {
  const std::size_t n = std::size_t(size) * std::size_t(size) * 4;
  LayerPaint lp;
  lp.color.assign(std::size_t(wl), Image{size, size, std::vector<std::uint8_t>(n, 0)});
  lp.opacity.assign(std::size_t(wl), Image{size, size, std::vector<std::uint8_t>(n, 255)});
  return lp;
}

/// The overlay of layer L, created blank, or re-spread over a changed w_layers (nearest image).
LayerPaint& layer_paint(PaintSet& p, const std::vector<TextureLayer>& layers, int L) {
  if (p.layers.size() < layers.size()) p.layers.resize(layers.size());
  LayerPaint& lp = p.layers[std::size_t(L)];
  const int wl = w_layers_of(layers[std::size_t(L)]);
  if (lp.empty()) {
    lp = blank_layer(p.size, wl);
  } else if (int(lp.color.size()) != wl) {
    LayerPaint r;
    for (int k = 0; k < wl; ++k) {
      const std::size_t src = std::size_t(k) * lp.color.size() / std::size_t(wl);
      r.color.push_back(lp.color[src]);
      r.opacity.push_back(lp.opacity[src]);
    }
    lp = std::move(r);
  }
  return lp;
}

/// d(u * size, v * size) / d(pixel x, pixel y) at a pixel, from its neighbours' picks (central
/// differences, one-sided next to a silhouette or a seam); nullopt where no neighbour helps.
std::optional<std::array<std::array<float, 2>, 2>> texel_jacobian(const Frame& f, int x, int y,
                                                                  float size) {
  const Pick c = pick_at(f, x, y);
  if (!c.hit) return std::nullopt;
  auto near = [&](int X, int Y, std::array<float, 2>& uv) {
    const Pick p = pick_at(f, X, Y);
    if (!p.hit || std::abs(p.uvw[0] - c.uvw[0]) > seam_jump ||
        std::abs(p.uvw[1] - c.uvw[1]) > seam_jump)
      return false;
    uv = {p.uvw[0], p.uvw[1]};
    return true;
  };
  std::array<std::array<float, 2>, 2> J{};  // J[axis] = derivative along pixel x (0) or y (1)
  for (int axis = 0; axis < 2; ++axis) {
    const int dx = axis == 0 ? 1 : 0, dy = axis == 1 ? 1 : 0;
    std::array<float, 2> plus{}, minus{};
    const bool hp = near(x + dx, y + dy, plus), hm = near(x - dx, y - dy, minus);
    if (!hp && !hm) return std::nullopt;
    for (int c2 = 0; c2 < 2; ++c2) {
      const float mid = c.uvw[std::size_t(c2)];
      const float d = hp && hm ? 0.5f * (plus[std::size_t(c2)] - minus[std::size_t(c2)])
                      : hp     ? plus[std::size_t(c2)] - mid
                               : mid - minus[std::size_t(c2)];
      J[std::size_t(axis)][std::size_t(c2)] = d * size;
    }
  }
  return J;
}

/// The overlay texels under pixel (x, y): |det| of its texel Jacobian, 0 where it has none.
float texels_under(const Frame& f, int x, int y, float size) {
  const auto J = texel_jacobian(f, x, y, size);
  return J ? std::abs(J->at(0)[0] * J->at(1)[1] - J->at(1)[0] * J->at(0)[1]) : 0.0f;
}

/// Calls f(tx, ty) for the texels under pixel (x, y): those whose centres lie in the pixel's
/// footprint c + J (a, b), |a|, |b| <= half (c the pick's texel position, J its texel Jacobian),
/// and always the texel containing c.  A parallelogram, not a disc, so that an anisotropic map
/// (texels dense along one screen direction, sparse along the other) is not smeared.
template <class F>
void for_footprint(const Frame& f, int x, int y, const Pick& pk, int size, float half, F&& fn) {
  const float S = float(size), cx = pk.uvw[0] * S, cy = pk.uvw[1] * S;
  const int ix = std::clamp(int(std::floor(cx)), 0, size - 1);
  const int iy = std::clamp(int(std::floor(cy)), 0, size - 1);
  const auto J = texel_jacobian(f, x, y, S);
  const float det = J ? J->at(0)[0] * J->at(1)[1] - J->at(1)[0] * J->at(0)[1] : 0.0f;
  if (!J || std::abs(det) < 1e-6f) {
    fn(ix, iy);
    return;
  }
  const float ex = std::min(half * (std::abs(J->at(0)[0]) + std::abs(J->at(1)[0])), S / 8);
  const float ey = std::min(half * (std::abs(J->at(0)[1]) + std::abs(J->at(1)[1])), S / 8);
  const int x0 = std::max(0, int(std::floor(cx - ex))), x1 = std::min(size - 1, int(cx + ex));
  const int y0 = std::max(0, int(std::floor(cy - ey))), y1 = std::min(size - 1, int(cy + ey));
  for (int ty = y0; ty <= y1; ++ty)
    for (int tx = x0; tx <= x1; ++tx) {
      const float dx = float(tx) + 0.5f - cx, dy = float(ty) + 0.5f - cy;
      const float a = (J->at(1)[1] * dx - J->at(1)[0] * dy) / det;
      const float b = (-J->at(0)[1] * dx + J->at(0)[0] * dy) / det;
      if ((std::abs(a) <= half && std::abs(b) <= half) || (tx == ix && ty == iy)) fn(tx, ty);
    }
}

/// Whether picks a and b may share a triangle of the pick mesh: no seam between them.
bool no_seam_between(const Pick& a, const Pick& b) {
  return std::abs(a.uvw[0] - b.uvw[0]) <= seam_jump && std::abs(a.uvw[1] - b.uvw[1]) <= seam_jump;
}

/// The pick mesh of pixels [x0, x1] x [y0, y1]: vertices at the pixel centres, placed at their
/// picks' texel positions (uv * size), each pixel quad split into two triangles.  Rasterized in
/// texel space it is the screen region's image in the overlay, and watertight: every texel whose
/// centre lies between neighbouring picks is reached, however far apart they are.  That matters
/// for segmentations, whose labels are steps: the first hit's depth jumps a voxel every few
/// pixels and the ray's uv with it (uv drifts through a layer's thickness), so the picks' uv is
/// a staircase over the screen and per-pixel footprints leave lines of texels between the steps
/// (rows of specks in a cutaway, seen through where the deeper samples land).
/// Calls fn(tx, ty, sx, sy, near) per texel centre inside a triangle whose three vertices
/// `accept` and no seam separates, (sx, sy) its screen position by the same barycentric weights
/// and `near` the pick of the vertex with the largest weight; triangles wider than an eighth of
/// the overlay are skipped (a grazing view: the per-pixel footprint handles it); so are the
/// quads whose top-left pixel `wanted` refuses (far from a stroke).  Returns, per pixel of the
/// box (row-major), how many of the 6 triangles around it were rasterized (6: the mesh covers
/// all around it; fewer next to a seam, a silhouette or the box's edge).
template <class Accept, class Wanted, class F>
std::vector<char> for_mesh_texels(const Frame& f, int x0, int y0, int x1, int y1, int size,
                                  Accept&& accept, Wanted&& wanted, F&& fn) {
  const int bw = x1 - x0 + 1, bh = y1 - y0 + 1;
  std::vector<char> used(std::size_t(std::max(bw, 0)) * std::size_t(std::max(bh, 0)), 0);
  const float S = float(size);
  struct Vertex {
    Pick pick;
    float tx, ty, sx, sy;
    int index;  // into `used`
  };
  auto vertex = [&](int x, int y) {
    const Pick pk = pick_at(f, x, y);
    return Vertex{pk,
                  pk.uvw[0] * S,
                  pk.uvw[1] * S,
                  float(x) + 0.5f,
                  float(y) + 0.5f,
                  (y - y0) * bw + (x - x0)};
  };
  auto triangle = [&](const Vertex& a, const Vertex& b, const Vertex& c) {
    if (!accept(a.pick, b.pick) || !accept(a.pick, c.pick)) return;
    if (!no_seam_between(a.pick, b.pick) || !no_seam_between(a.pick, c.pick) ||
        !no_seam_between(b.pick, c.pick))
      return;
    const float area = (b.tx - a.tx) * (c.ty - a.ty) - (c.tx - a.tx) * (b.ty - a.ty);
    const float lo_x = std::min({a.tx, b.tx, c.tx}), hi_x = std::max({a.tx, b.tx, c.tx});
    const float lo_y = std::min({a.ty, b.ty, c.ty}), hi_y = std::max({a.ty, b.ty, c.ty});
    if (hi_x - lo_x > S / 8 || hi_y - lo_y > S / 8) return;
    for (const int i : {a.index, b.index, c.index}) ++used[std::size_t(i)];
    if (std::abs(area) < 1e-9f) return;  // no texel centre strictly inside; footprints cover it
    const int tx0 = std::max(0, int(std::ceil(lo_x - 0.5f)));
    const int tx1 = std::min(size - 1, int(std::floor(hi_x - 0.5f)));
    const int ty0 = std::max(0, int(std::ceil(lo_y - 0.5f)));
    const int ty1 = std::min(size - 1, int(std::floor(hi_y - 0.5f)));
    // Barycentric weights with a little slack, so that the edge two triangles share drops no
    // texel centre to rounding.
    constexpr float slack = -1e-4f;
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx) {
        const float px = float(tx) + 0.5f, py = float(ty) + 0.5f;
        const float wb = ((px - a.tx) * (c.ty - a.ty) - (c.tx - a.tx) * (py - a.ty)) / area;
        const float wc = ((b.tx - a.tx) * (py - a.ty) - (px - a.tx) * (b.ty - a.ty)) / area;
        const float wa = 1 - wb - wc;
        if (wa < slack || wb < slack || wc < slack) continue;
        const Vertex& near = wa >= wb && wa >= wc ? a : wb >= wc ? b : c;
        fn(tx, ty, wa * a.sx + wb * b.sx + wc * c.sx, wa * a.sy + wb * b.sy + wc * c.sy, near.pick);
      }
  };
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      if (!wanted(x, y)) continue;
      const Vertex v00 = vertex(x, y), v10 = vertex(x + 1, y), v01 = vertex(x, y + 1),
                   v11 = vertex(x + 1, y + 1);
      triangle(v00, v10, v11);
      triangle(v00, v11, v01);
    }
  return used;
}

std::uint8_t to_byte(float v) { return std::uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255)); }

/// Colour c with coverage a over the texel (premultiplication undone, so the overlay's alpha is
/// the coverage the shader mixes with).
void blend_over(std::uint8_t* px, const Rgba& c, float a) {
  const float a0 = float(px[3]) / 255.0f, ao = a + a0 * (1 - a);
  if (ao <= 0) return;
  for (int ch = 0; ch < 3; ++ch)
    px[ch] = to_byte((c[std::size_t(ch)] * a + float(px[ch]) / 255.0f * a0 * (1 - a)) / ao);
  px[3] = to_byte(ao);
}

float distance_to_polyline(const std::vector<std::array<float, 2>>& pl, float x, float y) {
  float best = std::hypot(x - pl[0][0], y - pl[0][1]);
  for (std::size_t i = 1; i < pl.size(); ++i) {
    const float ax = pl[i - 1][0], ay = pl[i - 1][1], bx = pl[i][0] - ax, by = pl[i][1] - ay;
    const float len2 = bx * bx + by * by;
    const float t = len2 > 0 ? std::clamp(((x - ax) * bx + (y - ay) * by) / len2, 0.0f, 1.0f) : 0;
    best = std::min(best, std::hypot(x - ax - t * bx, y - ay - t * by));
  }
  return best;
}

/// The w layer of L that the pick falls in; the outermost when the pick is on another layer
/// (painting a deeper layer through the outer one: <u,v> is shared, w is not).
int hit_w_layer(const Pick& p, int L, int wl) {
  return p.layer == L ? std::clamp(int(p.uvw[2] * float(wl)), 0, wl - 1) : wl - 1;
}

/// Returns whether the stroke reached any texel (a stroke off the object reaches none).
bool apply_stroke(PaintSet& p, const RenderSettings& s, const Frame& f, const PaintOp& op) {
  if (op.polyline.empty()) throw InputError("paint", "a stroke needs at least one point");
  float x0 = op.polyline[0][0], x1 = x0, y0 = op.polyline[0][1], y1 = y0;
  for (const auto& q : op.polyline) {
    x0 = std::min(x0, q[0]);
    x1 = std::max(x1, q[0]);
    y0 = std::min(y0, q[1]);
    y1 = std::max(y1, q[1]);
  }
  const int W = f.first_hit.width, H = f.first_hit.height;
  const int px0 = std::max(0, int(std::floor(x0 - op.radius))),
            px1 = std::min(W - 1, int(std::ceil(x1 + op.radius)));
  const int py0 = std::max(0, int(std::floor(y0 - op.radius))),
            py1 = std::min(H - 1, int(std::ceil(y1 + op.radius)));
  const int nlayers = int(s.layers.size());
  auto layer_of = [&](const Pick& pk) { return op.layer >= 0 ? op.layer : pk.layer; };
  // A cutaway lowers opacity to `keep` (the same however often a texel is reached): written at
  // once.  A brush blends, so its texels, (layer, w layer, texel) in one key, are collected
  // first and blended once each: a brush of alpha below 1 covers a texel once however many
  // footprints reach it.
  const auto keep = to_byte(op.alpha);
  std::vector<std::uint64_t> touched;
  bool reached = false;
  auto touch = [&](int L, int k, int tx, int ty) {
    reached = true;
    if (op.kind == PaintKind::cutaway) {
      std::uint8_t* px = layer_paint(p, s.layers, L).opacity[std::size_t(k)].at(tx, ty);
      for (int ch = 0; ch < 4; ++ch) px[ch] = std::min(px[ch], keep);
      return;
    }
    touched.push_back(std::uint64_t(L) << 48 | std::uint64_t(k) << 32 |
                      (std::uint64_t(ty) * std::uint64_t(p.size) + std::uint64_t(tx)));
  };
  // The w layers (depth slabs) a point of the stroke at distance d reaches, from its pick's.
  // Cutaway: all those whose opening, narrowing towards the layer's inner side (a bevelled cut
  // edge), contains it.  Brush: the pick's and `depth` below, the footprint shrinking with
  // depth (a volumetric blob under the stroke).
  auto radius_at = [&](int k, int k0) {
    if (op.kind == PaintKind::cutaway)
      return k >= k0 ? op.radius
                     : op.radius * (1 - op.bevel * float(k0 - k) / float(std::max(k0, 1)));
    return k <= k0 && k0 - k <= op.depth ? op.radius * (1 - float(k0 - k) / float(op.depth + 1))
                                         : -1.0f;
  };
  // Distances of the box's pixels to the stroke, once, for the footprints and the mesh.
  const int bw = px1 - px0 + 1;
  std::vector<float> pixel_d(std::size_t(std::max(bw, 0)) *
                             std::size_t(std::max(py1 - py0 + 1, 0)));
  auto at = [&](int x, int y) {
    return std::size_t(y - py0) * std::size_t(bw) + std::size_t(x - px0);
  };
  for (int y = py0; y <= py1; ++y)
    for (int x = px0; x <= px1; ++x)
      pixel_d[at(x, y)] = distance_to_polyline(op.polyline, float(x) + 0.5f, float(y) + 0.5f);
  // Per pixel: its texel footprint (a little enlarged, so that neighbouring footprints overlap)
  // around its pick.  This covers the stroke's rim and silhouettes, where the pick mesh below
  // has no triangles.
  const float half = 0.75f;
  // A cut is painted at the first hit's uv, but a ray's uv drifts as it crosses a thick layer,
  // by more texels the finer the overlay: inside the opening the footprint grows with the
  // overlay beyond 512 texels (up to the opening's edge, which stays where it is), so that the
  // layer's inner side is cut as cleanly as at 512.  At most that of 2048 texels (3 pixels):
  // beyond it a pixel's footprint would touch tens of thousands of texels, and interactive
  // strokes slow down.
  const float grown = half * std::clamp(float(p.size) / 512.0f, 1.0f, 4.0f);
  for (int y = py0; y <= py1; ++y)
    for (int x = px0; x <= px1; ++x) {
      const float d = pixel_d[at(x, y)];
      if (d > op.radius) continue;
      const Pick pk = pick_at(f, x, y);
      const int L = layer_of(pk);
      if (!pk.hit || L < 0 || L >= nlayers) continue;
      const int wl = w_layers_of(s.layers[std::size_t(L)]), k0 = hit_w_layer(pk, L, wl);
      for (int k = 0; k < wl; ++k) {
        const float r = radius_at(k, k0);
        if (d > r) continue;
        const float hk =
            op.kind == PaintKind::cutaway ? std::clamp(r - d + half, half, grown) : half;
        for_footprint(f, x, y, pk, p.size, hk, [&](int tx, int ty) { touch(L, k, tx, ty); });
      }
    }
  // The pick mesh: every texel between the picks of pixels inside the stroke.
  auto accept = [&](const Pick& a, const Pick& b) {
    const int L = layer_of(a);
    return a.hit && b.hit && L >= 0 && L < nlayers && layer_of(b) == L;
  };
  // A quad whose nearest corner lies farther than the radius plus its diagonal holds no point
  // of the stroke (the distance changes no faster than the position): not rasterized.
  auto quad_near = [&](int x, int y) {
    const std::size_t i = at(x, y);
    const float d = std::min({pixel_d[i], pixel_d[i + 1], pixel_d[i + std::size_t(bw)],
                              pixel_d[i + std::size_t(bw) + 1]});
    return d <= op.radius + 1.5f;
  };
  for_mesh_texels(f, px0, py0, px1, py1, p.size, accept, quad_near,
                  [&](int tx, int ty, float sx, float sy, const Pick& near) {
                    const float d = distance_to_polyline(op.polyline, sx, sy);
                    if (d > op.radius) return;
                    const int L = layer_of(near);
                    const int wl = w_layers_of(s.layers[std::size_t(L)]);
                    const int k0 = hit_w_layer(near, L, wl);
                    for (int k = 0; k < wl; ++k)
                      if (d <= radius_at(k, k0)) touch(L, k, tx, ty);
                  });
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
  for (const std::uint64_t key : touched) {
    const int L = int(key >> 48), k = int((key >> 32) & 0xffff);
    const int t = int(key & 0xffffffffu), tx = t % p.size, ty = t / p.size;
    blend_over(layer_paint(p, s.layers, L).color[std::size_t(k)].at(tx, ty), op.color, op.color[3]);
  }
  return reached;
}

float bilinear(const TextBitmap& b, float x, float y) {
  const int ix = int(std::floor(x)), iy = int(std::floor(y));
  const float fx = x - float(ix), fy = y - float(iy);
  auto at = [&](int X, int Y) {
    return X < 0 || Y < 0 || X >= b.width || Y >= b.height ? 0.0f : float(b.at(X, Y));
  };
  return ((1 - fx) * (1 - fy) * at(ix, iy) + fx * (1 - fy) * at(ix + 1, iy) +
          (1 - fx) * fy * at(ix, iy + 1) + fx * fy * at(ix + 1, iy + 1)) /
         255.0f;
}

/// A warning when most of a label's texels lie where an earlier cutaway left its layer no
/// opacity at any depth: the label is written, but nothing of it can show.
std::vector<std::string> hidden_label_warning(const LayerPaint& lp, const std::vector<float>& cover,
                                              int size, int L, bool layer_picked,
                                              const std::string& where) {
  std::size_t covered = 0, hidden = 0;
  for (std::size_t i = 0; i < cover.size(); ++i) {
    if (cover[i] < 0.5f) continue;
    ++covered;
    const std::size_t tx = i % std::size_t(size), ty = i / std::size_t(size);
    bool seen = false;
    for (const Image& img : lp.opacity) seen = seen || img.at(int(tx), int(ty))[0] > 12;
    hidden += seen ? 0 : 1;
  }
  if (covered == 0 || 2 * hidden <= covered) return {};
  return {where + ": on texture layer " + std::to_string(L) +
          ", which an earlier cutaway removed there, so the label will not show" +
          (layer_picked ? "; give \"layer\" to write it on the layer beneath" : "")};
}

std::vector<std::string> apply_label(PaintSet& p, const RenderSettings& s, const Frame& f,
                                     const PaintOp& op) {
  const int x = int(std::floor(op.at[0])), y = int(std::floor(op.at[1]));
  const std::string where =
      "label \"" + op.text + "\" at [" + std::to_string(x) + ", " + std::to_string(y) + "]";
  const Pick pk = pick_at(f, x, y);
  if (!pk.hit) throw LabelMissed("paint", where + ": no parametrized surface at this pixel");
  const int L = op.layer >= 0 ? op.layer : pk.layer;
  if (L < 0 || L >= int(s.layers.size()))
    throw InputError("paint", where + ": no texture layer there (give \"layer\")");
  const TextBitmap text = rasterize_text(op.text, int(std::lround(op.text_size)));
  // Upright on screen at the time of painting, centred on the pixel: each texel under the text
  // takes the text's coverage at the screen position the pick mesh maps it from, so that the
  // glyphs are as sharp as the overlay allows and have no gaps where the picks jump.  Through
  // the picks of its own pixels rather than one affine map from the centre, because the map
  // may bend or be nearly singular across the label (a pole, strong anisotropy) and may cross
  // a seam; the label then still covers exactly the pixels it covered when painted.
  const float hw = 0.5f * float(text.width), hh = 0.5f * float(text.height);
  const float cx = op.at[0], cy = op.at[1];
  std::vector<float> cover(std::size_t(p.size) * std::size_t(p.size), 0.0f);
  auto text_at = [&](float sx, float sy) {
    return bilinear(text, sx - cx + hw - 0.5f, sy - cy + hh - 0.5f);
  };
  auto cover_at = [&](int tx, int ty, float a) {
    float& c = cover[std::size_t(ty) * std::size_t(p.size) + std::size_t(tx)];
    c = std::max(c, a);
  };
  const int W = f.first_hit.width, H = f.first_hit.height;
  const int bx0 = std::max(0, int(std::floor(cx - hw - 1))),
            bx1 = std::min(W - 1, int(cx + hw + 1));
  const int by0 = std::max(0, int(std::floor(cy - hh - 1))),
            by1 = std::min(H - 1, int(cy + hh + 1));
  auto on_layer = [&](const Pick& q) { return q.hit && (op.layer >= 0 || q.layer == L); };
  const std::vector<char> meshed = for_mesh_texels(
      f, bx0, by0, bx1, by1, p.size,
      [&](const Pick& a, const Pick& b) { return on_layer(a) && on_layer(b); },
      [](int, int) { return true; },
      [&](int tx, int ty, float sx, float sy, const Pick&) {
        const float a = text_at(sx, sy);
        if (a > 0) cover_at(tx, ty, a);
      });
  int written = 0;
  double ink_on = 0, ink_off = 0;  // the text's coverage on the layer's pixels and beside them
  for (int py = by0; py <= by1; ++py)
    for (int px = bx0; px <= bx1; ++px) {
      const float a = text_at(float(px) + 0.5f, float(py) + 0.5f);
      if (a <= 0) continue;
      const Pick q = pick_at(f, px, py);
      if (!on_layer(q)) {
        ink_off += a;
        continue;
      }
      ink_on += a;
      ++written;
      // A pixel not inside the mesh on all sides (a silhouette, a seam), or one whose surface
      // magnifies the overlay (less than a texel under it, where the texels' samples of the
      // text would miss its thinner strokes): its own coverage splatted over its footprint.
      const std::size_t i =
          std::size_t(py - by0) * std::size_t(bx1 - bx0 + 1) + std::size_t(px - bx0);
      if (meshed[i] < 6 || texels_under(f, px, py, float(p.size)) < 1.0f)
        for_footprint(f, px, py, q, p.size, 0.5f, [&](int tx, int ty) { cover_at(tx, ty, a); });
    }
  if (written == 0) throw LabelMissed("paint", where + ": the text covers no pixel of the layer");
  LayerPaint& lp = layer_paint(p, s.layers, L);
  for (int ty = 0; ty < p.size; ++ty)
    for (int tx = 0; tx < p.size; ++tx) {
      const float a = cover[std::size_t(ty) * std::size_t(p.size) + std::size_t(tx)];
      if (a > 0)
        for (Image& img : lp.color) blend_over(img.at(tx, ty), op.color, a * op.color[3]);
    }
  std::vector<std::string> warnings =
      hidden_label_warning(lp, cover, p.size, L, op.layer < 0, where);
  // Text past the object's outline (or on another layer) has no texel to go to: that part of the
  // label is never written, and turning the camera shows the stub ("tal edge").
  if (ink_off > 0.05 * (ink_on + ink_off)) {
    char pct[16];
    std::snprintf(pct, sizeof pct, "%.0f %%", 100 * ink_off / (ink_on + ink_off));
    warnings.push_back(where + ": " + pct +
                       " of its text lies off the layer (past the object's outline" +
                       (op.layer >= 0 ? "" : " or on another layer") +
                       ") and is not written; move it inward or make it smaller");
  }
  // Fewer overlay texels than screen pixels under the text: the surface magnifies the overlay
  // there and the glyphs come out blurred (a small label, a large object, a compressed uv).
  const auto texels =
      std::size_t(std::count_if(cover.begin(), cover.end(), [](float c) { return c > 0; }));
  const double per_pixel = double(texels) / double(written);
  if (per_pixel < 1.0) {
    // The size at which the label gets a texel per pixel, doubling up to the scenes' limit.
    constexpr int largest = 4096;
    int sharp = p.size;
    while (sharp < largest && double(sharp) * sharp < double(p.size) * p.size / per_pixel)
      sharp = std::min(largest, 2 * sharp);
    const bool enough = double(sharp) * sharp >= double(p.size) * p.size / per_pixel;
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.2f", per_pixel);
    std::string fix = "larger text sharpens it";
    if (sharp > p.size)
      fix = std::string("a paint size of ") + std::to_string(sharp) +
            " (a scene's \"paint_size\", now " + std::to_string(p.size) + ")" +
            (enough ? "" : " and larger text") + " sharpens it";
    warnings.push_back(where + ": will look blurred: the surface shows " + ratio +
                       " overlay texels per pixel there; " + fix);
  }
  return warnings;
}

}  // namespace

bool PaintSet::empty() const {
  return std::all_of(layers.begin(), layers.end(), [](const LayerPaint& l) { return l.empty(); });
}

std::vector<Image> paint_array(const PaintSet& p, std::vector<TextureLayer>& layers) {
  std::vector<Image> out;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    layers[i].paint = -1;
    if (i >= p.layers.size() || p.layers[i].empty()) continue;
    const LayerPaint& lp = p.layers[i];
    const std::size_t wl = std::size_t(w_layers_of(layers[i]));
    layers[i].paint = int(out.size());
    for (const auto* list : {&lp.color, &lp.opacity})
      for (std::size_t k = 0; k < wl; ++k) out.push_back((*list)[k * list->size() / wl]);
  }
  return out;
}

std::vector<std::string> apply_paint(PaintSet& p, const RenderSettings& s, const Frame& picks,
                                     const PaintOp& op, bool* painted) {
  if (painted) *painted = true;
  if (op.layer >= int(s.layers.size()))
    throw InputError("paint", "layer " + std::to_string(op.layer) + " does not exist (" +
                                  std::to_string(s.layers.size()) + " texture layers)");
  if (op.kind == PaintKind::label) return apply_label(p, s, picks, op);
  // A label off the object throws LabelMissed (its text would be lost); a stroke off it paints
  // nothing, which is said rather than passed over in silence.
  if (!apply_stroke(p, s, picks, op)) {
    if (painted) *painted = false;
    return {std::string(op.kind == PaintKind::cutaway ? "cutaway" : "brush stroke") +
            " reaches no parametrized surface" + (op.layer >= 0 ? " of its layer" : "") +
            " at this camera: nothing " + (op.kind == PaintKind::cutaway ? "cut" : "painted")};
  }
  return {};
}

std::optional<RenderSettings> layer_picking(const RenderSettings& s, int layer) {
  if (layer < 0 || layer >= int(s.layers.size())) return std::nullopt;
  const float lo = s.layers[std::size_t(layer)].value_lo;
  if (!std::isfinite(lo) || !(lo > hit_threshold(s))) return std::nullopt;
  RenderSettings t = s;
  t.hit_threshold = lo;
  // The picks only: the rays must reach the layer through an outer one that the transfer
  // function makes opaque (and that a cutaway has opened; picking does not see the paint).
  t.early_termination = false;
  return t;
}

std::vector<std::string> apply_paint(PaintSet& p, Renderer& r, const RenderSettings& s,
                                     const std::vector<PaintOp>& ops,
                                     const std::function<void(std::size_t)>& before_each) {
  if (ops.empty()) return {};
  // The frames of the view the last operation was painted in: the first hit's, and for an
  // operation on a deeper layer that layer's own (its surface's picks), rendered when first
  // needed.  A run of operations in one view (a viewer session between two orbits) shares them.
  std::optional<PaintView> view;
  bool started = false;
  RenderSettings vs = s;
  std::optional<Frame> f;
  std::vector<std::optional<Frame>> layer_frames(s.layers.size());
  auto picks_for = [&](const PaintOp& op) -> const Frame& {
    if (!started || op.view != view) {
      started = true;
      view = op.view;
      vs = s;
      if (view) vs.camera = view->camera, vs.width = view->width, vs.height = view->height;
      f.reset();
      for (auto& lf : layer_frames) lf.reset();
    }
    const auto t = layer_picking(vs, op.layer);
    if (!t) {
      if (!f) f = r.render(vs);
      return *f;
    }
    auto& lf = layer_frames[std::size_t(op.layer)];
    if (!lf) lf = r.render(*t);
    return *lf;
  };
  std::vector<std::string> warnings;
  for (std::size_t i = 0; i < ops.size(); ++i) try {
      const Frame& picks = picks_for(ops[i]);
      if (before_each) before_each(i);
      for (const std::string& w : apply_paint(p, vs, picks, ops[i]))
        warnings.push_back("paint[" + std::to_string(i) + "]: " + w);
    } catch (const LabelMissed& e) {
      // The scene still opens: its camera or transfer function may have changed since.
      warnings.push_back("paint[" + std::to_string(i) + "]: " + e.reason() + ": not written");
    } catch (const InputError& e) {
      // The scene's key, as its parse errors name it.
      throw InputError("paint[" + std::to_string(i) + "]", e.reason());
    }
  return warnings;
}

void write_layer_paint(const std::filesystem::path& path, const LayerPaint& lp, int w_layers) {
  const int S = lp.color.at(0).width;
  const std::size_t wl = std::size_t(std::max(1, w_layers));
  Image strip{S, S * int(2 * wl), {}};
  for (const auto* list : {&lp.color, &lp.opacity})
    for (std::size_t k = 0; k < wl; ++k) {
      const Image& img = (*list)[k * list->size() / wl];
      strip.rgba.insert(strip.rgba.end(), img.rgba.begin(), img.rgba.end());
    }
  write_png(path, strip);
}

LayerPaint read_layer_paint(const std::filesystem::path& path, int w_layers, int& size) {
  const Image strip = load_image(path);
  const int S = strip.width;
  if (S < 1 || strip.height != 2 * w_layers * S)
    throw InputError(path.string(), "paint image is " + std::to_string(strip.width) + "x" +
                                        std::to_string(strip.height) + ", expected S x " +
                                        std::to_string(2 * w_layers) + "S for " +
                                        std::to_string(w_layers) + " w layers");
  if (size != 0 && S != size)
    throw InputError(path.string(), "paint image size " + std::to_string(S) +
                                        " differs from the other layers' " + std::to_string(size));
  size = S;
  LayerPaint lp;
  const std::size_t n = std::size_t(S) * std::size_t(S) * 4;
  for (int i = 0; i < 2 * w_layers; ++i) {
    Image img{
        S, S,
        std::vector<std::uint8_t>(strip.rgba.begin() + std::ptrdiff_t(n * std::size_t(i)),
                                  strip.rgba.begin() + std::ptrdiff_t(n * std::size_t(i + 1)))};
    (i < w_layers ? lp.color : lp.opacity).push_back(std::move(img));
  }
  return lp;
}

int select_layer(const std::vector<TextureLayer>& layers, float value, float w) {
  for (std::size_t L = 0; L < layers.size(); ++L) {
    const TextureLayer& l = layers[L];
    if (value >= l.value_lo && value <= l.value_hi && w >= l.w_lo && w <= l.w_hi) return int(L);
  }
  return -1;
}

std::array<float, 2> project(const Camera& c, int width, int height, const Vec3f& p) {
  const CameraBasis b = camera_basis(c);
  const Vec3f v{p[0] - b.eye[0], p[1] - b.eye[1], p[2] - b.eye[2]};
  auto dot = [](const Vec3f& a, const Vec3f& e) { return a[0] * e[0] + a[1] * e[1] + a[2] * e[2]; };
  const float aspect = float(width) / float(height);
  float nx = 0, ny = 0;
  if (c.ortho) {
    const float h = 0.5f * c.ortho_height;
    nx = dot(v, b.right) / (aspect * h);
    ny = dot(v, b.up) / h;
  } else {
    const float th = std::tan(0.5f * c.fov_deg * 3.14159265358979f / 180.0f), z = dot(v, b.forward);
    nx = dot(v, b.right) / (z * th * aspect);
    ny = dot(v, b.up) / (z * th);
  }
  return {(nx + 1) * 0.5f * float(width), (1 - (ny + 1) * 0.5f) * float(height)};
}

}  // namespace strata::render
