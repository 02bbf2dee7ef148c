#include "strata/render/cpu_sampler.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace strata::render {

namespace {

Vec3f add(Vec3f a, Vec3f b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3f scale(Vec3f a, float s) { return {a[0] * s, a[1] * s, a[2] * s}; }
Vec3f cross(Vec3f a, Vec3f b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3f normalize(Vec3f a) {
  const float n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  return scale(a, 1.0f / n);
}
float radians(float deg) { return deg * float(std::numbers::pi / 180.0); }

/// The trilinear cell of texture coordinate tc: lower corner index and fractions (GL's texel
/// centres at (i + 0.5) / n).
struct Cell {
  std::array<std::int64_t, 3> i0;
  Vec3f f;
};
Cell cell_of(const Vec3f& tc, const Index3& n) {
  Cell c{};
  for (int a = 0; a < 3; ++a) {
    const float x = tc[a] * float(n[a]) - 0.5f;
    const float b = std::floor(x);
    c.i0[a] = std::int64_t(b);
    c.f[a] = x - b;
  }
  return c;
}

/// Slab test against the model box; {t_enter, t_exit}, empty when t_exit <= t_enter.
std::array<float, 2> intersect_box(const Ray& r, const Vec3f& ext) {
  float t0 = -1e30f, t1 = 1e30f;
  for (int a = 0; a < 3; ++a) {
    // The shader does the same substitution so that both divide by the same number.
    const float d = std::abs(r.dir[a]) < 1e-12f ? 1e-12f : r.dir[a];
    const float inv = 1.0f / d;
    float ta = (-0.5f * ext[a] - r.origin[a]) * inv, tb = (0.5f * ext[a] - r.origin[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return {t0, t1};
}

}  // namespace

std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

Vec3f model_extent(const Geometry& g) {
  Vec3f e;
  for (int a = 0; a < 3; ++a) e[a] = float(double(g.dims[a]) * g.spacing[a]);
  const float m = std::max({e[0], e[1], e[2]});
  return scale(e, 1.0f / m);
}

CameraBasis camera_basis(const Camera& c) {
  const float az = radians(c.azimuth_deg), el = radians(std::clamp(c.elevation_deg, -89.0f, 89.0f));
  CameraBasis b;
  const Vec3f offset{c.distance * std::cos(el) * std::cos(az),
                     c.distance * std::cos(el) * std::sin(az), c.distance * std::sin(el)};
  b.eye = add(c.target, offset);
  b.forward = normalize(scale(offset, -1.0f));
  b.right = normalize(cross(b.forward, {0, 0, 1}));
  b.up = cross(b.right, b.forward);
  return b;
}

Ray camera_ray(const Camera& c, int width, int height, int col, int row) {
  const CameraBasis b = camera_basis(c);
  const float x = (float(col) + 0.5f) / float(width) * 2.0f - 1.0f;
  const float y = (float(height - 1 - row) + 0.5f) / float(height) * 2.0f - 1.0f;
  const float aspect = float(width) / float(height);
  if (c.ortho) {
    const float h = 0.5f * c.ortho_height;
    return {add(b.eye, add(scale(b.right, x * aspect * h), scale(b.up, y * h))), b.forward};
  }
  const float th = std::tan(0.5f * radians(c.fov_deg));
  return {b.eye,
          normalize(add(b.forward, add(scale(b.right, x * aspect * th), scale(b.up, y * th))))};
}

float pixel_jitter(int col, int frag_row) {
  const std::uint32_t h = hash32(std::uint32_t(col) + hash32(std::uint32_t(frag_row)));
  return float(h >> 8) / 16777216.0f;
}

float sample_volume(const Grid<float>& v, const Vec3f& tc) {
  const Index3& n = v.dims();
  const auto [i0, f] = cell_of(tc, n);
  float sum = 0;
  for (int k = 0; k < 8; ++k) {
    const int o[3] = {k & 1, (k >> 1) & 1, (k >> 2) & 1};
    float w = 1;
    std::int64_t idx[3];
    for (int a = 0; a < 3; ++a) {
      w *= o[a] ? f[a] : 1.0f - f[a];
      idx[a] = std::clamp<std::int64_t>(i0[a] + o[a], 0, n[a] - 1);
    }
    sum += w * v(idx[0], idx[1], idx[2]);
  }
  return sum;
}

UvwSample sample_uvw(const UvwVolume& uvw, const Vec3f& tc, UvwFilter filter, float tau,
                     bool unwrap) {
  const Index3& n = uvw.geom.dims;
  const auto [i0, f] = cell_of(tc, n);
  std::array<std::array<float, 4>, 8> c{};
  std::array<float, 8> w{};
  std::array<Vec3f, 8> dw{};
  UvwSample out;
  int ref = -1;
  float best = 0;  // a corner of weight 0 cannot be the reference: W would be 0
  for (int k = 0; k < 8; ++k) {
    const int o[3] = {k & 1, (k >> 1) & 1, (k >> 2) & 1};
    Vec3f wa, s;
    std::int64_t idx[3];
    for (int a = 0; a < 3; ++a) {
      wa[a] = o[a] ? f[a] : 1.0f - f[a];
      s[a] = o[a] ? 1.0f : -1.0f;
      idx[a] = std::clamp<std::int64_t>(i0[a] + o[a], 0, n[a] - 1);
    }
    c[k] = uvw(idx[0], idx[1], idx[2]);
    w[k] = wa[0] * wa[1] * wa[2];
    dw[k] = {s[0] * wa[1] * wa[2], wa[0] * s[1] * wa[2], wa[0] * wa[1] * s[2]};
    if (c[k][3] > 0.5f) out.weight_valid += w[k];
    if (c[k][3] > 0.5f && w[k] > best) {
      best = w[k];
      ref = k;
    }
  }
  if (ref < 0) return out;
  float W = 0;
  Vec3f A{0, 0, 0}, dW{0, 0, 0};
  std::array<Vec3f, 3> dA{};
  for (int k = 0; k < 8; ++k) {
    bool use = c[k][3] > 0.5f;
    if (filter == UvwFilter::seam_aware)
      for (int m = 0; m < 2; ++m) {
        const float d = c[k][m] - c[ref][m];
        // The nearest period, as the shader takes it (tau above 0.5 would call every jump one
        // period: no unwrap then).
        const float s = unwrap && tau <= 0.5f ? std::round(d) : 0.0f;
        use = use && std::abs(d - s) < tau;
        c[k][m] -= s;
      }
    if (!use) continue;
    W += w[k];
    for (int m = 0; m < 3; ++m) {
      A[m] += w[k] * c[k][m];
      for (int a = 0; a < 3; ++a) dA[m][a] += dw[k][a] * c[k][m];
    }
    for (int a = 0; a < 3; ++a) dW[a] += dw[k][a];
  }
  const Vec3f ext = model_extent(uvw.geom);
  out.valid = true;
  out.weight_used = W;
  for (int m = 0; m < 3; ++m) {
    out.uvw[m] = A[m] / W;
    for (int a = 0; a < 3; ++a)
      out.grad[m][a] = (dA[m][a] - out.uvw[m] * dW[a]) / W * (float(n[a]) / ext[a]);
  }
  return out;
}

float hit_threshold(const RenderSettings& s) {
  if (!std::isnan(s.hit_threshold)) return s.hit_threshold;
  const auto& p = s.tf.points;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i].rgba[3] <= 0) continue;
    if (i == 0) return p[0].value;
    // Opacity rises linearly from the previous (transparent) point: take the start of the rise.
    return p[i - 1].value;
  }
  return std::numeric_limits<float>::infinity();
}

FirstHit first_hit(const Grid<float>& volume, const UvwVolume* uvw, const RenderSettings& s,
                   int col, int row) {
  FirstHit out;
  const Ray r = camera_ray(s.camera, s.width, s.height, col, row);
  const Vec3f ext = model_extent(volume.geom);
  auto [t0, t1] = intersect_box(r, ext);
  t0 = std::max(t0, 0.0f);
  if (t1 <= t0) return out;
  const Index3& n = volume.dims();
  const float step = s.sample_distance / float(std::max({n[0], n[1], n[2]}));
  const float start = t0 + (s.jitter ? pixel_jitter(col, s.height - 1 - row) : 0.0f) * step;
  const float thr = hit_threshold(s);
  auto tc_at = [&](float t) {
    Vec3f tc;
    for (int a = 0; a < 3; ++a) tc[a] = (r.origin[a] + t * r.dir[a]) / ext[a] + 0.5f;
    return tc;
  };
  // As raycast.glsl's picking: with uvw, the first sample where the parametrized region begins
  // (valid weight >= 1/2) within the reach past the crossing, else the crossing.
  const float reach = uvw ? pick_reach(uvw->geom) : 0.0f;
  auto weighted = [&](const Vec3f& tc) {
    return sample_uvw(*uvw, tc, s.filter, s.seam_tau).weight_valid >= 0.5f;
  };
  float t_cross = -1, t_hit = -1;
  bool by_weight = true;
  for (int i = 0;; ++i) {
    const float t = start + float(i) * step;
    if (t >= t1) break;
    if (t_cross >= 0 && t - t_cross > reach) break;  // past the reach: the crossing stands
    if (sample_volume(volume, tc_at(t)) < thr) continue;
    if (!uvw) {
      t_hit = t;
      break;
    }
    if (t_cross < 0) t_cross = t;
    if (weighted(tc_at(t))) {
      t_hit = t;
      break;
    }
  }
  if (t_hit < 0) {
    if (t_cross < 0) return out;
    t_hit = t_cross;
    by_weight = false;
  }
  float lo = std::max(t_hit - step, t0), hi = t_hit;
  for (int b = 0; b < 6; ++b) {
    const float mid = 0.5f * (lo + hi);
    const Vec3f tc = tc_at(mid);
    const bool in = sample_volume(volume, tc) >= thr && (!uvw || !by_weight || weighted(tc));
    (in ? hi : lo) = mid;
  }
  out.hit = true;
  for (int a = 0; a < 3; ++a) out.position[a] = r.origin[a] + hi * r.dir[a];
  if (uvw) out.uvw = sample_uvw(*uvw, tc_at(hi), s.filter, s.seam_tau);
  return out;
}

float pick_reach(const Geometry& uvw_geom) {
  const Vec3f ext = model_extent(uvw_geom);
  float voxel = 0;
  for (int a = 0; a < 3; ++a) voxel = std::max(voxel, ext[a] / float(uvw_geom.dims[a]));
  return 3.0f * voxel;
}

std::vector<std::uint16_t> valid_within_reach(const std::vector<std::uint16_t>& valid,
                                              const Index3& nu, const Index3& nv) {
  std::vector<std::uint16_t> a = valid;
  Index3 cur = nu;  // dims of `a`: axes before `axis` already on the volume's grid
  for (int axis = 0; axis < 3; ++axis) {
    Index3 next = cur;
    next[axis] = nv[axis];
    const std::int64_t nu_a = nu[axis], nv_a = nv[axis];
    std::vector<std::int64_t> lo(static_cast<std::size_t>(nv_a)), hi(lo.size());
    const double rho = double(nu_a) / double(nv_a);
    for (std::int64_t i = 0; i < nv_a; ++i) {
      const double x = (double(i) + 0.5) * rho - 0.5;
      lo[std::size_t(i)] = std::clamp<std::int64_t>(std::int64_t(std::floor(x - rho)), 0, nu_a - 1);
      hi[std::size_t(i)] = std::clamp<std::int64_t>(std::int64_t(std::ceil(x + rho)), 0, nu_a - 1);
    }
    std::vector<std::uint16_t> b(std::size_t(next[0] * next[1] * next[2]));
    std::vector<std::int64_t> prefix(std::size_t(nu_a) + 1);
    const std::int64_t stride_in[3] = {1, cur[0], cur[0] * cur[1]};
    const std::int64_t stride_out[3] = {1, next[0], next[0] * next[1]};
    // Every line along `axis`: the other two axes' indices (same in `a` and `b`).
    const int p = (axis + 1) % 3, q = (axis + 2) % 3;
    for (std::int64_t y = 0; y < cur[q]; ++y)
      for (std::int64_t x = 0; x < cur[p]; ++x) {
        const std::int64_t in0 = x * stride_in[p] + y * stride_in[q];
        const std::int64_t out0 = x * stride_out[p] + y * stride_out[q];
        for (std::int64_t j = 0; j < nu_a; ++j)
          prefix[std::size_t(j) + 1] =
              prefix[std::size_t(j)] + (a[std::size_t(in0 + j * stride_in[axis])] != 0 ? 1 : 0);
        for (std::int64_t i = 0; i < nv_a; ++i)
          b[std::size_t(out0 + i * stride_out[axis])] =
              prefix[std::size_t(hi[std::size_t(i)]) + 1] > prefix[std::size_t(lo[std::size_t(i)])]
                  ? 1
                  : 0;
      }
    a = std::move(b);
    cur = next;
  }
  return a;
}

}  // namespace strata::render
