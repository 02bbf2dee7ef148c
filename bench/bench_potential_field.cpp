// Potential field benchmarks (algorithms.md §1.3): the FFT convolution against the O(N * C) direct
// sum it replaces, peak memory at 128^3, and the field of the cranium CT head.  Prints a markdown
// table for docs/benchmarks.md.  Run:  build/release/bench/strata_bench_potential_field [DATA_DIR]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "bench_util.h"
#include "strata/skeleton/potential_field.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "strata/volume/phantom.h"

using namespace strata;
namespace fs = std::filesystem;

namespace {

double seconds(const std::function<void()>& f) {
  const auto a = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

double median_seconds(int reps, const std::function<void()>& f) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) t.push_back(seconds(f));
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

/// A /proc/self/status field in KiB (VmHWM: peak resident set), or 0 when unknown.
std::size_t status_kib(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string k;
  while (in >> k) {
    if (k == key + ":") {
      std::size_t v = 0;
      in >> v;
      return v;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return 0;
}

double mib(std::size_t bytes) { return static_cast<double>(bytes) / (1024.0 * 1024.0); }

Mask phantom_mask(PhantomKind kind, int size) {
  const Phantom ph = make_phantom(kind, {.size = size});
  Mask m(ph.volume.geom);
  for (std::size_t v = 0; v < m.size(); ++v) m.data[v] = ph.volume.data[v] >= 500 ? 1 : 0;
  return m;
}

std::size_t count(const Mask& m) {
  return static_cast<std::size_t>(std::count(m.data.begin(), m.data.end(), 1));
}

/// FFT field vs direct sum on one mask.  When `fraction` < 1, the direct sum runs on a random
/// subset of that fraction of the object voxels and its time is scaled up.
void compare(const char* name, const Mask& m, int order, double fraction) {
  const std::size_t nobj = count(m);
  const double fft = median_seconds(3, [&] { potential_field(m, {.order = order}); });
  double direct = 0;
  char how[64] = "full";
  if (fraction >= 1) {
    direct = seconds([&] { potential_field(m, {.order = order, .use_fft = false}); });
  } else {
    const Mask q = charge_voxels(m);
    Mask where(m.geom);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::size_t picked = 0;
    for (std::size_t v = 0; v < m.size(); ++v)
      if (m.data[v] && u(rng) < fraction) {
        where.data[v] = 1;
        ++picked;
      }
    const double t = seconds([&] { raw_force_direct(q, order, &where); });
    direct = t * static_cast<double>(nobj) / static_cast<double>(std::max<std::size_t>(picked, 1));
    std::snprintf(how, sizeof how, "est. from %.0f%% subset (%zu voxels, %.2f s)", 100 * fraction,
                  picked, t);
  }
  const PotentialField f = potential_field(m, {.order = order});
  std::printf(
      "| %s, m=%d: %zu object voxels, %zu charges | FFT %.3f s | direct %.3f s (%s) | "
      "%.0fx |\n",
      name, order, nobj, f.charges, fft, direct, how, direct / fft);
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_potential_field [SHARED_DATA_DIR]
Step 1's potential field: FFT convolution vs the direct sum, on phantoms and the shared scans
(default: ../shared/data). See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  std::printf("| benchmark | fast | reference | ratio |\n|---|---|---|---|\n");

  {
    // Peak memory first, while the process is still small.
    const Mask m = phantom_mask(PhantomKind::sphere, 128);
    const std::size_t before = status_kib("VmHWM");
    const double t = seconds([&] { potential_field(m, {.order = 6}); });
    const std::size_t after = status_kib("VmHWM");
    Index3 lo{128, 128, 128}, hi{-1, -1, -1};
    for (std::size_t v = 0; v < m.size(); ++v)
      if (m.data[v]) {
        const Index3 p = m.geom.unlinear(v);
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], p[a]);
          hi[a] = std::max(hi[a], p[a]);
        }
      }
    const Index3 crop{hi[0] - lo[0] + 5, hi[1] - lo[1] + 5, hi[2] - lo[2] + 5};
    std::printf(
        "| peak memory, potential_field on 128^3 sphere (crop %lldx%lldx%lld, FFT %lld^3) "
        "| VmHWM +%.0f MiB (%.0f -> %.0f MiB), %.3f s | estimate %.0f MiB | %.2f |\n",
        static_cast<long long>(crop[0]), static_cast<long long>(crop[1]),
        static_cast<long long>(crop[2]), static_cast<long long>(fft_size_for(crop[0])),
        static_cast<double>(after - before) / 1024.0, static_cast<double>(before) / 1024.0,
        static_cast<double>(after) / 1024.0, t,
        mib(potential_field_bytes(crop, true) + m.size() * (sizeof(Vec3) + 1)),
        static_cast<double>(after - before) / 1024.0 /
            mib(potential_field_bytes(crop, true) + m.size() * (sizeof(Vec3) + 1)));
  }

  compare("sphere 32^3", phantom_mask(PhantomKind::sphere, 32), 6, 1.0);
  compare("sphere 64^3", phantom_mask(PhantomKind::sphere, 64), 6, 1.0);
  compare("sphere 128^3", phantom_mask(PhantomKind::sphere, 128), 6, 0.02);
  compare("hand 128^3", phantom_mask(PhantomKind::hand, 128), 10, 0.10);

  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    const Volume v = read_volume(cranium);
    const Mask m =
        clean_mask(classify(v, parse_spec("iso:-300")), {.largest = true, .fill_cavities = true});
    PotentialField f;
    const double t = seconds([&] { f = potential_field(m, {.order = 6}); });
    const auto& d = m.dims();
    std::printf(
        "| cranium CT %lldx%lldx%lld, iso:-300 + largest + fill: %zu object voxels, %zu "
        "charges, m=6 | FFT %.2f s | | |\n",
        static_cast<long long>(d[0]), static_cast<long long>(d[1]), static_cast<long long>(d[2]),
        count(m), f.charges, t);
  } else {
    std::printf("| (cranium CT not found at %s: skipped) | | | |\n", cranium.c_str());
  }
  std::printf("\nPeak resident set of the whole run: %.0f MiB\n",
              static_cast<double>(status_kib("VmHWM")) / 1024.0);
  return 0;
}
