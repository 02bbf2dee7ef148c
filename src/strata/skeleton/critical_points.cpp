#include "strata/skeleton/critical_points.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>

#include "strata/volume/vec3.h"

namespace strata {

namespace {

constexpr double kZero = 1e-11;

bool is_zero(const Vec3& f) {
  return std::abs(f[0]) < kZero && std::abs(f[1]) < kZero && std::abs(f[2]) < kZero;
}

/// The candidate test: for each component, the 8 corner values are not all of one strict sign.
bool sign_change(const std::array<Vec3, 8>& c) {
  for (int a = 0; a < 3; ++a) {
    bool all_pos = true, all_neg = true;
    for (const auto& v : c) {
      all_pos = all_pos && v[a] > 0;
      all_neg = all_neg && v[a] < 0;
    }
    if (all_pos || all_neg) return false;
  }
  return true;
}

/// Trilinear interpolation inside one cell from its 8 corner values (corner n = bits x, y, z).
Vec3 lerp_cell(const std::array<Vec3, 8>& c, const Vec3& t) {
  Vec3 out{};
  for (int n = 0; n < 8; ++n) {
    const double w =
        ((n & 1) ? t[0] : 1 - t[0]) * ((n & 2) ? t[1] : 1 - t[1]) * ((n & 4) ? t[2] : 1 - t[2]);
    for (int a = 0; a < 3; ++a) out[a] += w * c[n][a];
  }
  return out;
}

Eigen::Matrix3d jacobian_in_cell(const std::array<Vec3, 8>& c, const Vec3& t, double h) {
  Eigen::Matrix3d J;
  for (int b = 0; b < 3; ++b) {
    Vec3 tp = t, tm = t;
    tp[b] = std::min(1.0, t[b] + h);
    tm[b] = std::max(0.0, t[b] - h);
    const Vec3 fp = lerp_cell(c, tp), fm = lerp_cell(c, tm);
    for (int a = 0; a < 3; ++a) J(a, b) = (fp[a] - fm[a]) / (tp[b] - tm[b]);
  }
  return J;
}

/// Newton on the cell's trilinear interpolant from t0; the zero must stay inside the cell.
std::optional<Vec3> newton(const std::array<Vec3, 8>& c, Vec3 t, double h) {
  for (int it = 0; it < 20; ++it) {
    const Vec3 f = lerp_cell(c, t);
    if (is_zero(f)) return t;
    const Eigen::Matrix3d J = jacobian_in_cell(c, t, h);
    const Eigen::Vector3d d = J.fullPivLu().solve(-Eigen::Vector3d(f[0], f[1], f[2]));
    if (!d.allFinite()) return std::nullopt;
    for (int a = 0; a < 3; ++a) t[a] += d[a];
    for (int a = 0; a < 3; ++a)
      if (t[a] < -1e-9 || t[a] > 1 + 1e-9) return std::nullopt;
    if (d.norm() < 1e-10) return t;
  }
  const Vec3 f = lerp_cell(c, t);
  if (std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) < 1e-6) return t;
  return std::nullopt;
}

/// Recursive subdivision of the sub-cell [o, o + s]^3 (cell-local coordinates).
std::optional<Vec3> search(const std::array<Vec3, 8>& cell, const Vec3& o, double s, int depth,
                           int max_depth) {
  const double hs = s / 2;
  for (int n = 0; n < 8; ++n) {
    const Vec3 so{o[0] + ((n & 1) ? hs : 0), o[1] + ((n & 2) ? hs : 0), o[2] + ((n & 4) ? hs : 0)};
    std::array<Vec3, 8> sub;
    for (int m = 0; m < 8; ++m)
      sub[m] = lerp_cell(cell, {so[0] + ((m & 1) ? hs : 0), so[1] + ((m & 2) ? hs : 0),
                                so[2] + ((m & 4) ? hs : 0)});
    if (is_zero(sub[0])) return so;
    if (!sign_change(sub)) continue;
    if (depth + 1 >= max_depth) {
      const Vec3 centre{so[0] + hs / 2, so[1] + hs / 2, so[2] + hs / 2};
      if (auto r = newton(cell, centre, std::max(hs, 1e-4))) return r;
      continue;
    }
    if (auto r = search(cell, so, hs, depth + 1, max_depth)) return r;
  }
  return std::nullopt;
}

}  // namespace

CriticalPoint classify_critical_point(const PotentialField& field, const Vec3& pos, double h) {
  Eigen::Matrix3d J;
  for (int b = 0; b < 3; ++b) {
    Vec3 p = pos, m = pos;
    p[b] += h;
    m[b] -= h;
    const Vec3 fp = field.at(p), fm = field.at(m);
    for (int a = 0; a < 3; ++a) J(a, b) = (fp[a] - fm[a]) / (2 * h);
  }
  Eigen::EigenSolver<Eigen::Matrix3d> es(J);
  CriticalPoint cp;
  cp.pos = pos;
  std::array<int, 3> order{0, 1, 2};
  const auto ev = es.eigenvalues();
  std::sort(order.begin(), order.end(), [&](int a, int b) { return ev[a].real() < ev[b].real(); });
  int pos_count = 0, neg_count = 0;
  for (int i = 0; i < 3; ++i) {
    const auto lambda = ev[order[i]];
    cp.eigenvalues[i] = lambda.real();
    const double scale = std::max(1e-12, std::abs(lambda));
    // JAMA-style codes treat the real and imaginary parts of a complex pair as eigenvectors;
    // only genuinely real eigenvectors may seed pathlines (algorithms.md §1.5 pitfall).
    cp.real[i] = std::abs(lambda.imag()) <= 1e-6 * scale;
    if (cp.real[i]) {
      Eigen::Vector3d v = es.eigenvectors().col(order[i]).real();
      const double n = v.norm();
      if (n > 0) v /= n;
      cp.eigenvectors[i] = {v[0], v[1], v[2]};
    }
    if (lambda.real() > 0) ++pos_count;
    if (lambda.real() < 0) ++neg_count;
  }
  cp.kind = neg_count == 3   ? CriticalKind::sink
            : pos_count == 3 ? CriticalKind::source
                             : CriticalKind::saddle;
  return cp;
}

std::vector<CriticalPoint> find_critical_points(const PotentialField& field,
                                                const CriticalOptions& opt) {
  std::vector<CriticalPoint> out;
  const auto& d = field.geom.dims;
  for (std::int64_t k = 0; k + 1 < d[2]; ++k)
    for (std::int64_t j = 0; j + 1 < d[1]; ++j)
      for (std::int64_t i = 0; i + 1 < d[0]; ++i) {
        std::array<Vec3, 8> c;
        bool all_inside = true;
        for (int n = 0; n < 8 && all_inside; ++n) {
          const std::int64_t x = i + (n & 1), y = j + ((n >> 1) & 1), z = k + ((n >> 2) & 1);
          all_inside = field.inside_at(x, y, z);
          if (all_inside) c[n] = field.force[field.geom.linear(x, y, z)];
        }
        // Cells with an exterior corner are skipped: their zeros are artefacts of the boundary.
        if (!all_inside) continue;
        std::optional<Vec3> t;
        if (is_zero(c[0])) t = Vec3{0, 0, 0};
        if (!t && sign_change(c)) t = search(c, {0, 0, 0}, 1.0, 0, opt.max_depth);
        if (!t) continue;
        const Vec3 p = add({double(i), double(j), double(k)}, *t);
        // A zero on a shared face or corner is found from each cell that holds it.
        bool dup = false;
        for (const auto& q : out)
          dup = dup || (std::abs(q.pos[0] - p[0]) < 1e-4 && std::abs(q.pos[1] - p[1]) < 1e-4 &&
                        std::abs(q.pos[2] - p[2]) < 1e-4);
        if (!dup) out.push_back(classify_critical_point(field, p, opt.jacobian_step));
      }
  return out;
}

}  // namespace strata
