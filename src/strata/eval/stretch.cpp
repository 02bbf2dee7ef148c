#include "strata/eval/stretch.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace strata::eval {

Stretch sander_stretch(const std::vector<Vec3>& p, const std::vector<Vec2>& uv,
                       const std::vector<std::array<std::int32_t, 3>>& tris,
                       const std::vector<bool>* use, std::vector<float>* per_triangle_l2) {
  auto signed_uv_area = [&](const std::array<std::int32_t, 3>& f) {
    const Vec2 &a = uv[f[0]], &b = uv[f[1]], &c = uv[f[2]];
    return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
  };
  Stretch s;
  double total = 0;
  for (std::size_t t = 0; t < tris.size(); ++t)
    if (!use || (*use)[t]) total += signed_uv_area(tris[t]);
  s.mirrored = total < 0;
  const double sign = s.mirrored ? -1.0 : 1.0;
  double sum_l2 = 0;
  std::vector<std::pair<double, double>> per_triangle;  // (L2(T)^2, A')
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  if (per_triangle_l2) per_triangle_l2->assign(tris.size(), kNaN);
  for (std::size_t t = 0; t < tris.size(); ++t) {
    if (use && !(*use)[t]) continue;
    const auto& f = tris[t];
    const Vec3 &q1 = p[f[0]], &q2 = p[f[1]], &q3 = p[f[2]];
    Vec3 e1, e2;
    for (int k = 0; k < 3; ++k) {
      e1[k] = q2[k] - q1[k];
      e2[k] = q3[k] - q1[k];
    }
    const Vec3 n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                 e1[0] * e2[1] - e1[1] * e2[0]};
    const double area3 = 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (area3 < 1e-12) {
      ++s.degenerate;
      continue;
    }
    const double A = sign * signed_uv_area(f);
    if (!(A > 0)) {
      ++s.flipped;
      s.flipped_area += area3;
      if (per_triangle_l2) (*per_triangle_l2)[t] = std::numeric_limits<float>::infinity();
      continue;
    }
    // Partial derivatives of the texture-to-surface map; the sign of s makes 2A the oriented area.
    const double s1 = uv[f[0]][0], s2 = uv[f[1]][0], s3 = uv[f[2]][0];
    const double t1 = uv[f[0]][1], t2 = uv[f[1]][1], t3 = uv[f[2]][1];
    Vec3 Ss, St;
    for (int k = 0; k < 3; ++k) {
      Ss[k] = sign * (q1[k] * (t2 - t3) + q2[k] * (t3 - t1) + q3[k] * (t1 - t2)) / (2 * A);
      St[k] = sign * (q1[k] * (s3 - s2) + q2[k] * (s1 - s3) + q3[k] * (s2 - s1)) / (2 * A);
    }
    const double a = Ss[0] * Ss[0] + Ss[1] * Ss[1] + Ss[2] * Ss[2];
    const double b = Ss[0] * St[0] + Ss[1] * St[1] + Ss[2] * St[2];
    const double c = St[0] * St[0] + St[1] * St[1] + St[2] * St[2];
    const double big = std::sqrt(0.5 * ((a + c) + std::sqrt((a - c) * (a - c) + 4 * b * b)));
    sum_l2 += 0.5 * (a + c) * area3;
    per_triangle.emplace_back(0.5 * (a + c), area3);
    if (per_triangle_l2) (*per_triangle_l2)[t] = float(std::sqrt(0.5 * (a + c)));  // raw, for now
    s.linf_raw = std::max(s.linf_raw, big);
    s.surface_area += area3;
    s.uv_area += A;
    ++s.triangles;
  }
  const double all_area = s.surface_area + s.flipped_area;
  s.flipped_area_fraction = all_area > 0 ? s.flipped_area / all_area : 0;
  if (s.triangles == 0) {
    if (s.flipped > 0) s.l2_median_flips_infinite = std::numeric_limits<double>::infinity();
    return s;
  }
  s.l2_raw = std::sqrt(sum_l2 / s.surface_area);
  const double factor = std::sqrt(s.uv_area / s.surface_area);
  s.l2 = s.l2_raw * factor;
  s.linf = s.linf_raw * factor;
  if (per_triangle_l2)
    for (float& x : *per_triangle_l2)
      if (std::isfinite(x)) x = float(double(x) * factor);
  std::sort(per_triangle.begin(), per_triangle.end());
  // The flipped triangles sort last (infinite stretch): the median over all the area is where
  // the counted ones' running area reaches half of it, if they reach it.
  s.l2_median_flips_infinite = std::numeric_limits<double>::infinity();
  double area = 0;
  for (const auto& [l2sq, a3] : per_triangle) {
    area += a3;
    if (area >= 0.5 * all_area) {
      s.l2_median_flips_infinite = std::sqrt(l2sq) * factor;
      break;
    }
  }
  area = 0;
  double sum = 0;
  bool median_set = false;
  for (const auto& [l2sq, a3] : per_triangle) {
    if (!median_set && area + a3 >= 0.5 * s.surface_area) {
      s.l2_median = std::sqrt(l2sq) * factor;
      median_set = true;
    }
    if (area + a3 > 0.999 * s.surface_area) break;
    area += a3;
    sum += l2sq * a3;
  }
  s.l2_trimmed = area > 0 ? std::sqrt(sum / area) * factor : s.l2;
  return s;
}

}  // namespace strata::eval
