// Wall-clock seconds since a steady_clock time point: the timings of reports and --stats-json.
#pragma once

#include <chrono>

namespace meshfuse {

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace meshfuse
