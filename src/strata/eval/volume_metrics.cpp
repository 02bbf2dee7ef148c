#include "strata/eval/volume_metrics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "strata/cut/spring_lattice.h"
#include "strata/param/relax.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"

namespace strata::eval {

DeltaProfile delta_profile(const render::UvwVolume& uvw, int bins, float tau) {
  if (bins < 1) throw InputError("delta profile", "bins must be >= 1");
  DeltaProfile d;
  const auto nb = std::size_t(bins);
  d.w_center.resize(nb);
  d.mean.assign(nb, 0);
  d.stddev.assign(nb, 0);
  d.count.assign(nb, 0);
  std::vector<double> sum2(nb, 0);
  const Index3& n = uvw.geom.dims;
  // World step of each grid axis (the direction matrix may rotate, not rescale, the axes).
  Vec3 step_len;
  for (int a = 0; a < 3; ++a) {
    Vec3 e{0, 0, 0};
    e[a] = 1;
    const Vec3 p0 = uvw.geom.index_to_world({0, 0, 0}), p1 = uvw.geom.index_to_world(e);
    step_len[a] = std::sqrt((p1[0] - p0[0]) * (p1[0] - p0[0]) + (p1[1] - p0[1]) * (p1[1] - p0[1]) +
                            (p1[2] - p0[2]) * (p1[2] - p0[2]));
  }
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const auto& c = uvw(i, j, k);
        if (c[3] <= 0.5f) continue;
        for (int a = 0; a < 3; ++a) {
          Index3 q{i, j, k};
          ++q[a];
          if (q[a] >= n[a]) continue;
          const auto& o = uvw(q[0], q[1], q[2]);
          if (o[3] <= 0.5f) continue;
          const double du = double(o[0]) - double(c[0]), dv = double(o[1]) - double(c[1]);
          if (std::abs(du) >= tau || std::abs(dv) >= tau) {
            ++d.seam_pairs;
            continue;
          }
          const double delta = std::sqrt(du * du + dv * dv) / step_len[a];
          const double w = 0.5 * (double(c[2]) + double(o[2]));
          const auto b = std::min(nb - 1, std::size_t(std::max(0.0, w) * double(nb)));
          d.mean[b] += delta;
          sum2[b] += delta * delta;
          ++d.count[b];
          ++d.pairs;
        }
      }
  for (std::size_t b = 0; b < nb; ++b) {
    d.w_center[b] = (double(b) + 0.5) / double(nb);
    if (d.count[b] == 0) continue;
    const double m = d.mean[b] / double(d.count[b]);
    d.mean[b] = m;
    d.stddev[b] = std::sqrt(std::max(0.0, sum2[b] / double(d.count[b]) - m * m));
  }
  return d;
}

std::vector<bool> valid_voxels(const render::UvwVolume& uvw) {
  std::vector<bool> v(uvw.data.size());
  for (std::size_t n = 0; n < v.size(); ++n) v[n] = uvw.data[n][3] > 0.5f;
  return v;
}

std::vector<float> w_of(const render::UvwVolume& uvw) {
  std::vector<float> w(uvw.data.size());
  for (std::size_t n = 0; n < w.size(); ++n) w[n] = uvw.data[n][2];
  return w;
}

HarmonicW harmonic_w(const render::UvwVolume& uvw) {
  const auto t0 = std::chrono::steady_clock::now();
  HarmonicW h;
  Mask mask;
  mask.geom = uvw.geom;
  mask.data.resize(uvw.data.size());
  for (std::size_t n = 0; n < mask.data.size(); ++n) mask.data[n] = uvw.data[n][3] > 0.5f;
  CutGeometry none;
  none.geom = uvw.geom;
  const SpringLattice lat = cut_lattice(mask, none);
  const std::size_t M = lat.masses.size();
  std::vector<Vec3> value(M, Vec3{0, 0, 0.5});
  std::vector<std::array<bool, 3>> fixed(M, {true, true, false});
  for (std::size_t m = 0; m < M; ++m) {
    const Index3& p = lat.masses[m];
    bool surface = false;
    for (int a = 0; a < 3 && !surface; ++a)
      for (int s = -1; s <= 1; s += 2) {
        Index3 q = p;
        q[a] += s;
        if (!uvw.geom.contains(q[0], q[1], q[2]) || !mask(q[0], q[1], q[2])) surface = true;
      }
    if (surface) {
      value[m][2] = 1;
      fixed[m][2] = true;
      ++h.surface_voxels;
    } else if (uvw(p[0], p[1], p[2])[2] <= 0.0f) {
      value[m][2] = 0;
      fixed[m][2] = true;
      ++h.skeleton_voxels;
    }
  }
  if (h.skeleton_voxels == 0) throw InputError("harmonic w", "no skeleton voxels (w = 0) found");
  const RelaxResult r = relax(lat, value, fixed);
  h.relative_residual = r.relative_residual;
  h.w.assign(uvw.data.size(), std::numeric_limits<float>::quiet_NaN());
  for (std::size_t m = 0; m < M; ++m) {
    const Index3& p = lat.masses[m];
    h.w[uvw.geom.linear(p[0], p[1], p[2])] = float(r.x[m][2]);
  }
  h.seconds = seconds_since(t0);
  return h;
}

std::vector<std::size_t> w_histogram(const std::vector<float>& w, const std::vector<bool>& valid,
                                     int bins) {
  const auto nb = std::size_t(std::max(1, bins));
  std::vector<std::size_t> h(nb, 0);
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (!valid[i] || !std::isfinite(w[i])) continue;
    const double x = std::clamp(double(w[i]), 0.0, 1.0);
    ++h[std::min(nb - 1, std::size_t(x * double(nb)))];
  }
  return h;
}

}  // namespace strata::eval

namespace strata::eval {

CubeCoverage cube_coverage(const render::UvwVolume& uvw, int cells) {
  const auto c = std::size_t(std::max(1, cells));
  std::vector<bool> cube(c * c * c, false), square(c * c, false);
  auto cell = [&](float x) {
    return std::min(c - 1, std::size_t(std::clamp(double(x), 0.0, 1.0) * double(c)));
  };
  for (const auto& d : uvw.data) {
    if (d[3] <= 0.5f) continue;
    const std::size_t a = cell(d[0]), b = cell(d[1]), e = cell(d[2]);
    cube[a + c * (b + c * e)] = true;
    square[a + c * b] = true;
  }
  CubeCoverage r;
  r.uvw = double(std::count(cube.begin(), cube.end(), true)) / double(cube.size());
  r.uv = double(std::count(square.begin(), square.end(), true)) / double(square.size());
  return r;
}

}  // namespace strata::eval
