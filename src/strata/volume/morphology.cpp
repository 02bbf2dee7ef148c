#include "strata/volume/morphology.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "strata/util/error.h"

namespace strata {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// One 1-D pass of the Felzenszwalb-Huttenlocher transform, in place on the line
// d[0], d[stride], ..., d[(n-1)*stride]:  d'(q) = min_p (q - p)^2 + d(p).
// Only finite samples are parabolas (so "no site" is exact infinity, not a large constant).
// With `border_sites`, positions -1 and n are extra sites of value 0: this is exactly the
// transform of the grid padded by one background layer, without allocating the padding.
struct LinePass {
  std::vector<double> f;        // input line
  std::vector<std::int64_t> v;  // parabola apexes
  std::vector<double> z;        // envelope breakpoints
  void run(float* d, std::int64_t n, std::int64_t stride, bool border_sites) {
    f.resize(static_cast<std::size_t>(n));
    v.resize(static_cast<std::size_t>(n) + 2);
    z.resize(static_cast<std::size_t>(n) + 3);
    for (std::int64_t q = 0; q < n; ++q) f[q] = d[q * stride];
    auto val = [&](std::int64_t p) { return (p < 0 || p >= n) ? 0.0 : f[p]; };
    std::int64_t k = -1;
    auto add = [&](std::int64_t q) {
      const double fq = val(q);
      if (!std::isfinite(fq)) return;
      const double qq = static_cast<double>(q);
      while (k >= 0) {
        const double p = static_cast<double>(v[k]);
        const double s = ((fq + qq * qq) - (val(v[k]) + p * p)) / (2 * qq - 2 * p);
        if (s > z[k]) {
          ++k;
          v[k] = q;
          z[k] = s;
          z[k + 1] = std::numeric_limits<double>::infinity();
          return;
        }
        --k;
      }
      k = 0;
      v[0] = q;
      z[0] = -std::numeric_limits<double>::infinity();
      z[1] = std::numeric_limits<double>::infinity();
    };
    if (border_sites) add(-1);
    for (std::int64_t q = 0; q < n; ++q) add(q);
    if (border_sites) add(n);
    if (k < 0) return;  // no site on this line: stays infinite
    std::int64_t j = 0;
    for (std::int64_t q = 0; q < n; ++q) {
      const double qq = static_cast<double>(q);
      while (z[j + 1] < qq) ++j;
      const double dq = qq - static_cast<double>(v[j]);
      d[q * stride] = static_cast<float>(dq * dq + val(v[j]));
    }
  }
};

// Squared EDT to the voxels where (m != 0) == site_value; optionally the outside is all sites.
Grid<float> squared_edt(const Mask& m, bool site_value, bool border_sites) {
  Grid<float> d(m.geom, kInf);
  for (std::size_t n = 0; n < m.size(); ++n)
    if ((m.data[n] != 0) == site_value) d.data[n] = 0.0f;
  const auto [nx, ny, nz] = m.dims();
  LinePass pass;
  float* p = d.data.data();
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j) pass.run(p + nx * (j + ny * k), nx, 1, border_sites);
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t i = 0; i < nx; ++i) pass.run(p + i + nx * ny * k, ny, nx, border_sites);
  for (std::int64_t j = 0; j < ny; ++j)
    for (std::int64_t i = 0; i < nx; ++i) pass.run(p + i + nx * j, nz, nx * ny, border_sites);
  return d;
}

void check_radius(int r, const char* op) {
  if (r < 0)
    throw InputError(std::string(op) + " radius", "must be >= 0 voxels, got " + std::to_string(r));
}

Mask threshold(const Grid<float>& sq, bool keep_le, double limit) {
  Mask out(sq.geom, 0);
  for (std::size_t n = 0; n < sq.size(); ++n)
    out.data[n] = ((sq.data[n] <= limit) == keep_le) ? 1 : 0;
  return out;
}

// Neighbour offsets of the given connectivity.
std::vector<Index3> neighbour_offsets(int connectivity) {
  if (connectivity != 6 && connectivity != 18 && connectivity != 26)
    throw std::invalid_argument("connectivity must be 6, 18 or 26, got " +
                                std::to_string(connectivity));
  std::vector<Index3> off;
  for (std::int64_t c = -1; c <= 1; ++c)
    for (std::int64_t b = -1; b <= 1; ++b)
      for (std::int64_t a = -1; a <= 1; ++a) {
        const int nonzero = (a != 0) + (b != 0) + (c != 0);
        if (nonzero == 0) continue;
        if (connectivity == 6 && nonzero > 1) continue;
        if (connectivity == 18 && nonzero > 2) continue;
        off.push_back({a, b, c});
      }
  return off;
}

}  // namespace

Grid<float> squared_distance_to_mask(const Mask& m) { return squared_edt(m, true, false); }

Grid<float> distance_to_mask(const Mask& m) {
  Grid<float> d = squared_distance_to_mask(m);
  for (float& x : d.data) x = std::sqrt(x);
  return d;
}

Grid<float> signed_distance(const Mask& m) {
  Grid<float> out = distance_to_mask(m);
  if (std::none_of(m.data.begin(), m.data.end(), [](std::uint8_t x) { return x != 0; }))
    return out;  // empty mask: +infinity everywhere
  const Grid<float> in = squared_edt(m, false, true);
  for (std::size_t n = 0; n < m.size(); ++n)
    if (m.data[n] != 0) out.data[n] = -std::sqrt(in.data[n]);
  return out;
}

Mask dilate(const Mask& m, int r) {
  check_radius(r, "dilate");
  if (r == 0) return m;
  return threshold(squared_distance_to_mask(m), true, double(r) * r);
}

Mask erode(const Mask& m, int r) {
  check_radius(r, "erode");
  if (r == 0) return m;
  return threshold(squared_edt(m, false, true), false, double(r) * r);
}

Mask open(const Mask& m, int r) {
  check_radius(r, "open");
  return dilate(erode(m, r), r);
}

Mask close(const Mask& m, int r) {
  check_radius(r, "close");
  if (r == 0) return m;
  // Pad by r: the dilation may grow up to r past the border, and the erosion must see it there.
  // Sites beyond the padding are farther than r from every original voxel, so this is exact.
  Geometry pg;
  pg.dims = {m.dims()[0] + 2 * r, m.dims()[1] + 2 * r, m.dims()[2] + 2 * r};
  Mask padded(pg, 0);
  const auto [nx, ny, nz] = m.dims();
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) padded(i + r, j + r, k + r) = m(i, j, k);
  const Mask closed = erode(dilate(padded, r), r);
  Mask out(m.geom, 0);
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) out(i, j, k) = closed(i + r, j + r, k + r);
  return out;
}

Mask fill_cavities(const Mask& m) {
  // Flood the background from the border (6-connected); what the flood misses is enclosed.
  const auto [nx, ny, nz] = m.dims();
  Mask reached(m.geom, 0);
  std::vector<std::size_t> queue;
  auto push = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const std::size_t n = m.geom.linear(i, j, k);
    if (m.data[n] == 0 && reached.data[n] == 0) {
      reached.data[n] = 1;
      queue.push_back(n);
    }
  };
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1) push(i, j, k);
  const auto offsets = neighbour_offsets(6);
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const auto [i, j, k] = m.geom.unlinear(queue[head]);
    for (const auto& o : offsets)
      if (m.geom.contains(i + o[0], j + o[1], k + o[2])) push(i + o[0], j + o[1], k + o[2]);
  }
  Mask out(m.geom, 0);
  for (std::size_t n = 0; n < m.size(); ++n) out.data[n] = (m.data[n] != 0 || !reached.data[n]);
  return out;
}

Labeling label_components(const Mask& m, int connectivity) {
  const auto offsets = neighbour_offsets(connectivity);
  Labeling result{Grid<std::int32_t>(m.geom, 0), {}};
  auto& labels = result.labels.data;
  std::vector<std::size_t> queue;
  for (std::size_t seed = 0; seed < m.size(); ++seed) {
    if (m.data[seed] == 0 || labels[seed] != 0) continue;
    const auto label = static_cast<std::int32_t>(result.sizes.size() + 1);
    queue.assign(1, seed);
    labels[seed] = label;
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const auto [i, j, k] = m.geom.unlinear(queue[head]);
      for (const auto& o : offsets) {
        const std::int64_t a = i + o[0], b = j + o[1], c = k + o[2];
        if (!m.geom.contains(a, b, c)) continue;
        const std::size_t n = m.geom.linear(a, b, c);
        if (m.data[n] != 0 && labels[n] == 0) {
          labels[n] = label;
          queue.push_back(n);
        }
      }
    }
    result.sizes.push_back(queue.size());
  }
  return result;
}

Mask largest_component(const Mask& m) {
  const Labeling lab = label_components(m, 26);
  Mask out(m.geom, 0);
  if (lab.sizes.empty()) return out;
  std::size_t best = 0;
  for (std::size_t l = 1; l < lab.sizes.size(); ++l)
    if (lab.sizes[l] > lab.sizes[best]) best = l;
  const auto keep = static_cast<std::int32_t>(best + 1);
  for (std::size_t n = 0; n < m.size(); ++n) out.data[n] = lab.labels.data[n] == keep;
  return out;
}

Grid<float> depth_in(const Mask& m) {
  Mask background(m.geom);
  for (std::size_t n = 0; n < m.size(); ++n) background.data[n] = !m.data[n];
  return distance_to_mask(background);
}

}  // namespace strata
