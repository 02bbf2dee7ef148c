#pragma once
// Sander, Snyder, Gortler, Hoppe, "Texture Mapping Progressive Meshes" (SIGGRAPH 2001): the L2 and
// L-infinity texture stretch of a parametrized triangle mesh (docs/algorithms.md §4), the metric
// of the paper's Table 1 (§5.2).
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "strata/volume/grid.h"

namespace strata::eval {

using Vec2 = std::array<double, 2>;

struct Stretch {
  /// Normalised so that 1 is the lower bound (reached by a global similarity only): the raw values
  /// times sqrt(sum |A| / sum A'), the parametric domain rescaled to the surface's area.
  double l2 = 0, linf = 0;
  /// As the map comes, with uv as produced (the numbers of the paper's Table 1).
  double l2_raw = 0, linf_raw = 0;
  std::size_t flipped = 0;     ///< A <= 0 (after the global orientation, see sander_stretch)
  std::size_t degenerate = 0;  ///< surface area below 1e-12: skipped
  std::size_t triangles = 0;   ///< counted in the sums
  double surface_area = 0, uv_area = 0;  ///< over the counted triangles
  bool mirrored = false;                 ///< the uv map was reflected (total signed uv area < 0)
  /// Robust companions (normalised like l2): L2(M) without the worst 0.1 % of the surface area
  /// (by L2(T)), and the area-weighted median of L2(T).  L2(M) is a mean of squares weighted by
  /// A', and a near-degenerate uv triangle has L2(T)^2 ~ 1 / A^2, so a handful of triangles can
  /// decide it; these two show whether they do.
  double l2_trimmed = 0, l2_median = 0;
  /// Surface area of the flipped triangles, and its fraction of the counted and flipped area.
  double flipped_area = 0, flipped_area_fraction = 0;
  /// The area-weighted median of L2(T) over the counted and the flipped triangles, a flipped
  /// one counting as infinite stretch, as Sander et al. define it (normalised like l2; infinite
  /// when flipped triangles hold more than half the area).  The fair robust figure across methods:
  /// l2_median leaves the flipped triangles out, which favours a map that flips many.
  double l2_median_flips_infinite = 0;
};

/// Stretch of the map uv -> p over the triangles `tris` (those with use[t] false, when `use` is
/// given, are skipped).  S is the map from texture to surface, so L2 and Linf grow where a texel
/// covers much surface.  A parametrization may come mirrored (its orientation is a convention of
/// the method, not a flaw): when the total signed uv area is negative, every A is negated
/// first.  Triangles with A <= 0 then are flipped: counted, and left out of the sums (Sander et
/// al. give them infinite stretch).
/// `per_triangle` (if given) receives each triangle's L2(T), normalised like `l2` (so that the
/// area-weighted root mean square of the finite values is `l2`): +infinity for a flipped
/// triangle, NaN for a skipped or degenerate one.  The figure to colour a mesh by, to see where
/// a map stretches.
Stretch sander_stretch(const std::vector<Vec3>& p, const std::vector<Vec2>& uv,
                       const std::vector<std::array<std::int32_t, 3>>& tris,
                       const std::vector<bool>* use = nullptr,
                       std::vector<float>* per_triangle = nullptr);

}  // namespace strata::eval
