#pragma once
// Shared by the benchmarks: the process's peak resident memory.
#include <fstream>
#include <string>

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

}  // namespace strata::bench
