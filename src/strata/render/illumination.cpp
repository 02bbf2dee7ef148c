#include "strata/render/illumination.h"

#include <glad/gl.h>

#include <algorithm>
#include <barrier>
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "strata/render/renderer.h"

namespace strata::render {

namespace {

using Rgbaf = std::array<float, 4>;

/// Runs body(first, last) over [0, n) split into `threads` contiguous chunks, one thread each.
template <class Body>
void parallel_chunks(std::int64_t n, int threads, const Body& body) {
  const int t = int(std::clamp<std::int64_t>(threads, 1, std::max<std::int64_t>(1, n)));
  std::vector<std::thread> pool;
  for (int i = 1; i < t; ++i) pool.emplace_back([&, i] { body(n * i / t, n * (i + 1) / t); });
  body(0, n / t);
  for (auto& th : pool) th.join();
}

int thread_count(int requested) {
  if (requested > 0) return requested;
  return int(std::max(1u, std::thread::hardware_concurrency()));
}

/// First data voxel of light voxel `i` along an axis of n data voxels and m light voxels.
std::int64_t block_start(std::int64_t i, std::int64_t n, std::int64_t m) { return i * n / m; }

/// The illumination's direction towards the light, normalized (straight up if it is 0).
Vec3f unit_light(const Illumination& il) {
  Vec3f l = il.direction;
  const float len = std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
  if (len == 0) return {0, 0, 1};
  for (float& c : l) c /= len;
  return l;
}

}  // namespace

Index3 light_volume_dims(const Index3& dims, float resolution) {
  Index3 d{};
  for (int a = 0; a < 3; ++a)
    d[a] = std::clamp<std::int64_t>(std::llround(double(dims[a]) * double(resolution)), 1,
                                    std::max<std::int64_t>(1, dims[a]));
  return d;
}

Extinction classify_for_light(const QuantizedVolume& v, const TransferFunction& tf,
                              float resolution) {
  Extinction e;
  const Index3& n = v.dims;
  e.dims = light_volume_dims(n, resolution);
  for (int a = 0; a < 3; ++a) e.voxel[a] = v.extent[a] / float(e.dims[a]);
  e.opacity_length = 1.0f / float(std::max({n[0], n[1], n[2], std::int64_t(1)}));
  // The ray caster's classification of every 16-bit texel value, once (64 Ki entries) rather
  // than per voxel.
  const std::vector<Rgba> table = tf_table(tf);
  const float lo = tf.points.empty() ? 0 : tf.points.front().value;
  const float hi_raw = tf.points.empty() ? 1 : tf.points.back().value;
  const float hi = hi_raw > lo ? hi_raw : lo + 1;
  std::vector<Rgbaf> lut(65536);
  for (std::size_t q = 0; q < lut.size(); ++q) {
    const float value = v.value_min + v.value_span * float(q) / 65535.0f;
    const float x = std::clamp((value - lo) / (hi - lo), 0.0f, 1.0f) * 255.0f;
    const auto i0 = std::size_t(std::floor(x));
    const std::size_t i1 = std::min<std::size_t>(i0 + 1, 255);
    const float f = x - float(i0);
    for (std::size_t c = 0; c < 4; ++c)
      lut[q][c] = table[i0][c] + f * (table[i1][c] - table[i0][c]);
  }
  const Index3& m = e.dims;
  const std::size_t total = std::size_t(m[0] * m[1] * m[2]);
  e.alpha.assign(total, 0.0f);
  e.colour.assign(total, Vec3f{0, 0, 0});
  // Which light voxel each data voxel falls in, per axis.
  std::array<std::vector<std::int64_t>, 3> map;
  for (std::size_t a = 0; a < 3; ++a) {
    map[a].resize(std::size_t(n[a]));
    for (std::int64_t I = 0; I < m[a]; ++I)
      for (std::int64_t i = block_start(I, n[a], m[a]); i < block_start(I + 1, n[a], m[a]); ++i)
        map[a][std::size_t(i)] = I;
  }
  // Light planes along z are independent: each thread sums its own range of them.
  parallel_chunks(m[2], thread_count(0), [&](std::int64_t k0, std::int64_t k1) {
    const std::size_t plane = std::size_t(m[0] * m[1]);
    std::vector<double> sa(plane), sr(plane), sg(plane), sb(plane);
    std::vector<std::int64_t> count(plane);
    for (std::int64_t K = k0; K < k1; ++K) {
      std::fill(sa.begin(), sa.end(), 0.0);
      std::fill(sr.begin(), sr.end(), 0.0);
      std::fill(sg.begin(), sg.end(), 0.0);
      std::fill(sb.begin(), sb.end(), 0.0);
      std::fill(count.begin(), count.end(), 0);
      for (std::int64_t k = block_start(K, n[2], m[2]); k < block_start(K + 1, n[2], m[2]); ++k)
        for (std::int64_t j = 0; j < n[1]; ++j) {
          const std::uint16_t* row = &v.q[std::size_t(n[0] * (j + n[1] * k))];
          const std::int64_t base = m[0] * map[1][std::size_t(j)];
          for (std::int64_t i = 0; i < n[0]; ++i) {
            const Rgbaf& c = lut[row[i]];
            const auto at = std::size_t(base + map[0][std::size_t(i)]);
            ++count[at];
            if (c[3] <= 0) continue;
            sa[at] += c[3];
            sr[at] += double(c[3]) * c[0];
            sg[at] += double(c[3]) * c[1];
            sb[at] += double(c[3]) * c[2];
          }
        }
      for (std::size_t p = 0; p < plane; ++p) {
        if (count[p] == 0 || sa[p] <= 0) continue;
        const std::size_t at = p + plane * std::size_t(K);
        e.alpha[at] = float(sa[p] / double(count[p]));
        e.colour[at] = {float(sr[p] / sa[p]), float(sg[p] / sa[p]), float(sb[p] / sa[p])};
      }
    }
  });
  return e;
}

LightSweep plan_sweep(const Extinction& e, const Illumination& il) {
  LightSweep w;
  const Vec3f l = unit_light(il);
  // The sweep axis is the one most aligned with the light; the planes are perpendicular to it.
  for (int a = 1; a < 3; ++a)
    if (std::abs(l[std::size_t(a)]) > std::abs(l[std::size_t(w.axis)])) w.axis = a;
  w.axis_b = (w.axis + 1) % 3;
  w.axis_c = (w.axis + 2) % 3;
  const auto ua = std::size_t(w.axis), ub = std::size_t(w.axis_b), uc = std::size_t(w.axis_c);
  w.descending = l[ua] > 0;
  const float path = e.voxel[ua] / std::abs(l[ua]);  // model length from one plane to the next
  w.exponent = path / e.opacity_length;              // opacity correction for that length
  // Back along the light to the previous plane, in that plane's voxel units (algorithms.md §6.3:
  // offset along l, not along the axis).
  w.offset = {l[ub] * path / e.voxel[ub], l[uc] * path / e.voxel[uc]};
  // Disk taps: the centre and a ring at the radius of a uniform disk's mean squared radius
  // (R^2 / 2), in plane voxels per axis.
  const double deg = std::numbers::pi / 180;
  const float r_occ = path * float(std::tan(std::clamp(il.cone_angle_deg, 0.0f, 85.0f) * deg));
  const float r_sc = path * float(std::tan(std::clamp(il.scatter_angle_deg, 0.0f, 85.0f) * deg));
  w.occ_radius = {0.75f * r_occ / e.voxel[ub], 0.75f * r_occ / e.voxel[uc]};
  w.sc_radius = {0.79f * r_sc / e.voxel[ub], 0.79f * r_sc / e.voxel[uc]};
  return w;
}

std::array<float, 2> LightSweep::tap(std::int64_t step, int j, int ring, bool occlusion) const {
  // The ring turns by the golden angle from plane to plane, so that its pattern does not build
  // up along the sweep.
  const float golden = float(std::numbers::pi * (3 - std::sqrt(5.0)));
  const float phi = float(j) * 2 * std::numbers::pi_v<float> / float(ring) + float(step) * golden;
  const std::array<float, 2>& r = occlusion ? occ_radius : sc_radius;
  return {r[0] * std::cos(phi), r[1] * std::sin(phi)};
}

LightVolume propagate_light(const Extinction& e, const Illumination& il, int threads) {
  LightVolume out;
  out.dims = e.dims;
  const Index3& n = e.dims;
  out.rgba.assign(std::size_t(n[0] * n[1] * n[2]), Rgbaf{1, 1, 1, 1});
  const LightSweep sw = plan_sweep(e, il);
  const int A = sw.axis, B = sw.axis_b, C = sw.axis_c;
  const float exponent = sw.exponent, off_b = sw.offset[0], off_c = sw.offset[1];
  const std::int64_t nA = n[std::size_t(A)], nB = n[std::size_t(B)], nC = n[std::size_t(C)];
  const std::int64_t stride[3] = {1, n[0], n[0] * n[1]};
  std::vector<Rgbaf> plane[2] = {std::vector<Rgbaf>(std::size_t(nB * nC)),
                                 std::vector<Rgbaf>(std::size_t(nB * nC))};
  // Bilinear lookup (all four channels) in the previous plane's outgoing light; outside the box
  // the light is unattenuated (nothing lies there).
  auto lookup = [&](const std::vector<Rgbaf>& prev, float x, float y, Rgbaf& acc) {
    const float fx0 = std::floor(x), fy0 = std::floor(y);
    const float fx = x - fx0, fy = y - fy0;
    const auto x0 = std::int64_t(fx0), y0 = std::int64_t(fy0);
    const float w[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
    if (x0 >= 0 && y0 >= 0 && x0 + 1 < nB && y0 + 1 < nC) {  // the common case
      const Rgbaf* p = &prev[std::size_t(x0 + nB * y0)];
      const Rgbaf* q = p + nB;
      for (std::size_t ch = 0; ch < 4; ++ch)
        acc[ch] += w[0] * p[0][ch] + w[1] * p[1][ch] + w[2] * q[0][ch] + w[3] * q[1][ch];
      return;
    }
    for (int corner = 0; corner < 4; ++corner) {
      const std::int64_t xi = x0 + (corner & 1), yi = y0 + (corner >> 1);
      const bool inside = xi >= 0 && yi >= 0 && xi < nB && yi < nC;
      for (std::size_t ch = 0; ch < 4; ++ch)
        acc[ch] += w[corner] * (inside ? prev[std::size_t(xi + nB * yi)][ch] : 1.0f);
    }
  };
  // (1 - alpha)^exponent tabulated (the exponent is the same for every voxel): no pow per voxel.
  constexpr int steps = 4096;
  std::vector<float> transmit(steps + 2);
  for (int i = 0; i <= steps + 1; ++i)
    transmit[std::size_t(i)] = std::pow(std::max(0.0f, 1 - float(i) / float(steps)), exponent);
  auto transmittance = [&](float a) {
    const float x = std::clamp(a, 0.0f, 1.0f) * float(steps);
    const auto i = std::size_t(x);
    return transmit[i] + (x - float(i)) * (transmit[i + 1] - transmit[i]);
  };
  constexpr int occ_ring = LightSweep::occ_ring, sc_ring = LightSweep::sc_ring;
  const int nthreads = nB * nC < 4096 ? 1 : int(std::min<std::int64_t>(thread_count(threads), nC));
  std::barrier<> sync(nthreads);
  auto sweep = [&](std::int64_t c0, std::int64_t c1) {
    for (std::int64_t s = 0; s < nA; ++s) {
      const std::int64_t p = sw.descending ? nA - 1 - s : s;  // plane 0 faces the light
      const std::vector<Rgbaf>& prev = plane[(s + 1) % 2];
      std::vector<Rgbaf>& cur = plane[s % 2];
      std::array<float, 2> occ_tap[occ_ring], sc_tap[sc_ring];
      for (int j = 0; j < occ_ring; ++j) occ_tap[j] = sw.tap(s, j, occ_ring, true);
      for (int j = 0; j < sc_ring; ++j) sc_tap[j] = sw.tap(s, j, sc_ring, false);
      for (std::int64_t c = c0; c < c1; ++c)
        for (std::int64_t b = 0; b < nB; ++b) {
          Rgbaf in{1, 1, 1, 1};
          if (s > 0) {
            const float x = float(b) + off_b, y = float(c) + off_c;
            Rgbaf centre{0, 0, 0, 0};
            lookup(prev, x, y, centre);  // the centre tap is both disks'
            Rgbaf occ = centre, sc = centre;
            for (const auto& t : occ_tap) lookup(prev, x + t[0], y + t[1], occ);
            for (const auto& t : sc_tap) lookup(prev, x + t[0], y + t[1], sc);
            for (std::size_t ch = 0; ch < 3; ++ch) in[ch] = sc[ch] / float(1 + sc_ring);
            in[3] = occ[3] / float(1 + occ_ring);
          }
          const std::size_t at = std::size_t(p * stride[A] + b * stride[B] + c * stride[C]);
          out.rgba[at] = in;
          // What leaves this voxel towards the next plane: direct light attenuated by alpha,
          // scattered light by the chromatic alpha_i = alpha (1 - chroma colour).
          const float a = std::clamp(e.alpha[at], 0.0f, 1.0f);
          Rgbaf& o = cur[std::size_t(b + nB * c)];
          o = in;
          if (a > 0) {
            o[3] *= transmittance(a);
            for (std::size_t ch = 0; ch < 3; ++ch) {
              const float ai = a * std::clamp(1 - il.chroma * e.colour[at][ch], 0.0f, 1.0f);
              o[ch] *= transmittance(ai);
            }
          }
        }
      sync.arrive_and_wait();
    }
  };
  parallel_chunks(nC, nthreads, sweep);
  return out;
}

double LightVolumeCache::update(const QuantizedVolume& v, const TransferFunction& tf,
                                const Illumination& il) {
  const bool same = valid_ && tf_ == tf && il_.direction == il.direction &&
                    il_.cone_angle_deg == il.cone_angle_deg &&
                    il_.scatter_angle_deg == il.scatter_angle_deg && il_.chroma == il.chroma &&
                    il_.resolution == il.resolution;
  if (same) return 0;
  const auto t0 = std::chrono::steady_clock::now();
  const LightVolume lv = propagate_light(classify_for_light(v, tf, il.resolution), il);
  std::vector<std::uint8_t> texels(lv.rgba.size() * 4);
  for (std::size_t i = 0; i < lv.rgba.size(); ++i)
    for (std::size_t c = 0; c < 4; ++c)
      texels[i * 4 + c] = std::uint8_t(std::lround(std::clamp(lv.rgba[i][c], 0.0f, 1.0f) * 255));
  const Index3& n = lv.dims;
  if (!texture_ || n != dims_) {
    texture_ = gl::make_texture(GL_TEXTURE_3D);
    glTextureStorage3D(texture_.id(), 1, GL_RGBA8, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]));
    glTextureParameteri(texture_.id(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(texture_.id(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
      glTextureParameteri(texture_.id(), wrap, GL_CLAMP_TO_EDGE);
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(texture_.id(), 0, 0, 0, 0, GLsizei(n[0]), GLsizei(n[1]), GLsizei(n[2]),
                      GL_RGBA, GL_UNSIGNED_BYTE, texels.data());
  gl::check("light volume upload");
  dims_ = n;
  extent_ = v.extent;
  tf_ = tf;
  il_ = il;
  valid_ = true;
  ++updates_;
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Texture unit of the light volume (units 0-6 are the ray caster's, see common.glsl).
constexpr GLuint light_volume_unit = 12;

void LightVolumeCache::bind(std::uint32_t program, const Illumination& il) const {
  auto loc = [&](const char* name) { return glGetUniformLocation(program, name); };
  glBindTextureUnit(light_volume_unit, texture_.id());
  glUniform2f(loc("u_illum"), il.occlusion, il.scattering);
  const Vec3f l = unit_light(il);
  // The same light for the Phong term as for the light volume, fixed to the volume.
  glUniform3fv(loc("u_light_dir"), 1, l.data());
  // Read the light volume one light voxel towards the light: its texels straddle the surface,
  // and the half inside the material would shadow the surface itself.
  Vec3f off{};
  const float h = std::max(
      {extent_[0] / float(dims_[0]), extent_[1] / float(dims_[1]), extent_[2] / float(dims_[2])});
  for (std::size_t a = 0; a < 3; ++a) off[a] = l[a] * h / extent_[a];
  glUniform3fv(loc("u_light_offset"), 1, off.data());
}

}  // namespace strata::render
