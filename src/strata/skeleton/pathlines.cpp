#include "strata/skeleton/pathlines.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <unordered_map>

#include "strata/volume/morphology.h"
#include "strata/volume/vec3.h"

namespace strata {

namespace {

Vec3 axpy(const Vec3& a, double s, const Vec3& d) {
  return {a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]};
}

/// Points of earlier pathlines, bucketed by voxel for the "reached the skeleton" test.
class PointIndex {
 public:
  void add(const Vec3& p) { buckets_[key(cell(p))].push_back(p); }
  std::optional<Vec3> near(const Vec3& p, double r) const {
    const Index3 c = cell(p);
    std::optional<Vec3> best;
    double best_d = r;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = buckets_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == buckets_.end()) continue;
          for (const auto& q : it->second) {
            const double d = norm(sub(p, q));
            if (d <= best_d) {
              best_d = d;
              best = q;
            }
          }
        }
    return best;
  }

 private:
  static Index3 cell(const Vec3& p) {
    return {std::llround(p[0]), std::llround(p[1]), std::llround(p[2])};
  }
  static std::uint64_t key(const Index3& c) {
    return (static_cast<std::uint64_t>(c[0] + 0x100000) << 42) ^
           (static_cast<std::uint64_t>(c[1] + 0x100000) << 21) ^
           static_cast<std::uint64_t>(c[2] + 0x100000);
  }
  std::unordered_map<std::uint64_t, std::vector<Vec3>> buckets_;
};

struct Tracer {
  const PotentialField& field;
  std::vector<CriticalPoint>& critical;
  PointIndex& skeleton;
  const PathlineOptions& opt;

  bool inside(const Vec3& p) const {
    return field.inside_at(std::llround(p[0]), std::llround(p[1]), std::llround(p[2]));
  }

  Vec3 direction(const Vec3& p) const { return unit(field.at(p)); }

  /// One RK4 step of length h along the normalized field (each stage renormalized).
  Vec3 rk4(const Vec3& p, double h) const {
    const Vec3 k1 = direction(p);
    const Vec3 k2 = direction(axpy(p, h / 2, k1));
    const Vec3 k3 = direction(axpy(p, h / 2, k2));
    const Vec3 k4 = direction(axpy(p, h, k3));
    Vec3 d{};
    for (int a = 0; a < 3; ++a) d[a] = k1[a] + 2 * k2[a] + 2 * k3[a] + k4[a];
    return axpy(p, h, unit(d));
  }

  /// The critical point within the capture radius of p (not `origin`), if any.
  int critical_near(const Vec3& p, int origin, const Vec3* ahead) const {
    for (std::size_t c = 0; c < critical.size(); ++c) {
      if (static_cast<int>(c) == origin) continue;
      const Vec3 d = sub(critical[c].pos, p);
      if (norm(d) > opt.capture_radius) continue;
      if (ahead && dot(d, *ahead) <= 0) continue;
      return static_cast<int>(c);
    }
    return -1;
  }

  /// Follows the field from `start`; returns the points (start first).  `origin` is the critical
  /// point the line is seeded at (-1 for a divergence seed, which may join earlier lines).
  std::vector<Vec3> follow(const Vec3& start, const Vec3* initial_dir, int origin) {
    std::vector<Vec3> pts{start};
    double step = opt.min_step;
    Vec3 prev_dir = initial_dir ? unit(*initial_dir) : direction(start);
    Vec3 p = initial_dir ? axpy(start, step, prev_dir) : start;
    if (initial_dir) pts.push_back(p);
    for (int it = 0; it < opt.max_steps; ++it) {
      if (!inside(p)) return pts;
      if (origin < 0 && it > 0) {
        if (auto q = skeleton.near(p, opt.capture_radius)) {
          pts.push_back(*q);
          return pts;
        }
      }
      const int c = critical_near(p, origin, it == 0 && initial_dir ? initial_dir : nullptr);
      if (c >= 0) {
        pts.push_back(critical[c].pos);
        return pts;
      }
      const Vec3 next = rk4(p, step);
      const Vec3 dir = unit(sub(next, p));
      const double cosang = dot(dir, prev_dir);
      if (norm(sub(next, p)) < 1e-12) return pts;  // stuck
      if (cosang < -0.99) {
        // The field reversed: an undetected zero lies between p and next.  Insert a pseudo
        // critical point there (classified like any other) and end the line at it.
        const Vec3 mid = axpy(p, 0.5, sub(next, p));
        critical.push_back(classify_critical_point(field, mid));
        pts.push_back(mid);
        return pts;
      }
      if (cosang > std::cos(10.0 * M_PI / 180.0))
        step = std::min(step * 2, opt.max_step);
      else if (cosang < std::cos(70.0 * M_PI / 180.0))
        step = std::max(step / 2, opt.min_step);
      prev_dir = dir;
      p = next;
      pts.push_back(p);
    }
    return pts;
  }
};

}  // namespace

std::vector<Vec3> divergence_seeds(const PotentialField& field, double percent,
                                   double medial_tolerance, bool ridge) {
  const auto& d = field.geom.dims;
  Mask object(field.geom);
  object.data = field.inside;
  const Grid<float> depth = depth_in(object);
  // On the medial ridge the distance to the background does not grow toward any neighbour
  // (by more than half a voxel, for axes that pass between voxel centres); off it, it grows by
  // about one voxel toward the ridge.  A sphere's ridge is its centre only; a limb's is its axis.
  auto medial = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    float best = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          best = std::max(best, depth.at_or(i + dx, j + dy, k + dz, 0.0f));
    return best - depth(i, j, k) <= medial_tolerance;
  };
  std::vector<double> div(field.force.size(), 0.0);
  std::vector<std::uint8_t> deep(field.force.size(), 0);
  for (std::int64_t k = 1; k + 1 < d[2]; ++k)
    for (std::int64_t j = 1; j + 1 < d[1]; ++j)
      for (std::int64_t i = 1; i + 1 < d[0]; ++i) {
        if (!field.inside_at(i, j, k)) continue;
        bool all = true;
        for (int dz = -1; dz <= 1 && all; ++dz)
          for (int dy = -1; dy <= 1 && all; ++dy)
            for (int dx = -1; dx <= 1 && all; ++dx) all = field.inside_at(i + dx, j + dy, k + dz);
        const std::size_t n = field.geom.linear(i, j, k);
        deep[n] = all;
        div[n] = divergence_at(field, {double(i), double(j), double(k)});
      }
  std::vector<std::pair<double, std::size_t>> minima;
  for (std::int64_t k = 1; k + 1 < d[2]; ++k)
    for (std::int64_t j = 1; j + 1 < d[1]; ++j)
      for (std::int64_t i = 1; i + 1 < d[0]; ++i) {
        const std::size_t n = field.geom.linear(i, j, k);
        if (!deep[n]) continue;
        // A ridge minimum: not above its 8 neighbours in the lattice plane across the
        // flow (normal to the field's dominant axis).  Along a limb the flow converges onto the
        // axis from the sides, so every axis voxel is such a minimum even though the divergence
        // keeps falling toward the limb's sink (where a 26-neighbour minimum would be the only
        // one); this is what extends the level 1 skeleton along tubular parts.
        const Vec3& fv = field.force[n];
        int axis = 0;
        for (int a = 1; a < 3; ++a)
          if (std::abs(fv[a]) > std::abs(fv[axis])) axis = a;
        bool minimum = true;
        for (int u = -1; u <= 1 && minimum; ++u)
          for (int w = -1; w <= 1 && minimum; ++w) {
            if (!u && !w) continue;
            std::int64_t o[3] = {0, 0, 0};
            o[(axis + 1) % 3] = u;
            o[(axis + 2) % 3] = w;
            if (!ridge) {
              // 26-neighbour local minimum (pfSkel's "locmin"): checked below instead.
              break;
            }
            // Not strict: an axis between voxel centres has 2 or 4 equally deep voxels around it.
            minimum = div[n] <= div[field.geom.linear(i + o[0], j + o[1], k + o[2])];
          }
        if (!ridge)
          for (int dz = -1; dz <= 1 && minimum; ++dz)
            for (int dy = -1; dy <= 1 && minimum; ++dy)
              for (int dx = -1; dx <= 1 && minimum; ++dx)
                if (dx || dy || dz)
                  minimum = div[n] < div[field.geom.linear(i + dx, j + dy, k + dz)];
        if (minimum && (medial_tolerance < 0 || medial(i, j, k))) minima.push_back({div[n], n});
      }
  std::sort(minima.begin(), minima.end());
  const auto take = static_cast<std::size_t>(
      std::floor(static_cast<double>(minima.size()) * std::clamp(percent, 0.0, 100.0) / 100.0));
  std::vector<Vec3> seeds;
  for (std::size_t s = 0; s < take; ++s) {
    const Index3 ijk = field.geom.unlinear(minima[s].second);
    seeds.push_back({double(ijk[0]), double(ijk[1]), double(ijk[2])});
  }
  return seeds;
}

Pathlines trace_pathlines(const PotentialField& field, std::vector<CriticalPoint> critical,
                          const std::vector<Vec3>& seeds, const PathlineOptions& opt) {
  Pathlines out;
  PointIndex skeleton;
  Tracer tracer{field, critical, skeleton, opt};
  // Level 0: two pathlines per positive real eigen-direction of each saddle.
  const std::size_t n_critical = critical.size();
  for (std::size_t c = 0; c < n_critical; ++c) {
    if (critical[c].kind != CriticalKind::saddle) continue;
    for (int e = 0; e < 3; ++e) {
      if (!critical[c].real[e] || critical[c].eigenvalues[e] <= 0) continue;
      for (double sgn : {1.0, -1.0}) {
        const Vec3 dir{sgn * critical[c].eigenvectors[e][0], sgn * critical[c].eigenvectors[e][1],
                       sgn * critical[c].eigenvectors[e][2]};
        const Vec3 start = critical[c].pos;
        auto pts = tracer.follow(start, &dir, static_cast<int>(c));
        if (pts.size() < 2) continue;
        for (const auto& p : pts) skeleton.add(p);
        out.level0.push_back({std::move(pts)});
      }
    }
  }
  // Level 1: divergence seeds, which end where they reach the skeleton traced so far.
  for (const auto& s : seeds) {
    auto pts = tracer.follow(s, nullptr, -1);
    if (pts.size() < opt.min_points) continue;
    for (const auto& p : pts) skeleton.add(p);
    out.level1.push_back({std::move(pts)});
  }
  out.critical = std::move(critical);
  return out;
}

}  // namespace strata
