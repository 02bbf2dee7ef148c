// Step 1 end to end: the curve-skeleton of phantoms and of the cranium CT's head mask, each stage
// timed, with the peak resident memory of the process after each row.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "bench_util.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "strata/volume/phantom.h"

using namespace strata;

namespace {

using strata::bench::peak_rss_mib;

void row(const std::string& what, const Mask& m) {
  std::size_t voxels = 0;
  for (auto x : m.data) voxels += x;
  const SkeletonResult r = curve_skeleton(m);
  std::printf("| %s | %zu | %zu / %zu / %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %ld |\n",
              what.c_str(), voxels, r.tree.nodes.size(), r.tree.leaves(), r.tree.forks(),
              r.seconds_field, r.seconds_critical, r.seconds_pathlines, r.seconds_tree, r.seconds(),
              peak_rss_mib());
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_skeleton [SHARED_DATA_DIR]
Step 1 end to end (each stage timed, peak memory) on phantoms and the cranium CT's head
mask (default: ../shared/data). See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  const std::filesystem::path shared = argc > 1 ? argv[1] : STRATA_SHARED_DATA;
  std::printf(
      "| object | voxels | nodes / leaves / forks | field s | critical s | pathlines s | "
      "tree s | total s | peak RSS MiB |\n|---|---|---|---|---|---|---|---|---|\n");
  for (auto [kind, size] : {std::pair{PhantomKind::hand, 64},
                            {PhantomKind::hand, 128},
                            {PhantomKind::tooth, 128},
                            {PhantomKind::cylinder, 128}}) {
    const Phantom p = make_phantom(kind, {.size = size});
    row(std::string(to_string(kind)) + " phantom " + std::to_string(size) + "^3",
        classify(Volume{p.volume}, parse_spec("iso:500")));
  }
  const auto tooth = shared / "tooth-ct/tooth.nhdr";
  if (std::filesystem::exists(tooth))
    row("tooth CT 103x94x161, iso:500",
        clean_mask(classify(read_volume(tooth), parse_spec("iso:500")),
                   {.largest = true, .fill_cavities = true}));
  const auto cranium = shared / "cranium-ct/cranium.nhdr";
  if (std::filesystem::exists(cranium))
    row("cranium CT 256x256x108 head, iso:-142 --close 3",
        clean_mask(classify(read_volume(cranium), parse_spec("iso:-142")),
                   {.largest = true, .fill_cavities = true, .close_radius = 3}));
  return 0;
}
