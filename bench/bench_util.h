#pragma once
// Shared by the benchmarks: the process's peak resident memory, a volume read as float.
#include <filesystem>
#include <fstream>
#include <string>

#include "strata/volume/io.h"

namespace strata::bench {

/// VmHWM of /proc/self/status in MiB, or -1.
inline long peak_rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string key;
  long kb = 0;
  while (in >> key) {
    if (key == "VmHWM:") {
      in >> kb;
      return kb / 1024;
    }
    in.ignore(256, '\n');
  }
  return -1;
}

/// A volume file's intensities as a float grid (what the renderer takes).
inline Grid<float> read_float_grid(const std::filesystem::path& path) {
  const Volume v = read_volume(path);
  Grid<float> g;
  g.geom = v.geom();
  g.data.resize(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) g.data[i] = float(v.value(i));
  return g;
}

}  // namespace strata::bench
