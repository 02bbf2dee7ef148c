#include "strata/render/renderer.h"

#include <glad/gl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "strata/render/cpu_sampler.h"
#include "strata/render/entry_pass.h"
#include "strata/render/gl/context.h"
#include "strata/render/illumination.h"
#include "strata/render/shader_source.h"
#include "strata/render/textures.h"
#include "strata/util/error.h"
#include "strata/volume/resample.h"

namespace strata::render {

std::vector<Rgba> tf_table(const TransferFunction& tf) {
  std::vector<Rgba> table(256, Rgba{0, 0, 0, 0});
  const auto& p = tf.points;
  if (p.empty()) return table;
  const float lo = p.front().value, hi = p.back().value;
  for (int i = 0; i < 256; ++i) {
    const float v = hi > lo ? lo + (hi - lo) * float(i) / 255.0f : lo;
    std::size_t k = 0;
    while (k + 1 < p.size() && p[k + 1].value < v) ++k;
    if (k + 1 >= p.size() || v <= p[k].value) {
      table[std::size_t(i)] = v <= p[k].value ? p[k].rgba : p.back().rgba;
      continue;
    }
    const float t = (v - p[k].value) / (p[k + 1].value - p[k].value);
    for (int c = 0; c < 4; ++c)
      table[std::size_t(i)][std::size_t(c)] =
          p[k].rgba[std::size_t(c)] +
          t * (p[k + 1].rgba[std::size_t(c)] - p[k].rgba[std::size_t(c)]);
  }
  return table;
}

/// The open intervals of table position where the shader's linear lookup gives opacity
/// (classification.glsl, maybe_visible): (a - 1, b + 1) for each run [a, b] of visible entries,
/// the last one closed at 255.  At most 4: beyond that the two runs separated by the smallest
/// gap are merged (a superset: only more samples are classified).  Unused slots are empty.
std::array<std::array<float, 2>, 4> visible_intervals(const std::vector<Rgba>& table) {
  std::vector<std::array<int, 2>> runs;  // [first, last] visible entry
  for (int i = 0; i < 256; ++i) {
    if (!(table[std::size_t(i)][3] > 0)) continue;
    if (!runs.empty() && runs.back()[1] == i - 1)
      runs.back()[1] = i;
    else
      runs.push_back({i, i});
  }
  while (runs.size() > 4) {
    std::size_t best = 0;
    for (std::size_t k = 1; k + 1 < runs.size(); ++k)
      if (runs[k + 1][0] - runs[k][1] < runs[best + 1][0] - runs[best][1]) best = k;
    runs[best][1] = runs[best + 1][1];
    runs.erase(runs.begin() + std::ptrdiff_t(best) + 1);
  }
  std::array<std::array<float, 2>, 4> out;
  out.fill({-1.0f, -1.0f});
  for (std::size_t k = 0; k < runs.size(); ++k)
    out[k] = {float(runs[k][0] - 1), float(runs[k][1] == 255 ? 256 : runs[k][1] + 1)};
  return out;
}

namespace {

struct BrickGrid {
  std::array<int, 3> count{0, 0, 0};
  std::vector<float> min, max;
};

/// Min and max over each brick's voxels plus one voxel around (the trilinear footprint of any
/// sample inside the brick's box) of the voxels v (x fastest), as floats through `to_float`
/// (monotone).  Separable: the rows' ranges per brick along x, then those along y, then z, so
/// that each voxel is read about 1.5 times, not (6/4)^3 = 3.4 (a bake rebuilds the grid).
template <class T, class ToFloat>
BrickGrid build_bricks(const std::vector<T>& v, const Index3& n, ToFloat to_float) {
  BrickGrid g;
  for (int a = 0; a < 3; ++a) g.count[a] = int((n[a] + brick_size - 1) / brick_size);
  const std::int64_t c0 = g.count[0], c1 = g.count[1], c2 = g.count[2];
  // Brick b's voxel range along an axis of n voxels: [b * size - 1, (b + 1) * size] clamped.
  auto lo = [](std::int64_t b) { return std::max<std::int64_t>(0, b * brick_size - 1); };
  auto hi = [](std::int64_t b, std::int64_t m) {
    return std::min<std::int64_t>(m - 1, (b + 1) * brick_size);
  };
  const T top = std::numeric_limits<T>::has_infinity ? std::numeric_limits<T>::infinity()
                                                     : std::numeric_limits<T>::max();
  const T bottom = std::numeric_limits<T>::has_infinity ? -std::numeric_limits<T>::infinity()
                                                        : std::numeric_limits<T>::lowest();
  // x: per row (j, k) and brick column bx.
  std::vector<T> xmin(std::size_t(c0 * n[1] * n[2]), top), xmax(xmin.size(), bottom);
  for (std::int64_t r = 0; r < n[1] * n[2]; ++r) {
    const T* row = v.data() + r * n[0];
    for (std::int64_t bx = 0; bx < c0; ++bx) {
      T mn = top, mx = bottom;
      for (std::int64_t i = lo(bx); i <= hi(bx, n[0]); ++i) {
        mn = std::min(mn, row[i]);
        mx = std::max(mx, row[i]);
      }
      xmin[std::size_t(bx + c0 * r)] = mn;
      xmax[std::size_t(bx + c0 * r)] = mx;
    }
  }
  // y: per slice k, brick (bx, by).
  std::vector<T> ymin(std::size_t(c0 * c1 * n[2]), top), ymax(ymin.size(), bottom);
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t by = 0; by < c1; ++by)
      for (std::int64_t j = lo(by); j <= hi(by, n[1]); ++j)
        for (std::int64_t bx = 0; bx < c0; ++bx) {
          const std::size_t from = std::size_t(bx + c0 * (j + n[1] * k));
          const std::size_t to = std::size_t(bx + c0 * (by + c1 * k));
          ymin[to] = std::min(ymin[to], xmin[from]);
          ymax[to] = std::max(ymax[to], xmax[from]);
        }
  // z: the bricks.
  const std::size_t total = std::size_t(c0 * c1 * c2);
  g.min.assign(total, std::numeric_limits<float>::infinity());
  g.max.assign(total, -std::numeric_limits<float>::infinity());
  for (std::int64_t bz = 0; bz < c2; ++bz)
    for (std::int64_t k = lo(bz); k <= hi(bz, n[2]); ++k)
      for (std::int64_t b = 0; b < c0 * c1; ++b) {
        const std::size_t from = std::size_t(b + c0 * c1 * k), to = std::size_t(b + c0 * c1 * bz);
        g.min[to] = std::min(g.min[to], to_float(ymin[from]));
        g.max[to] = std::max(g.max[to], to_float(ymax[from]));
      }
  return g;
}

/// 1 where the transfer function gives some opacity within the brick's [min, max] (the table
/// entries covering it, conservatively).
std::vector<std::uint8_t> brick_occupancy(const BrickGrid& g, const TransferFunction& tf) {
  const std::vector<Rgba> table = tf_table(tf);
  std::vector<int> prefix(257, 0);
  for (int i = 0; i < 256; ++i)
    prefix[std::size_t(i + 1)] = prefix[std::size_t(i)] + (table[std::size_t(i)][3] > 0 ? 1 : 0);
  const float lo = tf.points.empty() ? 0 : tf.points.front().value;
  const float hi = tf.points.empty() ? 1 : tf.points.back().value;
  auto index = [&](float v) {
    return hi > lo ? std::clamp((v - lo) / (hi - lo), 0.0f, 1.0f) * 255.0f
                   : (v >= lo ? 255.0f : 0.0f);
  };
  std::vector<std::uint8_t> occ(g.min.size(), 0);
  for (std::size_t b = 0; b < occ.size(); ++b) {
    const int i0 = int(std::floor(index(g.min[b]))), i1 = int(std::ceil(index(g.max[b])));
    occ[b] = prefix[std::size_t(i1 + 1)] - prefix[std::size_t(i0)] > 0 ? 1 : 0;
  }
  return occ;
}

/// The maximum of `v` over each brick's voxels plus one voxel around (as build_bricks).
std::vector<std::uint16_t> brick_maxima(const std::vector<std::uint16_t>& v, const Index3& n,
                                        const std::array<int, 3>& count) {
  const std::size_t total = std::size_t(count[0]) * std::size_t(count[1]) * std::size_t(count[2]);
  std::vector<std::uint16_t> m(total, 0);
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const std::uint16_t x = v[std::size_t(i + n[0] * (j + n[1] * k))];
        if (x == 0) continue;
        // The bricks whose box grown by a voxel contains voxel (i, j, k).
        const std::int64_t idx[3] = {i, j, k};
        std::int64_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::max<std::int64_t>(0, (idx[a] - 1) / brick_size);
          hi[a] = std::min<std::int64_t>(count[std::size_t(a)] - 1, (idx[a] + 1) / brick_size);
        }
        for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
          for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
            for (std::int64_t b = lo[0]; b <= hi[0]; ++b) {
              std::uint16_t& t = m[std::size_t(b + count[0] * (y + count[1] * z))];
              t = std::max(t, x);
            }
      }
  return m;
}

/// Maximum over the (2r + 1)^3 cube around each voxel (separable, clamped at the border).
std::vector<std::uint16_t> max_filter(const std::vector<std::uint16_t>& in, const Index3& n,
                                      int r) {
  std::vector<std::uint16_t> a = in, b(in.size());
  const std::int64_t stride[3] = {1, n[0], n[0] * n[1]};
  for (int axis = 0; axis < 3; ++axis) {
    for (std::int64_t k = 0; k < n[2]; ++k)
      for (std::int64_t j = 0; j < n[1]; ++j)
        for (std::int64_t i = 0; i < n[0]; ++i) {
          const std::int64_t idx[3] = {i, j, k};
          const std::int64_t at = i + n[0] * (j + n[1] * k);
          std::uint16_t m = 0;
          for (std::int64_t d = std::max<std::int64_t>(0, idx[axis] - r);
               d <= std::min<std::int64_t>(n[axis] - 1, idx[axis] + r); ++d)
            m = std::max(m, a[std::size_t(at + (d - idx[axis]) * stride[axis])]);
          b[std::size_t(at)] = m;
        }
    std::swap(a, b);
  }
  return a;
}

ShaderFeatures features_of(const RenderSettings& s, bool has_uvw) {
  ShaderFeatures f;
  f.illumination = s.illumination.mode == IlluminationMode::volumetric;
  if (!has_uvw) return f;  // without a parametrization the layers cannot apply
  f.uvw = true;
  f.texturing = !s.layers.empty() || s.debug != DebugView::none;
  f.debug = s.debug != DebugView::none;
  for (const auto& L : s.layers) {
    f.color = f.color || (L.effects & effect_bit(Effect::color));
    f.bump = f.bump || (L.effects & effect_bit(Effect::bump));
    f.displacement = f.displacement || (L.effects & effect_bit(Effect::displacement));
    f.tam = f.tam || (L.effects & effect_bit(Effect::tam));
    f.alpha = f.alpha || (L.effects & effect_bit(Effect::alpha));
    f.solid = f.solid || L.solid != SolidKind::none;
    if (L.solid != SolidKind::none) f.solid_kinds |= 1u << unsigned(L.solid);
    f.detail = f.detail || L.detail_texture >= 0;
    f.paint = f.paint || L.paint >= 0;
  }
  f.displaced_only = f.displacement && s.layers.size() == 1;
  return f;
}

void set_sampling(GLuint tex, GLint filter, GLint wrap) {
  glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, filter);
  glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER,
                      filter == GL_LINEAR_MIPMAP_LINEAR ? GL_LINEAR : filter);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_S, wrap);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_T, wrap);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_R, wrap);
}

/// The voxels' central differences of the quantized volume (clamped at the border, as the
/// volume texture's addressing is), in units of the value span, as a 16-bit signed normalized
/// RGBA texture filtered trilinearly: the shader's gradient in one fetch instead of six.  The
/// difference of two 16-bit texels needs 17 bits; the 16-bit store halves its resolution, far
/// below what shading can show.
gl::Texture gradient_texture(const std::vector<std::uint16_t>& q, const Index3& n) {
  // round(d / 65535 * 32767), half away from zero as lround, by a truncating cast that
  // vectorizes (lround is a library call); no d gives a tie, and double's rounding is far below
  // the 1/131070 that separates d / 65535 * 32767 from one.  Row by row, so that the loops
  // vectorize (a bake rebuilds this texture).
  auto snorm = [](int d) {
    const double x = double(d) * (32767.0 / 65535.0);
    return std::int16_t(x + (x >= 0 ? 0.5 : -0.5));
  };
  std::vector<std::int16_t> g(q.size() * 4, 0);
  const std::int64_t nx = n[0];
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j) {
      const std::int64_t at = nx * (j + n[1] * k);
      const std::uint16_t* row = q.data() + at;
      // The neighbours along y and z, clamped at the border as the texture's addressing is.
      const std::uint16_t* ym = q.data() + nx * (std::max<std::int64_t>(j - 1, 0) + n[1] * k);
      const std::uint16_t* yp =
          q.data() + nx * (std::min<std::int64_t>(j + 1, n[1] - 1) + n[1] * k);
      const std::uint16_t* zm = q.data() + nx * (j + n[1] * std::max<std::int64_t>(k - 1, 0));
      const std::uint16_t* zp =
          q.data() + nx * (j + n[1] * std::min<std::int64_t>(k + 1, n[2] - 1));
      std::int16_t* out = g.data() + at * 4;
      for (std::int64_t i = 0; i < nx; ++i) {
        const std::int64_t l = std::max<std::int64_t>(i - 1, 0), r = std::min(i + 1, nx - 1);
        out[4 * i] = snorm(int(row[r]) - int(row[l]));
        out[4 * i + 1] = snorm(int(yp[i]) - int(ym[i]));
        out[4 * i + 2] = snorm(int(zp[i]) - int(zm[i]));
      }
    }
  gl::Texture t = gl::make_texture(GL_TEXTURE_3D);
  glTextureStorage3D(t.id(), 1, GL_RGBA16_SNORM, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(t.id(), 0, 0, 0, 0, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]), GL_RGBA,
                      GL_SHORT, g.data());
  set_sampling(t.id(), GL_LINEAR, GL_CLAMP_TO_EDGE);
  gl::check("gradient volume upload");
  return t;
}

gl::Texture make_array(const std::vector<const Image*>& images, int size) {
  gl::Texture t = gl::make_texture(GL_TEXTURE_2D_ARRAY);
  const int levels = 1 + int(std::floor(std::log2(double(size))));
  glTextureStorage3D(t.id(), levels, GL_RGBA8, size, size, GLsizei(images.size()));
  for (std::size_t i = 0; i < images.size(); ++i) {
    const Image img = resize(*images[i], size, size);
    glTextureSubImage3D(t.id(), 0, 0, 0, GLint(i), size, size, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                        img.rgba.data());
  }
  glGenerateTextureMipmap(t.id());
  set_sampling(t.id(), GL_LINEAR_MIPMAP_LINEAR, GL_REPEAT);
  gl::check("texture array upload");
  return t;
}

/// The bump effect's height gradient (effect_bump.glsl): per texel the central differences of the
/// texture's luminance along x and y (wrapping, as the layers repeat), times 2 so that they fill
/// the 16-bit signed normalized range, mipmapped like the colour array.  One filtered fetch then
/// gives what four height fetches gave: the central difference of the bilinear height one texel
/// apart is the bilinear interpolation of the texels' central differences.
gl::Texture make_height_gradients(const std::vector<const Image*>& images, int size) {
  gl::Texture t = gl::make_texture(GL_TEXTURE_2D_ARRAY);
  const int levels = 1 + int(std::floor(std::log2(double(size))));
  glTextureStorage3D(t.id(), levels, GL_RG16_SNORM, size, size, GLsizei(images.size()));
  std::vector<float> lum(std::size_t(size) * std::size_t(size));
  std::vector<std::int16_t> g(lum.size() * 2);
  for (std::size_t i = 0; i < images.size(); ++i) {
    const Image img = resize(*images[i], size, size);
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const std::uint8_t* p = img.at(x, y);
        lum[std::size_t(y * size + x)] = (0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2]) / 255.0f;
      }
    auto h = [&](int x, int y) {
      return lum[std::size_t(((y + size) % size) * size + (x + size) % size)];
    };
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const std::size_t at = std::size_t(y * size + x) * 2;
        g[at] = std::int16_t(std::lround((h(x + 1, y) - h(x - 1, y)) * 32767.0f));
        g[at + 1] = std::int16_t(std::lround((h(x, y + 1) - h(x, y - 1)) * 32767.0f));
      }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(t.id(), 0, 0, 0, GLint(i), size, size, 1, GL_RG, GL_SHORT, g.data());
  }
  glGenerateTextureMipmap(t.id());
  set_sampling(t.id(), GL_LINEAR_MIPMAP_LINEAR, GL_REPEAT);
  gl::check("height gradient upload");
  return t;
}

/// A wrapping n^3 16-bit R texture, filtered trilinearly (the solid textures' noise).
gl::Texture noise_texture(const std::vector<std::uint16_t>& v, int n, const char* what) {
  gl::Texture t = gl::make_texture(GL_TEXTURE_3D);
  glTextureStorage3D(t.id(), 1, GL_R16, n, n, n);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(t.id(), 0, 0, 0, 0, n, n, n, GL_RED, GL_UNSIGNED_SHORT, v.data());
  set_sampling(t.id(), GL_LINEAR, GL_REPEAT);
  gl::check(what);
  return t;
}

/// Texture layer `i`'s uniforms (common.glsl's u_layer_* arrays) in `prog`; the ray caster's and
/// the displacement bake's (a uniform a program does not use has location -1, which GL ignores).
void set_layer_uniforms(GLuint prog, std::size_t i, const TextureLayer& l, float maxdim) {
  auto at = [&](const char* name) {
    return glGetUniformLocation(prog, (std::string(name) + "[" + std::to_string(i) + "]").c_str());
  };
  const float rot = l.rotation_deg * float(std::numbers::pi / 180);
  glUniform4f(at("u_layer_range"), l.value_lo, l.value_hi, l.w_lo, l.w_hi);
  glUniform4i(at("u_layer_tex"), l.texture, GLint(l.effects), l.w_layers, l.detail_texture);
  glUniform4f(at("u_layer_xform"), l.scale_u, l.scale_v, std::cos(rot), std::sin(rot));
  glUniform4f(at("u_layer_xform2"), l.offset_u, l.offset_v, l.repeat ? 1.0f : 0.0f,
              float(std::max(l.w_textures, 1)));
  glUniform4f(at("u_layer_fx"), l.bump_strength, l.displacement / maxdim, l.alpha_strength, 0.0f);
  glUniform4f(at("u_layer_detail"), l.detail_scale, l.detail_strength, 0.0f, 0.0f);
  glUniform4f(at("u_layer_solid"), float(int(l.solid)), l.solid_scale, l.solid_w0, l.solid_w1);
  glUniform1i(at("u_layer_paint"), l.paint);
}

}  // namespace

struct Renderer::Impl {
  gl::Context* ctx = nullptr;
  Index3 dims{0, 0, 0};
  Vec3f extent{1, 1, 1};
  gl::Texture volume, tf, bricks, uvw, textures, tam;
  gl::Texture height_gradients;  // the bump effect's (make_height_gradients)
  gl::Texture paint;             // paint overlays (paint.h), a 1-texel stand-in until set_paint
  std::array<int, 4> region{0, 0, 0, 0};  // x, y (GL rows), w, h of the picking pass; w 0: all
  std::size_t band_pixels = std::size_t(1) << 21;  // larger frames are drawn in bands of rows
  float value_min = 0, value_span = 1;             // the R16 volume texture stores (v - min) / span
  std::vector<std::uint16_t> quantized;            // the volume texture's texels
  gl::Texture dilated;     // max over a (2r+1)^3 cube: displacement's candidates
  gl::Texture gradient;    // voxel central differences (sampling.glsl)
  gl::Texture noise, fbm;  // the solid textures' noise lattice and baked fbm, made when first used
  int dilated_radius = -1;
  std::vector<float> texture_relief;     // per texture, max |2 luminance - 1| (update_dilated)
  std::vector<std::uint16_t> uvw_valid;  // 1 where the uvw volume is valid (update_dilated)
  Geometry geom;                         // the volume's grid
  Geometry uvw_geom;                     // the uvw volume's grid: the same, or over the same box
  bool has_uvw() const { return !uvw_valid.empty(); }  // set_uvw for the current volume
  float tex_size = 1, tam_size = 1;
  BrickGrid grid;
  TransferFunction bricks_tf;  // the transfer function the occupancy was built for
  bool bricks_dilated = false, bricks_valid = false;
  float bricks_displaced_lo = 0;  // the displaced layer's lower value the occupancy was built for
  int bricks_radius = -1;
  std::vector<std::uint16_t> dilated_brick_max;  // brick_maxima of the dilated volume
  int bricks_source = -1;  // 0: the volume's grid built them, else that bake's generation
  /// The displaced volume of DisplacementMode::baked (update_baked): what the frames sample
  /// instead of the volume while the scene's displacement is baked.
  struct Baked {
    gl::Texture volume, gradient;
    BrickGrid grid;
    std::vector<std::uint16_t> quantized;
    std::vector<double> key;  // what displace() read (bake_key)
    int generation = 0;       // bakes so far: tells the bricks and the light volume apart
    gl::Texture reach;        // valid_within_reach as R16UI: the voxels a bake must displace
    int reach_grids = -1;     // the grids_generation `reach` was made for
  } baked;
  gl::Program bake_program;   // update_baked's, linked when first needed
  int inputs_generation = 0;  // set_volume, set_uvw, set_textures: a bake is out of date
  int grids_generation = 0;   // set_volume, set_uvw: the reach texture is out of date
  int light_source = 0;       // the volume (0) or the bake (its generation) the light saw
  std::vector<std::pair<ShaderFeatures, gl::Program>> programs;
  gl::Framebuffer fbo;
  gl::Texture color_rt, hit_rt, layer_rt;
  int fbo_w = 0, fbo_h = 0;
  gl::VertexArray vao;
  std::optional<EntryPass> entry;  // proxy-geometry ray starts (entry_pass.h)
  LightVolumeCache light;  // volumetric illumination, recomputed only when its inputs change

  GLuint program_for(const ShaderFeatures& f) {
    for (auto& [k, p] : programs)
      if (k == f) return p.id();
    const ShaderSources src = assemble_raycaster(f);
    programs.emplace_back(f, gl::link_program("raycaster", src.vertex, src.fragment));
    return programs.back().second.id();
  }

  void ensure_targets(int w, int h) {
    if (fbo && w == fbo_w && h == fbo_h) return;
    color_rt = gl::make_texture(GL_TEXTURE_2D);
    glTextureStorage2D(color_rt.id(), 1, GL_RGBA8, w, h);
    hit_rt = gl::make_texture(GL_TEXTURE_2D);
    glTextureStorage2D(hit_rt.id(), 1, GL_RGBA32F, w, h);
    GLuint id = 0;
    glCreateFramebuffers(1, &id);
    fbo = gl::Framebuffer(id);
    glNamedFramebufferTexture(id, GL_COLOR_ATTACHMENT0, color_rt.id(), 0);
    glNamedFramebufferTexture(id, GL_COLOR_ATTACHMENT1, hit_rt.id(), 0);
    layer_rt = gl::make_texture(GL_TEXTURE_2D);
    glTextureStorage2D(layer_rt.id(), 1, GL_R32F, w, h);
    glNamedFramebufferTexture(id, GL_COLOR_ATTACHMENT2, layer_rt.id(), 0);
    const GLenum bufs[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glNamedFramebufferDrawBuffers(id, 3, bufs);
    if (glCheckNamedFramebufferStatus(id, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("framebuffer incomplete");
    fbo_w = w;
    fbo_h = h;
    gl::check("framebuffer");
  }

  /// The volume's maximum within the largest displacement (+1 voxel for the trilinear footprint):
  /// a transparent sample whose neighbourhood maximum is below the displaced layer's range cannot
  /// be displaced into it, so the sample loop need not shade it.  Zero where no valid uvw voxel
  /// is within reach (valid_within_reach; on equal grids the 3x3x3 neighbourhood): a sample
  /// there has no valid corner, so displace()
  /// leaves it alone (the cells with a valid corner keep all 8 corners' maxima).  Without this,
  /// the air around the outer surface was shaded to no effect (3.4x the displaced frame's time
  /// on the cranium).
  void update_dilated(const RenderSettings& s) {
    // The largest shift: the displacement times the largest |2 luminance - 1| of the textures
    // the layer can show (mip levels average, so they stay within it).
    float d = 0;
    for (const auto& L : s.layers) {
      if (!(L.effects & effect_bit(Effect::displacement))) continue;
      float h = 0;
      for (int t = L.texture; t < L.texture + std::max(L.w_textures, 1); ++t)
        h = std::max(h, t >= 0 && std::size_t(t) < texture_relief.size()
                            ? texture_relief[std::size_t(t)]
                            : 1.0f);
      d = std::max(d, std::abs(L.displacement) * h);
    }
    const int r = int(std::ceil(d)) + 1;
    if (r == dilated_radius) return;
    std::vector<std::uint16_t> mx = max_filter(quantized, dims, r);
    if (!uvw_valid.empty()) {
      const std::vector<std::uint16_t> near = valid_within_reach(uvw_valid, uvw_geom.dims, dims);
      for (std::size_t i = 0; i < mx.size(); ++i)
        if (near[i] == 0) mx[i] = 0;
    }
    // Interleaved with the volume itself, so that the sample loop fetches both at once.
    std::vector<std::uint16_t> rg(mx.size() * 2);
    for (std::size_t i = 0; i < mx.size(); ++i) {
      rg[2 * i] = quantized[i];
      rg[2 * i + 1] = mx[i];
    }
    dilated = gl::make_texture(GL_TEXTURE_3D);
    glTextureStorage3D(dilated.id(), 1, GL_RG16, GLsizei(dims[0]), GLsizei(dims[1]),
                       GLsizei(dims[2]));
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(dilated.id(), 0, 0, 0, 0, GLsizei(dims[0]), GLsizei(dims[1]),
                        GLsizei(dims[2]), GL_RG, GL_UNSIGNED_SHORT, rg.data());
    set_sampling(dilated.id(), GL_LINEAR, GL_CLAMP_TO_EDGE);
    gl::check("dilated volume upload");
    dilated_brick_max = brick_maxima(mx, dims, grid.count);
    dilated_radius = r;
  }

  /// With displacement, a brick is also occupied where the dilated volume (update_dilated, run
  /// first) reaches the displaced layer's range: exactly the bricks that can hold the sample
  /// loop's displacement candidates (before: every brick next to a visible one).
  void update_bricks(const RenderSettings& s, bool dilate, const BrickGrid& from, int source) {
    float displaced_lo = 0;
    for (auto L = s.layers.rbegin(); L != s.layers.rend(); ++L)  // the first, as the shader's
      if (L->effects & effect_bit(Effect::displacement)) displaced_lo = L->value_lo;
    auto same_tf = [&] {
      if (bricks_tf.points.size() != s.tf.points.size()) return false;
      for (std::size_t i = 0; i < s.tf.points.size(); ++i)
        if (bricks_tf.points[i].value != s.tf.points[i].value ||
            bricks_tf.points[i].rgba != s.tf.points[i].rgba)
          return false;
      return true;
    };
    if (bricks_valid && dilate == bricks_dilated && source == bricks_source && same_tf() &&
        (!dilate || (displaced_lo == bricks_displaced_lo && dilated_radius == bricks_radius)))
      return;
    std::vector<std::uint8_t> occ = brick_occupancy(from, s.tf);
    if (dilate) {
      // The shader compares min + span * texel / 65535 with the layer's lower value; a little
      // slack against rounding only adds bricks.
      const double q = (double(displaced_lo) - value_min) / value_span * 65535.0 - 1.0;
      for (std::size_t b = 0; b < occ.size(); ++b)
        if (double(dilated_brick_max[b]) >= q) occ[b] = 1;
    }
    bricks = gl::make_texture(GL_TEXTURE_3D);
    glTextureStorage3D(bricks.id(), 1, GL_R8UI, grid.count[0], grid.count[1], grid.count[2]);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(bricks.id(), 0, 0, 0, 0, grid.count[0], grid.count[1], grid.count[2],
                        GL_RED_INTEGER, GL_UNSIGNED_BYTE, occ.data());
    set_sampling(bricks.id(), GL_NEAREST, GL_CLAMP_TO_EDGE);
    gl::check("brick grid upload");
    if (!entry) entry.emplace();
    entry->set_faces(brick_boundary_faces(occ, grid.count, brick_size, dims, extent));
    bricks_tf = s.tf;
    bricks_dilated = dilate;
    bricks_displaced_lo = displaced_lo;
    bricks_radius = dilated_radius;
    bricks_source = source;
    bricks_valid = true;
  }

  /// What displace() reads of the scene for the first displaced layer `L`, and the inputs'
  /// generation: a bake is current while this is the same.
  std::vector<double> bake_key(const RenderSettings& s, const TextureLayer& L) const {
    return {double(inputs_generation),
            L.value_lo,
            L.value_hi,
            L.w_lo,
            L.w_hi,
            double(L.texture),
            double(L.w_textures),
            L.scale_u,
            L.scale_v,
            L.rotation_deg,
            L.offset_u,
            L.offset_v,
            L.repeat ? 1.0 : 0.0,
            L.displacement,
            double(int(s.filter)),
            s.filter == UvwFilter::seam_aware ? s.seam_tau : 0.0};
  }

  /// DisplacementMode::baked: the displaced volume, displace() (effect_displacement.glsl) once
  /// per voxel on the GPU into an R16 texture of the volume's quantization, read back for its
  /// gradient texture and min-max bricks (as set_volume builds them).  The height texture is
  /// filtered to a voxel's footprint: layer_coords' orthographic pixel is set to a voxel.
  /// Returns the milliseconds spent, 0 when the bake was current.
  double update_baked(const RenderSettings& s) {
    const TextureLayer* layer = nullptr;
    for (const auto& L : s.layers)
      if (!layer && (L.effects & effect_bit(Effect::displacement))) layer = &L;
    if (!layer) return 0;
    std::vector<double> key = bake_key(s, *layer);
    if (key == baked.key && baked.volume) return 0;
    const auto t0 = std::chrono::steady_clock::now();
    if (!bake_program) {
      const ShaderSources src = assemble_displacement_bake();
      bake_program = gl::link_program("displacement bake", src.vertex, src.fragment);
    }
    const GLuint prog = bake_program.id();
    glUseProgram(prog);
    auto loc = [&](const char* name) { return glGetUniformLocation(prog, name); };
    const Index3& n = dims;
    const Index3& nu = uvw_geom.dims;
    const auto maxdim = float(std::max({n[0], n[1], n[2]}));
    float voxel = 0;
    for (int a = 0; a < 3; ++a) voxel = std::max(voxel, extent[std::size_t(a)] / float(n[a]));
    glUniform3i(loc("u_dims"), GLint(n[0]), GLint(n[1]), GLint(n[2]));
    glUniform3i(loc("u_uvw_dims"), GLint(nu[0]), GLint(nu[1]), GLint(nu[2]));
    glUniform3fv(loc("u_extent"), 1, extent.data());
    glUniform2f(loc("u_value_map"), value_min, value_span);
    glUniform1i(loc("u_filter"), s.filter == UvwFilter::seam_aware ? 0 : 1);
    glUniform1f(loc("u_tau"), s.seam_tau);
    glUniform1f(loc("u_tex_size"), tex_size);
    // layer_coords' footprint 2 u_ortho_half / u_viewport.y: one voxel.
    glUniform1i(loc("u_ortho"), 1);
    glUniform2f(loc("u_viewport"), float(n[0]), float(n[1]));
    glUniform1f(loc("u_ortho_half"), 0.5f * voxel * float(n[1]));
    glUniform1i(loc("u_layer_count"), 1);
    set_layer_uniforms(prog, 0, *layer, maxdim);
    // Voxels with no valid uvw cell around them keep their value without the nine lookups
    // (on llvmpipe the pass took about as long without this: the lanes of a group wait for the
    // slowest; a GPU's wider scheduling may gain more).
    if (baked.reach_grids != grids_generation) {
      const std::vector<std::uint16_t> near = valid_within_reach(uvw_valid, nu, n);
      baked.reach = gl::make_texture(GL_TEXTURE_3D);
      glTextureStorage3D(baked.reach.id(), 1, GL_R16UI, GLsizei(n[0]), GLsizei(n[1]),
                         GLsizei(n[2]));
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTextureSubImage3D(baked.reach.id(), 0, 0, 0, 0, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]),
                          GL_RED_INTEGER, GL_UNSIGNED_SHORT, near.data());
      set_sampling(baked.reach.id(), GL_NEAREST, GL_CLAMP_TO_EDGE);
      baked.reach_grids = grids_generation;
    }
    glBindTextureUnit(0, volume.id());
    glBindTextureUnit(3, uvw.id());
    glBindTextureUnit(4, textures.id());
    glBindTextureUnit(13, baked.reach.id());
    gl::Texture target = gl::make_texture(GL_TEXTURE_3D);
    glTextureStorage3D(target.id(), 1, GL_R16, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]));
    set_sampling(target.id(), GL_LINEAR, GL_CLAMP_TO_EDGE);
    GLuint fb = 0;
    glCreateFramebuffers(1, &fb);
    const gl::Framebuffer slices(fb);
    glNamedFramebufferDrawBuffer(fb, GL_COLOR_ATTACHMENT0);
    glBindFramebuffer(GL_FRAMEBUFFER, fb);
    glViewport(0, 0, GLsizei(n[0]), GLsizei(n[1]));
    glBindVertexArray(vao.id());
    const GLint slice = loc("u_bake_slice");
    for (std::int64_t z = 0; z < n[2]; ++z) {
      glNamedFramebufferTextureLayer(fb, GL_COLOR_ATTACHMENT0, target.id(), 0, GLint(z));
      if (z == 0 && glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw std::runtime_error("displacement bake: framebuffer incomplete");
      glUniform1i(slice, GLint(z));
      glDrawArrays(GL_TRIANGLES, 0, 3);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    std::vector<std::uint16_t> q(quantized.size());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glGetTextureImage(target.id(), 0, GL_RED, GL_UNSIGNED_SHORT,
                      GLsizei(q.size() * sizeof(std::uint16_t)), q.data());
    gl::check("displacement bake");
    baked.gradient = gradient_texture(q, n);
    const float lo = value_min, step = value_span / 65535.0f;
    baked.grid = build_bricks(q, n, [&](std::uint16_t x) { return lo + step * float(x); });
    baked.quantized = std::move(q);
    baked.volume = std::move(target);
    baked.key = std::move(key);
    ++baked.generation;
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  impl_->ctx = &gl::Context::shared();
  impl_->ctx->make_current();
  GLuint vao = 0;
  glCreateVertexArrays(1, &vao);
  impl_->vao = gl::VertexArray(vao);
  // 1-texel stand-ins, so that every sampler of the program is complete before uploads.
  const Image white{1, 1, {255, 255, 255, 255}};
  impl_->textures = make_array({&white}, 1);
  impl_->height_gradients = make_height_gradients({&white}, 1);
  impl_->tam = make_array({&white, &white, &white, &white, &white, &white}, 1);
  impl_->paint = make_array({&white}, 1);
  impl_->uvw = gl::make_texture(GL_TEXTURE_3D);
  const std::uint32_t zero[4] = {0, 0, 0, 0};
  glTextureStorage3D(impl_->uvw.id(), 1, GL_RGBA32UI, 1, 1, 1);
  glTextureSubImage3D(impl_->uvw.id(), 0, 0, 0, 0, 1, 1, 1, GL_RGBA_INTEGER, GL_UNSIGNED_INT, zero);
  set_sampling(impl_->uvw.id(), GL_NEAREST, GL_CLAMP_TO_EDGE);
  impl_->tf = gl::make_texture(GL_TEXTURE_1D);
  glTextureStorage1D(impl_->tf.id(), 1, GL_RGBA16, 256);
  set_sampling(impl_->tf.id(), GL_LINEAR, GL_CLAMP_TO_EDGE);
  gl::check("renderer setup");
}

Renderer::~Renderer() = default;

int Renderer::light_volume_updates() const { return impl_->light.updates(); }

void Renderer::set_band_pixels(std::size_t pixels) {
  impl_->band_pixels = std::max<std::size_t>(1, pixels);
}

namespace {

/// A 3D texture of x * y * z texels must fit this GL's limit (GL_MAX_3D_TEXTURE_SIZE: 2048 and
/// more on current GPUs and llvmpipe); `what` names the input in the error.
void check_3d_texture_size(const char* what, std::int64_t x, std::int64_t y, std::int64_t z) {
  GLint max = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max);
  if (x > max || y > max || z > max)
    throw InputError(what, std::to_string(x) + "x" + std::to_string(y) + "x" + std::to_string(z) +
                               " texels exceed this OpenGL's 3D texture limit of " +
                               std::to_string(max));
}

}  // namespace

void Renderer::set_volume(const Grid<float>& v) {
  require_voxel_count(v.dims(), v.size(), "volume");
  impl_->ctx->make_current();
  const Index3& n = v.dims();
  check_3d_texture_size("volume", n[0], n[1], n[2]);
  // A uvw volume over another box no longer matches (set_uvw's check).
  if (impl_->has_uvw() && impl_->uvw_geom.dims != n && !same_box(impl_->uvw_geom, v.geom))
    impl_->uvw_valid.clear();
  impl_->dims = n;
  impl_->geom = v.geom;
  impl_->extent = model_extent(v.geom);
  // 16-bit normalized, not R32F: llvmpipe filters 32-bit float textures on a slow path (about
  // 4x slower per fetch here), and 1/65535 of the range is below any CT's precision.
  const auto [mn, mx] = std::minmax_element(v.data.begin(), v.data.end());
  impl_->value_min = v.data.empty() ? 0.0f : *mn;
  impl_->value_span = v.data.empty() || *mx <= *mn ? 1.0f : *mx - *mn;
  std::vector<std::uint16_t>& q = impl_->quantized;
  q.resize(v.data.size());
  for (std::size_t i = 0; i < q.size(); ++i)
    q[i] =
        std::uint16_t(std::lround((v.data[i] - impl_->value_min) / impl_->value_span * 65535.0f));
  impl_->volume = gl::make_texture(GL_TEXTURE_3D);
  glTextureStorage3D(impl_->volume.id(), 1, GL_R16, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(impl_->volume.id(), 0, 0, 0, 0, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]),
                      GL_RED, GL_UNSIGNED_SHORT, q.data());
  set_sampling(impl_->volume.id(), GL_LINEAR, GL_CLAMP_TO_EDGE);
  gl::check("volume upload");
  impl_->gradient = gradient_texture(q, n);
  impl_->grid = build_bricks(v.data, n, [](float x) { return x; });
  ++impl_->inputs_generation;
  ++impl_->grids_generation;
  impl_->dilated_radius = -1;
  impl_->bricks_valid = false;
  impl_->light.invalidate();
}

void Renderer::set_uvw(const UvwVolume& uvw) {
  // The same grid, or another over the same box (strata parametrize --downsample): a point has
  // the same texture coordinate in both, so the lookup only needs the uvw grid's dims.
  if (uvw.geom.dims != impl_->dims && !same_box(uvw.geom, impl_->geom))
    throw InputError("uvw", "a grid of " + dims_text(uvw.geom.dims) +
                                " voxels over another box than the volume's " +
                                dims_text(impl_->dims));
  impl_->ctx->make_current();
  const Index3& n = uvw.geom.dims;
  // 16-bit normalized like the volume (u, v, w are in [0, 1]; 1/65535 of the texture's period
  // is far below a texel), and in x-neighbour pairs: texel (x, y, z) of an (n0 + 1) x n1 x n2
  // RGBA32UI texture holds voxels clamp(x - 1) and clamp(x) of row (y, z), (u | v << 16,
  // w | valid << 16) each, so that the seam-aware lookup (sampling.glsl) gets its 8 corners in
  // 4 fetches.  Twice the bytes of one RGBA16 copy; on llvmpipe the fetches, not the bytes, cost
  // (leaving out 7 of the 8 fetches, a wrong picture, saved 0.12 of a plain cranium frame).
  auto unorm = [](float x) {
    return std::uint32_t(std::lround(std::clamp(x, 0.0f, 1.0f) * 65535.0f));
  };
  const std::size_t row = std::size_t(n[0]) + 1;
  check_3d_texture_size("uvw", std::int64_t(row), n[1], n[2]);
  std::vector<std::uint32_t> q(row * std::size_t(n[1]) * std::size_t(n[2]) * 4);
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::size_t x = 0; x < row; ++x) {
        std::uint32_t* t =
            &q[((std::size_t(k) * std::size_t(n[1]) + std::size_t(j)) * row + x) * 4];
        for (int side = 0; side < 2; ++side) {
          const std::int64_t i = std::clamp<std::int64_t>(std::int64_t(x) - 1 + side, 0, n[0] - 1);
          const auto& c = uvw.data[std::size_t(i + n[0] * (j + n[1] * k))];
          t[2 * side] = unorm(c[0]) | unorm(c[1]) << 16;
          t[2 * side + 1] = unorm(c[2]) | unorm(c[3]) << 16;
        }
      }
  impl_->uvw = gl::make_texture(GL_TEXTURE_3D);
  glTextureStorage3D(impl_->uvw.id(), 1, GL_RGBA32UI, GLsizei(row), GLsizei(n[1]), GLsizei(n[2]));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(impl_->uvw.id(), 0, 0, 0, 0, GLsizei(row), GLsizei(n[1]), GLsizei(n[2]),
                      GL_RGBA_INTEGER, GL_UNSIGNED_INT, q.data());
  set_sampling(impl_->uvw.id(), GL_NEAREST, GL_CLAMP_TO_EDGE);
  gl::check("uvw upload");
  impl_->uvw_valid.assign(uvw.data.size(), 0);
  for (std::size_t i = 0; i < uvw.data.size(); ++i)
    impl_->uvw_valid[i] = uvw.data[i][3] > 0.5f ? 1 : 0;
  // A uvw of the volume's dims is taken as on the volume's grid, whatever geometry it carries.
  impl_->uvw_geom = uvw.geom.dims == impl_->dims ? impl_->geom : uvw.geom;
  ++impl_->inputs_generation;
  ++impl_->grids_generation;
  impl_->dilated_radius = -1;
}

void Renderer::set_textures(const std::vector<Image>& images, int texture_size) {
  if (images.empty()) return;
  impl_->ctx->make_current();
  std::vector<const Image*> p;
  for (const auto& i : images) p.push_back(&i);
  impl_->textures = make_array(p, texture_size);
  impl_->texture_relief.clear();
  for (const Image* i : p) {
    float h = 0;
    for (std::size_t k = 0; k + 3 < i->rgba.size(); k += 4) {
      const float l =
          (0.299f * i->rgba[k] + 0.587f * i->rgba[k + 1] + 0.114f * i->rgba[k + 2]) / 255.0f;
      h = std::max(h, std::abs(2.0f * l - 1.0f));
    }
    impl_->texture_relief.push_back(h);
  }
  impl_->dilated_radius = -1;
  ++impl_->inputs_generation;
  impl_->height_gradients = make_height_gradients(p, texture_size);
  impl_->tex_size = float(texture_size);
}

void Renderer::set_tam(const std::array<Image, 6>& tones) {
  impl_->ctx->make_current();
  std::vector<const Image*> p;
  for (const auto& i : tones) p.push_back(&i);
  impl_->tam = make_array(p, tones[0].width);
  impl_->tam_size = float(tones[0].width);
}

void Renderer::set_paint(const std::vector<Image>& images, int size) {
  if (images.empty()) return;
  impl_->ctx->make_current();
  gl::Texture t = gl::make_texture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(t.id(), 1, GL_RGBA8, size, size, GLsizei(images.size()));
  for (std::size_t i = 0; i < images.size(); ++i) {
    if (images[i].width != size || images[i].height != size)
      throw std::logic_error("Renderer::set_paint: image size differs from the array's");
    glTextureSubImage3D(t.id(), 0, 0, 0, GLint(i), size, size, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                        images[i].rgba.data());
  }
  // Paint is looked up at the layer's <u,v> in [0, 1]: clamp, no wrap across the cut's edges.
  set_sampling(t.id(), GL_LINEAR, GL_CLAMP_TO_EDGE);
  gl::check("paint array upload");
  impl_->paint = std::move(t);
}

Pick pick_at(const Frame& f, int x, int y) {
  Pick p;
  if (x < 0 || y < 0 || x >= f.first_hit.width || y >= f.first_hit.height) return p;
  const float* h = f.first_hit.at(x, y);
  p.hit = h[3] > 0.5f;
  p.uvw = {h[0], h[1], h[2]};
  if (!f.hit_layer.empty())
    p.layer = f.hit_layer[std::size_t(y) * std::size_t(f.first_hit.width) + std::size_t(x)];
  return p;
}

Pick Renderer::pick(const RenderSettings& s, int x, int y) {
  if (x < 0 || y < 0 || x >= s.width || y >= s.height) return {};
  impl_->region = {x, s.height - 1 - y, 1, 1};
  Frame f;
  try {
    f = render(s);
  } catch (...) {
    impl_->region = {0, 0, 0, 0};
    throw;
  }
  impl_->region = {0, 0, 0, 0};
  return pick_at(f, x, y);
}

namespace {

/// What the shader would read out of range or order without complaint: a texture index past
/// the textures set (with a layer's w_textures), a detail texture likewise, keypoints out of
/// order (tf_table's interpolation assumes them sorted).
void check_settings(const RenderSettings& s, std::size_t textures) {
  for (std::size_t k = 1; k < s.tf.points.size(); ++k)
    if (s.tf.points[k].value < s.tf.points[k - 1].value)
      throw InputError("transfer_function", "keypoints must be sorted by value (point " +
                                                std::to_string(k) + " comes before point " +
                                                std::to_string(k - 1) + ")");
  if (textures == 0) return;  // nothing set: the texture effects sample a blank array
  for (std::size_t i = 0; i < s.layers.size(); ++i) {
    const TextureLayer& L = s.layers[i];
    const std::string key = "texture_layers[" + std::to_string(i) + "]";
    const long last = long(L.texture) + std::max(L.w_textures, 1) - 1;
    if (L.texture < 0 || last >= long(textures))
      throw InputError(key + ".texture",
                       "texture " + std::to_string(L.texture) +
                           (L.w_textures > 1 ? " to " + std::to_string(last) : std::string()) +
                           ", but " + std::to_string(textures) +
                           (textures == 1 ? " texture is" : " textures are") + " set");
    if (L.detail_texture >= long(textures))
      throw InputError(key + ".detail_texture",
                       "texture " + std::to_string(L.detail_texture) + ", but " +
                           std::to_string(textures) +
                           (textures == 1 ? " texture is" : " textures are") + " set");
  }
}

}  // namespace

Frame Renderer::render(const RenderSettings& s, bool picking, const ProgressFn& progress) {
  Impl& m = *impl_;
  if (!m.volume) throw std::logic_error("Renderer::render before set_volume");
  if (s.width < 1 || s.height < 1 || s.width > 8192 || s.height > 8192)
    throw InputError("size", std::to_string(s.width) + "x" + std::to_string(s.height) +
                                 " is outside 1x1 .. 8192x8192");
  if (s.layers.size() > std::size_t(max_layers))
    throw InputError("texture_layers", "at most " + std::to_string(max_layers) + " layers");
  check_settings(s, m.texture_relief.size());
  m.ctx->make_current();
  ShaderFeatures features = features_of(s, m.has_uvw());
  features.picking = picking;
  // Baked displacement: the frame samples the displaced volume and compiles no displacement.
  const bool baked = features.displacement && s.displacement_mode == DisplacementMode::baked;
  if (baked) features.displacement = features.displaced_only = false;
  const GLuint prog = m.program_for(features);
  m.ensure_targets(s.width, s.height);
  if (features.displacement) m.update_dilated(s);
  if (features.solid && !m.noise) {  // once, before the frame's clock starts
    m.noise = noise_texture(noise_lattice_texels(), noise_lattice_size, "noise lattice upload");
    m.fbm = noise_texture(fbm_texels(), fbm_texture_size, "fbm texture upload");
  }
  const double bake_ms = baked ? m.update_baked(s) : 0.0;
  const int source = baked ? m.baked.generation : 0;
  const BrickGrid& grid = baked ? m.baked.grid : m.grid;
  const std::vector<std::uint16_t>& quantized = baked ? m.baked.quantized : m.quantized;
  const GLuint volume_tex = baked ? m.baked.volume.id() : m.volume.id();
  const GLuint gradient_tex = baked ? m.baked.gradient.id() : m.gradient.id();
  m.update_bricks(s, features.displacement, grid, source);
  if (source != m.light_source) {
    m.light.invalidate();
    m.light_source = source;
  }
  double light_ms = 0;
  if (s.illumination.mode == IlluminationMode::volumetric)
    light_ms = m.light.update({quantized, m.dims, m.extent, m.value_min, m.value_span}, s.tf,
                              s.illumination);
  const std::vector<Rgba> table = tf_table(s.tf);
  glTextureSubImage1D(m.tf.id(), 0, 0, 256, GL_RGBA, GL_FLOAT, table.data());

  glUseProgram(prog);
  auto loc = [&](const char* name) { return glGetUniformLocation(prog, name); };
  const CameraBasis cam = camera_basis(s.camera);
  const Index3& n = m.dims;
  const auto maxdim = float(std::max({n[0], n[1], n[2]}));
  glUniform3i(loc("u_dims"), GLint(n[0]), GLint(n[1]), GLint(n[2]));
  const Index3& nu = m.has_uvw() ? m.uvw_geom.dims : n;
  glUniform3i(loc("u_uvw_dims"), GLint(nu[0]), GLint(nu[1]), GLint(nu[2]));
  glUniform3fv(loc("u_extent"), 1, m.extent.data());
  glUniform2f(loc("u_viewport"), float(s.width), float(s.height));
  glUniform3fv(loc("u_eye"), 1, cam.eye.data());
  glUniform3fv(loc("u_right"), 1, cam.right.data());
  glUniform3fv(loc("u_up"), 1, cam.up.data());
  glUniform3fv(loc("u_forward"), 1, cam.forward.data());
  glUniform1f(loc("u_tan_half_fov"),
              std::tan(0.5f * s.camera.fov_deg * float(std::numbers::pi / 180)));
  glUniform1i(loc("u_ortho"), s.camera.ortho ? 1 : 0);
  glUniform1f(loc("u_ortho_half"), 0.5f * s.camera.ortho_height);
  glUniform1f(loc("u_step"), s.sample_distance / maxdim);
  glUniform1f(loc("u_step_voxels"), s.sample_distance);
  glUniform1i(loc("u_jitter"), s.jitter ? 1 : 0);
  glUniform1i(loc("u_early"), s.early_termination ? 1 : 0);
  glUniform1i(loc("u_skip"), s.empty_space_skipping ? 1 : 0);
  glUniform3i(loc("u_brick_count"), m.grid.count[0], m.grid.count[1], m.grid.count[2]);
  glUniform1i(loc("u_brick_size"), brick_size);
  glUniform3f(loc("u_brick_scale"), float(n[0]) / brick_size, float(n[1]) / brick_size,
              float(n[2]) / brick_size);
  const auto visible = visible_intervals(table);
  glUniform2fv(loc("u_visible"), 4, visible[0].data());
  const float lo = s.tf.points.empty() ? 0 : s.tf.points.front().value;
  const float hi = s.tf.points.empty() ? 1 : s.tf.points.back().value;
  glUniform2f(loc("u_tf_range"), lo, hi > lo ? hi : lo + 1);
  glUniform2f(loc("u_value_map"), m.value_min, m.value_span);
  glUniform1f(loc("u_hit_threshold"), hit_threshold(s));
  glUniform1f(loc("u_pick_reach"), m.has_uvw() ? pick_reach(m.uvw_geom) : 0.0f);
  glUniform1i(loc("u_filter"), s.filter == UvwFilter::seam_aware ? 0 : 1);
  glUniform1f(loc("u_tau"), s.seam_tau);
  glUniform4fv(loc("u_background"), 1, s.background.data());
  Vec3f L = s.light.direction;
  if (L == Vec3f{0, 0, 0}) L = Light{}.direction;  // older scenes' headlight
  Vec3f Lw{};
  for (int a = 0; a < 3; ++a)
    Lw[a] = L[0] * cam.right[a] + L[1] * cam.up[a] - L[2] * cam.forward[a];
  const float ln = std::sqrt(Lw[0] * Lw[0] + Lw[1] * Lw[1] + Lw[2] * Lw[2]);
  for (float& c : Lw) c /= ln;
  glUniform3fv(loc("u_light_dir"), 1, Lw.data());
  glUniform4f(loc("u_light"), s.light.ambient, s.light.diffuse, s.light.specular,
              s.light.shininess);
  glUniform1i(loc("u_debug"), int(s.debug));
  glUniform1f(loc("u_tex_size"), m.tex_size);
  glUniform1f(loc("u_tam_size"), m.tam_size);
  glUniform1i(loc("u_layer_count"), GLint(s.layers.size()));
  for (std::size_t i = 0; i < s.layers.size(); ++i)
    set_layer_uniforms(prog, i, s.layers[i], maxdim);
  const GLuint units[] = {volume_tex, m.tf.id(),       m.bricks.id(),
                          m.uvw.id(), m.textures.id(), m.tam.id()};
  glBindTextures(0, 6, units);
  if (s.illumination.mode == IlluminationMode::volumetric) m.light.bind(prog, s.illumination);
  if (m.dilated) {  // displacement's candidates (unit 6)
    const GLuint dilated = m.dilated.id();
    glBindTextures(6, 1, &dilated);
  }
  // Not for the one-pixel picking pass: the entry pass would rasterize the whole frame's proxy
  // geometry for one ray (samples stay on the same lattice either way).
  const bool use_entry = m.region[2] == 0 && s.empty_space_skipping &&
                         !eye_near_volume(cam.eye, m.extent, brick_size, m.dims);
  glUniform1i(loc("u_entry_on"), use_entry ? 1 : 0);
  glFinish();
  auto t0 = std::chrono::steady_clock::now();
  if (use_entry) {
    m.entry->render(s.camera, cam, s.width, s.height);
    const GLuint entry_unit = m.entry->texture();
    glBindTextures(15, 1, &entry_unit);
    glUseProgram(prog);
  }
  glBindTextureUnit(7, m.paint.id());
  glBindTextureUnit(8, gradient_tex);
  glBindTextureUnit(9, m.height_gradients.id());
  if (features.solid) {
    glBindTextureUnit(10, m.noise.id());
    glBindTextureUnit(11, m.fbm.id());
  }
  glBindFramebuffer(GL_FRAMEBUFFER, m.fbo.id());
  glViewport(0, 0, s.width, s.height);
  // The picking pass shades only its pixel; a full frame reads everything back.
  const bool part = m.region[2] > 0;
  const int rx = part ? m.region[0] : 0, ry = part ? m.region[1] : 0;
  const int rw = part ? m.region[2] : s.width, rh = part ? m.region[3] : s.height;
  if (part) {
    glEnable(GL_SCISSOR_TEST);
    glScissor(rx, ry, rw, rh);
  }
  glBindVertexArray(m.vao.id());
  const int band_rows =
      part ? rh : int(std::clamp<std::size_t>(m.band_pixels / std::size_t(s.width), 1, rh));
  if (band_rows >= rh) {
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glFinish();
  } else {
    // Bands from the top of the picture (GL's rows count from the bottom); each finished
    // before the next, so that the progress is the work done.
    // The callback's own time (a progress bar's redraw) is not the frame's.
    std::chrono::steady_clock::duration reporting{};
    glEnable(GL_SCISSOR_TEST);
    for (int top = rh; top > 0; top -= band_rows) {
      const int y0 = std::max(0, top - band_rows);
      glScissor(0, y0, rw, top - y0);
      glDrawArrays(GL_TRIANGLES, 0, 3);
      glFinish();
      if (!progress) continue;
      const auto r0 = std::chrono::steady_clock::now();
      try {
        progress("render", double(rh - y0) / double(rh));
      } catch (...) {
        glDisable(GL_SCISSOR_TEST);  // the next frame must not inherit one band's scissor
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        throw;
      }
      reporting += std::chrono::steady_clock::now() - r0;
    }
    glDisable(GL_SCISSOR_TEST);
    t0 += reporting;
  }
  const auto t1 = std::chrono::steady_clock::now();
  if (part) glDisable(GL_SCISSOR_TEST);
  gl::check("ray casting");

  Frame f;
  f.render_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  f.light_ms = light_ms;
  f.bake_ms = bake_ms;
  f.color = Image{s.width, s.height,
                  std::vector<std::uint8_t>(std::size_t(s.width) * std::size_t(s.height) * 4)};
  if (picking) {
    f.first_hit = FloatImage{s.width, s.height, std::vector<float>(f.color.rgba.size())};
    f.hit_layer.assign(std::size_t(s.width) * std::size_t(s.height), -1);
  }
  const std::size_t pixels = std::size_t(rw) * std::size_t(rh);
  std::vector<std::uint8_t> c(pixels * 4);
  std::vector<float> h(picking ? pixels * 4 : 0), lay(picking ? pixels : 0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(rx, ry, rw, rh, GL_RGBA, GL_UNSIGNED_BYTE, c.data());
  if (picking) {
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glReadPixels(rx, ry, rw, rh, GL_RGBA, GL_FLOAT, h.data());
    glReadBuffer(GL_COLOR_ATTACHMENT2);
    glReadPixels(rx, ry, rw, rh, GL_RED, GL_FLOAT, lay.data());
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  gl::check("readback");
  const std::size_t row = std::size_t(rw) * 4;
  for (int r = 0; r < rh; ++r) {  // GL's rows start at the bottom
    const int y = s.height - 1 - (ry + r);
    const std::size_t src = std::size_t(r) * row;
    const std::size_t dst = (std::size_t(y) * std::size_t(s.width) + std::size_t(rx)) * 4;
    std::copy_n(c.begin() + std::ptrdiff_t(src), row, f.color.rgba.begin() + std::ptrdiff_t(dst));
    if (!picking) continue;
    std::copy_n(h.begin() + std::ptrdiff_t(src), row,
                f.first_hit.rgba.begin() + std::ptrdiff_t(dst));
    for (int x = 0; x < rw; ++x)
      f.hit_layer[dst / 4 + std::size_t(x)] =
          std::int16_t(std::lround(lay[std::size_t(r) * std::size_t(rw) + std::size_t(x)]));
  }
  return f;
}

}  // namespace strata::render
