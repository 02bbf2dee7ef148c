#pragma once
// Shared by the benchmarks: --help and the machine line every run starts with, the process's
// peak resident memory, a volume read as float.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "strata/volume/io.h"

namespace strata::bench {

/// The CPU model, its hardware threads and the load average: figures measured on a busy machine
/// read differently from a quiet one's.
inline std::string machine_line() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  std::ifstream la("/proc/loadavg");
  double load = -1;
  la >> load;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f", load);
  return "machine: " + model + ", " + std::to_string(std::thread::hardware_concurrency()) +
         " hardware threads, load average " + buf + " (1 min) at the start";
}

/// Every benchmark's start: `-h`/`--help` prints `usage` and returns 0, another option starting
/// with '-' says so and returns 2 (it is not taken for the data folder); otherwise the machine
/// line is printed and -1 returned (run).
inline int start(int argc, char** argv, const char* usage) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::printf("%s\n", usage);
      return 0;
    }
    if (a.size() > 1 && a[0] == '-') {
      std::fprintf(stderr, "%s: unknown option %s (--help)\n", argv[0], a.c_str());
      return 2;
    }
  }
  std::printf("%s\n", machine_line().c_str());
  return -1;
}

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
