// Steps 1-5 end to end (strata::parametrize_volume) on the real scans with the issue's layers of
// interest: seconds per stage, the quality report, and the process's peak resident memory after
// each row.  The cranium row is the issue's goal (at most 20 s and 4 GB on 2 cores).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "bench_util.h"
#include "strata/param/pipeline.h"
#include "strata/util/memory.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "strata/volume/resample.h"

using namespace strata;

namespace {

using strata::bench::peak_rss_mib;

struct Scan {
  std::string name, file, outer, layer;
  MaskOptions outer_clean;
  int layer_close = 0;
  int skeleton_open = 0;
  int downsample = 1;  ///< strata parametrize --downsample: masks made here, parametrized coarser
  bool hold_cut_uv = false;          ///< ParamOptions::hold_cut_uv (the paper's reading of step 3)
  bool skeleton_from_layer = false;  ///< PipelineOptions::skeleton_from_layer
  bool turns_by_angle = false;       ///< BoundaryUvOptions::choose_turns off (before session 18)
  bool search_open = false;          ///< --skeleton-open auto (skeleton_open: the first radius)
};

void row(const std::filesystem::path& shared, const Scan& s) {
  const auto path = shared / s.file;
  if (!std::filesystem::exists(path)) return;
  const Volume v = read_volume(path);
  const Mask outer = clean_mask(classify(v, parse_spec(s.outer)), s.outer_clean);
  LayerOfInterest layer{
      s.layer,
      clean_mask(classify(v, parse_spec(s.layer)),
                 {.largest = true, .fill_cavities = true, .close_radius = s.layer_close}),
      {}};
  Mask outer_mask = outer;
  if (s.downsample > 1) {
    // As the CLI does (apps/strata/outer.cpp, downsample_inputs).
    const Geometry coarse = coarsened(outer.geom, s.downsample);
    outer_mask = clean_mask(
        downsample_mask(outer, coarse),
        {.largest = s.outer_clean.largest, .fill_cavities = s.outer_clean.fill_cavities});
    layer.region =
        clean_mask(downsample_mask(layer.region, coarse), {.largest = true, .fill_cavities = true});
  }
  PipelineOptions opt;
  opt.skeleton.open_radius = s.skeleton_open;
  opt.param.hold_cut_uv = s.hold_cut_uv;
  opt.skeleton_from_layer = s.skeleton_from_layer;
  opt.param.boundary.choose_turns = !s.turns_by_angle;
  opt.search_open = s.search_open;
  const PipelineResult r = parametrize_volume(outer_mask, {layer}, opt);
  std::string name = s.name;
  if (s.search_open) {
    char buf[96];
    std::snprintf(buf, sizeof buf, ": radius %d of %zu tried, the others' steps 1-3 %.2f s",
                  r.skeleton_open, r.opening_tries.size(), r.seconds_search);
    name += buf;
  }
  const ParamVolume& p = r.param;
  std::size_t voxels = 0;
  for (auto x : outer_mask.data) voxels += x;
  std::printf(
      "| %s | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %ld | %.3f | %.2e | %.4f | %.3f |\n",
      name.c_str(), voxels, r.seconds_skeleton, r.seconds_cut, p.seconds_boundary_uv,
      p.seconds_relax, p.seconds_adapt + p.seconds_quality,
      r.seconds_skeleton + r.seconds_cut + r.seconds_param + r.seconds_search, peak_rss_mib(),
      p.layers.empty() ? 0.0 : p.layers[0].w, p.quality.relative_residual,
      p.quality.flipped_fraction, p.quality.w_monotone_fraction);
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_pipeline [SHARED_DATA_DIR]
Steps 1-5 on the shared scans (default: ../shared/data): seconds per stage and peak memory.
See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  strata::keep_freed_memory();  // util/memory.h: no fresh page faults for reused arrays
  const std::filesystem::path shared = argc > 1 ? argv[1] : STRATA_SHARED_DATA;
  std::printf(
      "| scan (outer; layer) | voxels | skeleton s | cut s | boundary uv s | relax s | w + quality "
      "s | total s | peak RSS MiB | layer w | residual | flipped | w monotone |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  // First, so that its peak RSS is its own (the column is the process's high-water mark).
  row(shared, {"cranium CT as above, --downsample 2 (skeleton open 3 coarse voxels, the same 6 "
               "voxels of the scan)",
               "cranium-ct/cranium.nhdr",
               "iso:-142",
               "iso:226",
               {.largest = true, .fill_cavities = true, .close_radius = 6},
               3,
               3,
               2});
  // Beside it, the radius chosen by the search (strata parametrize's default): the search's
  // tries cost their steps 1-3; its fold judges the outer surface alone.
  row(shared, {"the same, --skeleton-open auto",
               "cranium-ct/cranium.nhdr",
               "iso:-142",
               "iso:226",
               {.largest = true, .fill_cavities = true, .close_radius = 6},
               3,
               0,
               2,
               false,
               false,
               false,
               true});
  row(shared, {"tooth CT (iso:500 --largest --fill-cavities; iso:750, layer close 3)",
               "tooth-ct/tooth.nhdr",
               "iso:500",
               "iso:750",
               {.largest = true, .fill_cavities = true},
               3,
               0});
  // A forked seam tree: the dentin's skeleton (4 forks), each fork's turns chosen by the tour's
  // spread against the paths' angles alone (boundary_uv.h).
  for (const bool by_angle : {true, false})
    row(shared, {by_angle ? "the same, --skeleton-from-layer, turns by the paths' angles alone"
                          : "the same, --skeleton-from-layer (turns by the tour's spread)",
                 "tooth-ct/tooth.nhdr",
                 "iso:500",
                 "iso:750",
                 {.largest = true, .fill_cavities = true},
                 3,
                 0,
                 1,
                 false,
                 true,
                 by_angle});
  row(shared, {"cranium CT (skin iso:-142 --largest --fill-cavities --close 6, skeleton open 6; "
               "bone iso:226, layer close 3)",
               "cranium-ct/cranium.nhdr",
               "iso:-142",
               "iso:226",
               {.largest = true, .fill_cavities = true, .close_radius = 6},
               3,
               6});
  // The same with the cut's uv held (the paper's reading; step 4's cost of the seam's jump).
  row(shared, {"the same, --hold-cut-uv",
               "cranium-ct/cranium.nhdr",
               "iso:-142",
               "iso:226",
               {.largest = true, .fill_cavities = true, .close_radius = 6},
               3,
               6,
               1,
               true});
  return 0;
}
