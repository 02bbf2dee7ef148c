#include "strata/eval/readback.h"

#include <algorithm>
#include <cmath>

#include "strata/render/cpu_sampler.h"

namespace strata::eval {

render::UvwVolume pad_uvw(const render::UvwVolume& uvw, int layers, float tau) {
  render::UvwVolume out = uvw;
  const Index3& n = uvw.geom.dims;
  // Face neighbours first, so that the reference side is the nearest one.
  std::vector<Index3> offsets;
  for (int pass = 0; pass < 3; ++pass)
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nz = (dx != 0) + (dy != 0) + (dz != 0);
          if (nz == pass + 1) offsets.push_back({dx, dy, dz});
        }
  for (int layer = 0; layer < layers; ++layer) {
    const render::UvwVolume prev = out;
    for (std::int64_t k = 0; k < n[2]; ++k)
      for (std::int64_t j = 0; j < n[1]; ++j)
        for (std::int64_t i = 0; i < n[0]; ++i) {
          if (prev(i, j, k)[3] > 0.5f) continue;
          const std::array<float, 4>* ref = nullptr;
          double sum[3] = {0, 0, 0}, wsum = 0;
          for (const Index3& o : offsets) {
            const std::int64_t a = i + o[0], b = j + o[1], c = k + o[2];
            if (!uvw.geom.contains(a, b, c)) continue;
            const auto& q = prev(a, b, c);
            if (q[3] <= 0.5f) continue;
            if (!ref) ref = &q;
            if (std::abs(q[0] - (*ref)[0]) >= tau || std::abs(q[1] - (*ref)[1]) >= tau) continue;
            const double wt = 1.0 / std::sqrt(double(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]));
            for (int m = 0; m < 3; ++m) sum[m] += wt * double(q[m]);
            wsum += wt;
          }
          if (!ref) continue;
          auto& d = out.data[uvw.geom.linear(i, j, k)];
          for (int m = 0; m < 3; ++m) d[m] = float(sum[m] / wsum);
          d[3] = 1;
        }
  }
  return out;
}

SurfaceUv read_back_uv(const TriMesh& mesh, const render::UvwVolume& volume, float tau, int pad) {
  const render::UvwVolume padded = pad > 0 ? pad_uvw(volume, pad, tau) : render::UvwVolume{};
  const render::UvwVolume& uvw = pad > 0 ? padded : volume;
  SurfaceUv s;
  const Index3& n = uvw.geom.dims;
  s.uv.resize(mesh.points.size());
  s.vertex_valid.resize(mesh.points.size());
  // Per vertex: 0 all corners used, 1 some corner invalid, 2 some valid corner on the other side.
  std::vector<std::uint8_t> partial(mesh.points.size(), 0);
  constexpr float kFull = 1 - 1e-4f;
  for (std::size_t v = 0; v < mesh.points.size(); ++v) {
    render::Vec3f tc;
    for (int a = 0; a < 3; ++a) tc[a] = float((mesh.points[v][a] + 0.5) / double(n[a]));
    // Not unwrapped: a vertex in a seam cell is flagged (weight_used < 1) and its triangles go
    // with the seam band, as docs/eval.md's tables were measured.
    const render::UvwSample r =
        render::sample_uvw(uvw, tc, render::UvwFilter::seam_aware, tau, /*unwrap=*/false);
    s.vertex_valid[v] = r.valid;
    if (r.weight_valid < kFull)
      partial[v] = 1;
    else if (r.weight_used < kFull)
      partial[v] = 2;
    s.uv[v] = {double(r.uvw[0]), double(r.uvw[1])};
  }
  double total = 0, seam_area = 0, invalid_area = 0;
  s.seam.assign(mesh.triangles.size(), false);
  s.invalid.assign(mesh.triangles.size(), false);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    const double area = triangle_area(mesh, t);
    total += area;
    const std::uint8_t worst = std::max({partial[f[0]], partial[f[1]], partial[f[2]]});
    if (!s.vertex_valid[f[0]] || !s.vertex_valid[f[1]] || !s.vertex_valid[f[2]] || worst == 1) {
      s.invalid[t] = true;
      ++s.invalid_triangles;
      invalid_area += area;
      continue;
    }
    double jump = 0;
    for (int e = 0; e < 3; ++e)
      for (int c = 0; c < 2; ++c)
        jump = std::max(jump, std::abs(s.uv[f[e]][c] - s.uv[f[(e + 1) % 3]][c]));
    if (jump >= double(tau) || worst == 2) {
      s.seam[t] = true;
      ++s.seam_triangles;
      seam_area += area;
    }
  }
  if (total > 0) {
    s.seam_area_fraction = seam_area / total;
    s.invalid_area_fraction = invalid_area / total;
  }
  return s;
}

}  // namespace strata::eval
