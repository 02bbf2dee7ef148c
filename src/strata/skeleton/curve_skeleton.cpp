#include "strata/skeleton/curve_skeleton.h"

#include <chrono>

#include "strata/util/error.h"
#include "strata/util/timing.h"
#include "strata/volume/morphology.h"

namespace strata {

SkeletonResult curve_skeleton(const Mask& outer, const SkeletonOptions& opt,
                              const ProgressFn& progress) {
  if (opt.divergence_percent < 0 || opt.divergence_percent > 100)
    throw InputError("skeleton", "divergence percentage " + std::to_string(opt.divergence_percent) +
                                     " is outside 0..100");
  if (opt.open_radius < 0)
    throw InputError("skeleton", "open radius " + std::to_string(opt.open_radius) + " is negative");
  if (opt.open_radius > 0) {
    Mask smooth = largest_component(open(outer, opt.open_radius));
    bool any = false;
    for (auto x : smooth.data) any = any || x;
    if (!any)
      throw InputError("skeleton", "opening by " + std::to_string(opt.open_radius) +
                                       " voxels removes the whole object; use a smaller radius");
    SkeletonOptions inner = opt;
    inner.open_radius = 0;
    return curve_skeleton(smooth, inner, progress);
  }
  SkeletonResult r;
  auto t = std::chrono::steady_clock::now();
  const PotentialField field = potential_field(outer,
                                               {.order = opt.order,
                                                .use_fft = opt.use_fft,
                                                .max_bytes = opt.max_bytes,
                                                .threads = opt.threads},
                                               progress);
  r.charges = field.charges;
  r.seconds_field = seconds_since(t);

  if (progress) progress("critical points", 0.0);
  t = std::chrono::steady_clock::now();
  std::vector<CriticalPoint> critical = find_critical_points(field);
  r.seconds_critical = seconds_since(t);
  if (progress) progress("critical points", 1.0);

  if (progress) progress("pathlines", 0.0);
  t = std::chrono::steady_clock::now();
  const std::vector<Vec3> seeds = divergence_seeds(field, opt.divergence_percent);
  r.seeds = seeds.size();
  Pathlines lines = trace_pathlines(field, std::move(critical), seeds, opt.pathlines);
  r.seconds_pathlines = seconds_since(t);
  r.level0_segments = lines.level0.size();
  r.level1_segments = lines.level1.size();
  if (progress) progress("pathlines", 1.0);

  if (progress) progress("skeleton tree", 0.0);
  t = std::chrono::steady_clock::now();
  std::vector<SkeletonSegment> segments = std::move(lines.level0);
  for (auto& s : lines.level1) segments.push_back(std::move(s));
  std::vector<Vec3> cps;
  for (const auto& c : lines.critical) {
    cps.push_back(c.pos);
    r.sinks += c.kind == CriticalKind::sink;
    r.saddles += c.kind == CriticalKind::saddle;
    r.sources += c.kind == CriticalKind::source;
  }
  r.tree = build_skeleton_tree(segments, cps, outer, opt.tree);
  r.critical = std::move(lines.critical);
  r.seconds_tree = seconds_since(t);
  if (progress) progress("skeleton tree", 1.0);
  return r;
}

}  // namespace strata
