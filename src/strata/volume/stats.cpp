#include "strata/volume/stats.h"

#include <algorithm>
#include <cmath>

namespace strata {

VolumeStats compute_stats(const Volume& v, std::size_t bins) {
  VolumeStats s;
  std::vector<double> x = v.as_double();
  if (x.empty()) return s;
  s.min = *std::min_element(x.begin(), x.end());
  s.max = *std::max_element(x.begin(), x.end());
  // Two-pass mean and variance in long double: exact enough for 10^9 voxels of int16.
  long double sum = 0;
  for (double a : x) {
    sum += a;
    s.nonzero += a != 0;
  }
  s.mean = static_cast<double>(sum / static_cast<long double>(x.size()));
  long double ss = 0;
  for (double a : x) ss += (a - s.mean) * (a - s.mean);
  s.stddev = std::sqrt(static_cast<double>(ss / static_cast<long double>(x.size())));
  s.histogram.assign(bins, 0);
  const double width = (s.max - s.min) / static_cast<double>(bins);
  for (double a : x) {
    std::size_t b = width > 0 ? static_cast<std::size_t>((a - s.min) / width) : 0;
    s.histogram[std::min(b, bins - 1)]++;
  }
  // Quantiles by successive nth_element on shrinking ranges (levels are increasing).
  auto first = x.begin();
  for (std::size_t q = 0; q < s.quantiles.size(); ++q) {
    const auto rank = static_cast<std::size_t>(
        std::ceil(VolumeStats::quantile_levels[q] * static_cast<double>(x.size())));
    auto nth =
        x.begin() + static_cast<std::ptrdiff_t>(std::min(rank == 0 ? 0 : rank - 1, x.size() - 1));
    std::nth_element(first, nth, x.end());
    s.quantiles[q] = *nth;
    first = nth;
  }
  return s;
}

}  // namespace strata
