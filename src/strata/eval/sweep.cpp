#include "strata/eval/sweep.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include "strata/cut/volumetric_cut.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"

namespace strata::eval {

namespace {

/// The projection plane: the two axes other than the mask's thinnest (by bounding box).
struct Projection {
  int axis = 2, a = 0, b = 1;  ///< projected along `axis`; image x = a, image y = b (up)
  Index3 lo{0, 0, 0}, hi{0, 0, 0};
};

Projection choose_projection(const Mask& m) {
  Projection p;
  const Index3& d = m.geom.dims;
  p.lo = {d[0], d[1], d[2]};
  p.hi = {-1, -1, -1};
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i)
        if (m(i, j, k)) {
          const Index3 v{i, j, k};
          for (std::size_t c = 0; c < 3; ++c) {
            p.lo[c] = std::min(p.lo[c], v[c]);
            p.hi[c] = std::max(p.hi[c], v[c]);
          }
        }
  std::size_t thin = 0;
  for (std::size_t c = 1; c < 3; ++c)
    if (p.hi[c] - p.lo[c] < p.hi[thin] - p.lo[thin]) thin = c;
  p.axis = int(thin);
  p.a = int((thin + 1) % 3);
  p.b = int((thin + 2) % 3);
  if (p.a > p.b) std::swap(p.a, p.b);
  return p;
}

// Image rows from the top, the plot's y from the bottom.
void blend_y_up(render::Image& img, int x, int y, const std::array<int, 3>& rgb, double alpha) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  std::uint8_t* px = img.at(x, img.height - 1 - y);  // y up
  for (int c = 0; c < 3; ++c)
    px[c] = std::uint8_t(std::lround((1 - alpha) * px[c] + alpha * rgb[std::size_t(c)]));
}

render::Image draw(const Mask& mask, const Projection& p, const SkeletonTree& tree,
                   const CutGeometry* cut, int scale) {
  const Index3& d = mask.geom.dims;
  const auto A = std::size_t(p.a), B = std::size_t(p.b), C = std::size_t(p.axis);
  render::Image img{int(d[A]) * scale, int(d[B]) * scale,
                    std::vector<std::uint8_t>(std::size_t(d[A] * d[B]) * scale * scale * 4, 255)};
  // Silhouette.
  for (std::int64_t y = 0; y < d[B]; ++y)
    for (std::int64_t x = 0; x < d[A]; ++x) {
      bool any = false;
      for (std::int64_t z = 0; z < d[C] && !any; ++z) {
        Index3 v{};
        v[A] = x;
        v[B] = y;
        v[C] = z;
        any = mask(v[0], v[1], v[2]) != 0;
      }
      if (!any) continue;
      for (int sy = 0; sy < scale; ++sy)
        for (int sx = 0; sx < scale; ++sx)
          blend_y_up(img, int(x) * scale + sx, int(y) * scale + sy, {190, 190, 190}, 1.0);
    }
  // Cut geometry: each triangle filled once (overlaps look darker, as in a translucent sheet).
  if (cut) {
    for (const auto& t : cut->triangles) {
      std::array<std::array<double, 2>, 3> q{};
      for (std::size_t k = 0; k < 3; ++k) {
        const Vec3& v = cut->vertices[std::size_t(t[k])];
        q[k] = {(v[A] + 0.5) * scale, (v[B] + 0.5) * scale};
      }
      const double x0 = std::floor(std::min({q[0][0], q[1][0], q[2][0]}));
      const double x1 = std::ceil(std::max({q[0][0], q[1][0], q[2][0]}));
      const double y0 = std::floor(std::min({q[0][1], q[1][1], q[2][1]}));
      const double y1 = std::ceil(std::max({q[0][1], q[1][1], q[2][1]}));
      const double area =
          (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]);
      if (std::abs(area) < 1e-12) continue;
      for (double y = y0; y <= y1; ++y)
        for (double x = x0; x <= x1; ++x) {
          const double px = x + 0.5, py = y + 0.5;
          double w[3];
          for (std::size_t k = 0; k < 3; ++k) {
            const auto& u = q[(k + 1) % 3];
            const auto& v = q[(k + 2) % 3];
            w[k] = ((u[0] - px) * (v[1] - py) - (v[0] - px) * (u[1] - py)) / area;
          }
          if (w[0] >= 0 && w[1] >= 0 && w[2] >= 0)
            blend_y_up(img, int(x), int(y), {40, 90, 220}, 0.3);
        }
    }
  }
  // Skeleton voxels.
  for (const Index3& v : tree.all_voxels())
    for (int sy = 0; sy < scale; ++sy)
      for (int sx = 0; sx < scale; ++sx)
        blend_y_up(img, int(v[A]) * scale + sx, int(v[B]) * scale + sy, {220, 30, 30}, 1.0);
  return img;
}

}  // namespace

std::vector<SweepCell> skeleton_sweep(const Mask& mask, const std::vector<SweepSetting>& settings,
                                      int scale) {
  if (scale < 1) throw InputError("sweep", "image scale must be at least 1");
  const Projection p = choose_projection(mask);
  std::vector<SweepCell> cells;
  for (const SweepSetting& setting : settings) {
    const int m = setting.order;
    const double div = setting.divergence_percent;
    const auto t0 = std::chrono::steady_clock::now();
    SweepCell c;
    c.order = m;
    c.divergence_percent = div;
    SkeletonOptions so;
    so.order = m;
    so.divergence_percent = div;
    const SkeletonResult sk = curve_skeleton(mask, so);
    c.leaves = sk.tree.leaves();
    c.forks = sk.tree.forks();
    c.branches = sk.tree.branches.size();
    const std::vector<Index3> voxels = sk.tree.all_voxels();
    c.skeleton_voxels = voxels.size();
    for (const Index3& v : voxels) c.outside_voxels += mask.at_or(v[0], v[1], v[2], 0) ? 0 : 1;
    try {
      const Cut cut = volumetric_cut(mask, sk.tree);
      c.cut_triangles = cut.geometry.triangles.size();
      c.image = draw(mask, p, sk.tree, &cut.geometry, scale);
    } catch (const InputError& e) {
      c.error = e.what();  // e.g. no seam tree isomorphic to this skeleton tree
      c.image = draw(mask, p, sk.tree, nullptr, scale);
    }
    c.seconds = seconds_since(t0);
    cells.push_back(std::move(c));
  }
  return cells;
}

}  // namespace strata::eval
