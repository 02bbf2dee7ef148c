// strata info FILE [--json]: what a user needs to know about a scan before classifying it.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "strata/volume/io.h"
#include "strata/volume/stats.h"

namespace strata::cli {

namespace {

struct InfoArgs {
  std::string file;
  bool json = false;
  int bins = 16;
};

int run_info(const InfoArgs& a) {
  const Volume v = read_volume(a.file);
  const VolumeStats s = compute_stats(v, static_cast<std::size_t>(a.bins));
  const Geometry& g = v.geom();
  nlohmann::ordered_json j;
  j["file"] = a.file;
  j["format"] = to_string(detect_format(a.file));
  j["dims"] = g.dims;
  j["spacing"] = g.spacing;
  j["origin"] = g.origin;
  j["direction"] = g.direction;
  j["type"] = to_string(v.type());
  j["voxels"] = v.size();
  j["bytes"] = v.size() * bytes_of(v.type());
  j["min"] = s.min;
  j["max"] = s.max;
  j["mean"] = s.mean;
  j["stddev"] = s.stddev;
  j["nonzero"] = s.nonzero;
  nlohmann::ordered_json q;
  for (std::size_t i = 0; i < s.quantiles.size(); ++i) {
    char key[16];
    std::snprintf(key, sizeof key, "p%g", VolumeStats::quantile_levels[i] * 100.0);
    q[key] = s.quantiles[i];
  }
  j["quantiles"] = q;
  j["histogram"] = {{"min", s.min}, {"max", s.max}, {"counts", s.histogram}};
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("%s (%s)\n", a.file.c_str(), j["format"].get<std::string>().c_str());
  std::printf("  dims      %lld x %lld x %lld  (%zu voxels, %s)\n",
              static_cast<long long>(g.dims[0]), static_cast<long long>(g.dims[1]),
              static_cast<long long>(g.dims[2]), v.size(),
              std::string(to_string(v.type())).c_str());
  std::printf("  spacing   %g %g %g\n", g.spacing[0], g.spacing[1], g.spacing[2]);
  std::printf("  origin    %g %g %g\n", g.origin[0], g.origin[1], g.origin[2]);
  std::printf("  direction %g %g %g / %g %g %g / %g %g %g\n", g.direction[0], g.direction[3],
              g.direction[6], g.direction[1], g.direction[4], g.direction[7], g.direction[2],
              g.direction[5], g.direction[8]);
  std::printf("  range     %g .. %g  mean %g  stddev %g  nonzero %zu\n", s.min, s.max, s.mean,
              s.stddev, s.nonzero);
  std::printf("  quantiles");
  for (auto it = q.begin(); it != q.end(); ++it)
    std::printf(" %s=%g", it.key().c_str(), it.value().get<double>());
  std::printf("\n  histogram");
  for (auto c : s.histogram) std::printf(" %zu", c);
  std::printf("\n");
  return 0;
}

}  // namespace

Run add_info(CLI::App& app, const Globals&) {
  auto args = std::make_shared<InfoArgs>();
  auto* sub =
      app.add_subcommand("info", "Dims, spacing, type, value range and quantiles of a volume");
  sub->add_option("FILE", args->file, "Volume (.nrrd .nhdr .mha .mhd .nii .nii.gz)")->required();
  sub->add_flag("--json", args->json, "Print one JSON object");
  sub->add_option("--bins", args->bins, "Histogram bins")->check(CLI::Range(1, 4096));
  return [args] { return run_info(*args); };
}

}  // namespace strata::cli
