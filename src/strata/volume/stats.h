#pragma once
// Value statistics of a volume: what `strata info` prints and what a user needs to pick an
// isovalue (range, quantiles, a coarse histogram).
#include <array>
#include <cstddef>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {

struct VolumeStats {
  double min = 0, max = 0, mean = 0, stddev = 0;
  std::size_t nonzero = 0;
  /// Quantiles at the levels of `quantile_levels` (nearest-rank).
  std::array<double, 7> quantiles{};
  static constexpr std::array<double, 7> quantile_levels{0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99};
  /// `bins` equal-width bins over [min, max].
  std::vector<std::size_t> histogram;
};

VolumeStats compute_stats(const Volume& v, std::size_t bins = 16);

}  // namespace strata
