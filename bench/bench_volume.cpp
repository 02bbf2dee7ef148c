// Foundation benchmarks, measured side by side in one run: readers by encoding, EDT-based
// morphology against the brute-force ball it replaces, and the topology check.  Prints a markdown
// table (median of repeated runs) that docs/benchmarks.md records.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "bench_util.h"
#include "strata/volume/io.h"
#include "strata/volume/morphology.h"
#include "strata/volume/topology.h"

using namespace strata;
namespace fs = std::filesystem;

namespace {

double median_seconds(int reps, const std::function<void()>& f) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

Mask sphere(int n, double r) {
  Geometry g;
  g.dims = {n, n, n};
  Mask m(g);
  const double c = (n - 1) / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        m(i, j, k) = (i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c) <= r * r;
  return m;
}

/// The textbook dilation: every voxel looks at every offset of the ball (cost ~ r^3 per voxel).
Mask dilate_brute_force(const Mask& m, int r) {
  Mask out(m.geom);
  std::vector<Index3> ball;
  for (int dz = -r; dz <= r; ++dz)
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx)
        if (dx * dx + dy * dy + dz * dz <= r * r) ball.push_back({dx, dy, dz});
  const auto& d = m.dims();
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i) {
        std::uint8_t v = 0;
        for (const auto& o : ball)
          if (m.at_or(i + o[0], j + o[1], k + o[2], 0)) {
            v = 1;
            break;
          }
        out(i, j, k) = v;
      }
  return out;
}

void row(const char* what, double a, const char* a_name, double b, const char* b_name) {
  std::printf("| %s | %s %.3f s | %s %.3f s | %.1fx |\n", what, a_name, a, b_name, b, b / a);
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_volume [SHARED_DATA_DIR]
The readers by encoding, the distance-transform morphology against the brute-force ball it
replaces, and the topology check, on SHARED_DATA_DIR/cranium-ct (default: the repository's
../shared/data). See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  const fs::path tmp = fs::temp_directory_path() / "strata-bench";
  fs::create_directories(tmp);
  std::printf("| benchmark | fast | reference | ratio |\n|---|---|---|---|\n");

  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    const Volume v = read_volume(cranium);
    write_volume(tmp / "c.nrrd", v, {.compress = true});
    write_volume(tmp / "c.mha", v, {.compress = true});
    write_volume(tmp / "craw.nrrd", v, {.compress = false});
    const double raw = median_seconds(5, [&] { read_volume(cranium); });
    const double gz = median_seconds(5, [&] { read_volume(tmp / "c.nrrd"); });
    const double mha = median_seconds(5, [&] { read_volume(tmp / "c.mha"); });
    row("read cranium 256x256x108 i16: raw vs gzip NRRD", raw, "raw", gz, "gzip");
    row("read cranium: raw NRRD vs zlib MetaImage", raw, "raw", mha, "zlib .mha");
    const double wgz =
        median_seconds(3, [&] { write_volume(tmp / "w.nrrd", v, {.compress = true}); });
    const double wraw =
        median_seconds(3, [&] { write_volume(tmp / "w.nrrd", v, {.compress = false}); });
    row("write cranium: raw vs gzip NRRD", wraw, "raw", wgz, "gzip");
  } else {
    std::printf("| (cranium CT not found at %s: read benchmarks skipped) | | | |\n",
                cranium.c_str());
  }

  const Mask s = sphere(96, 30);
  for (int r : {2, 4, 8}) {
    const double edt = median_seconds(3, [&] { dilate(s, r); });
    const double brute = median_seconds(1, [&] { dilate_brute_force(s, r); });
    char what[96];
    std::snprintf(what, sizeof what, "dilate 96^3 sphere, ball r=%d: EDT vs brute force", r);
    row(what, edt, "EDT", brute, "brute");
  }
  const Mask big = sphere(160, 60);
  const double topo = median_seconds(3, [&] { analyze_topology(big); });
  const double edt = median_seconds(3, [&] { distance_to_mask(big); });
  row("160^3 sphere: topology check vs one distance transform", topo, "topology", edt, "EDT");
  fs::remove_all(tmp);
  return 0;
}
