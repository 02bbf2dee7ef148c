#include "strata/render/analytic_uvw.h"

#include <cmath>
#include <numbers>

#include "strata/util/error.h"

namespace strata::render {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// Angle of (x, y) in [0, 1): 0 on the +x half plane, where the seam lies.
double turn(double x, double y) {
  double a = std::atan2(y, x) / kTwoPi;
  if (a < 0) a += 1.0;
  return a >= 1.0 ? 0.0 : a;
}

}  // namespace

UvwVolume analytic_uvw(PhantomKind kind, const PhantomOptions& opt) {
  if (kind != PhantomKind::sphere && kind != PhantomKind::onion && kind != PhantomKind::cylinder)
    throw InputError("uvw", "no analytic parametrization for the " + std::string(to_string(kind)) +
                                " phantom (expected sphere, onion or cylinder)");
  const Phantom p = make_phantom(kind, opt);
  const auto& outer = p.facts["layers"][0];
  const Vec3 c = outer["center"].get<Vec3>();
  const double R = outer["radius"].get<double>();
  const double half_h = kind == PhantomKind::cylinder ? outer["height"].get<double>() / 2 : R;
  const PhantomDistance dist = phantom_distance_field(kind, opt);
  UvwVolume out;
  out.geom = p.volume.geom;
  out.data.resize(out.geom.voxel_count());
  const Index3 n = out.geom.dims;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const Vec3 q{double(i), double(j), double(k)};
        const double x = q[0] - c[0], y = q[1] - c[1], z = q[2] - c[2];
        double u = turn(x, y), v = 0, w = 0;
        if (kind == PhantomKind::cylinder) {
          v = std::clamp(0.5 + z / (2 * half_h), 0.0, 1.0);
          w = std::hypot(x, y) / R;
        } else {
          const double r = std::sqrt(x * x + y * y + z * z);
          v = r > 0 ? std::acos(std::clamp(z / r, -1.0, 1.0)) / std::numbers::pi : 0.5;
          w = r / R;
        }
        // Valid across the whole one-voxel ramp of the outer boundary, so that the filter has
        // valid corners all around the iso-surface at 500.
        const float valid = dist(0, q) <= 1.0 ? 1.0f : 0.0f;
        out.data[out.geom.linear(i, j, k)] = {float(u), float(v), float(std::min(w, 1.0)), valid};
      }
  return out;
}

}  // namespace strata::render
