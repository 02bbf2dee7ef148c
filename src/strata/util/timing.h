#pragma once
// Wall-clock seconds for the stages' reports (the seconds_* fields of their result structs).
#include <chrono>

namespace strata {

inline double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace strata
