#pragma once
// The few vector operations that the stages share: on Vec3 (grid.h) positions and directions in
// index or world space, and on voxels (Index3, Mask).  One definition, so that every stage
// evaluates them in the same order (there is no floating-point contraction on this target).
#include <cmath>
#include <cstdint>

#include "strata/volume/grid.h"

namespace strata {

inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 scaled(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline double dist(const Vec3& a, const Vec3& b) { return norm(sub(a, b)); }
/// a / |a|, and the zero vector for the zero vector.
inline Vec3 unit(const Vec3& a) {
  const double n = norm(a);
  return n > 0 ? Vec3{a[0] / n, a[1] / n, a[2] / n} : Vec3{0, 0, 0};
}

/// Squared distance between two voxels.
inline std::int64_t dist2(const Index3& a, const Index3& b) {
  const std::int64_t dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

/// Whether voxel v of m is inside (false beyond the grid).
inline bool inside(const Mask& m, const Index3& v) { return m.at_or(v[0], v[1], v[2], 0) != 0; }

}  // namespace strata
