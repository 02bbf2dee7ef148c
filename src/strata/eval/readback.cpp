#include "strata/eval/readback.h"

#include <algorithm>
#include <cmath>

#include "strata/render/cpu_sampler.h"

namespace strata::eval {

SurfaceUv read_back_uv(const TriMesh& mesh, const render::UvwVolume& uvw, float tau) {
  SurfaceUv s;
  const Index3& n = uvw.geom.dims;
  s.uv.resize(mesh.points.size());
  s.vertex_valid.resize(mesh.points.size());
  for (std::size_t v = 0; v < mesh.points.size(); ++v) {
    render::Vec3f tc;
    for (int a = 0; a < 3; ++a) tc[a] = float((mesh.points[v][a] + 0.5) / double(n[a]));
    const render::UvwSample r = render::sample_uvw(uvw, tc, render::UvwFilter::seam_aware, tau);
    s.vertex_valid[v] = r.valid;
    s.uv[v] = {double(r.uvw[0]), double(r.uvw[1])};
  }
  double total = 0, seam_area = 0, invalid_area = 0;
  s.seam.assign(mesh.triangles.size(), false);
  s.invalid.assign(mesh.triangles.size(), false);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    const double area = triangle_area(mesh, t);
    total += area;
    if (!s.vertex_valid[f[0]] || !s.vertex_valid[f[1]] || !s.vertex_valid[f[2]]) {
      s.invalid[t] = true;
      ++s.invalid_triangles;
      invalid_area += area;
      continue;
    }
    double jump = 0;
    for (int e = 0; e < 3; ++e)
      for (int c = 0; c < 2; ++c)
        jump = std::max(jump, std::abs(s.uv[f[e]][c] - s.uv[f[(e + 1) % 3]][c]));
    if (jump >= double(tau)) {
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
