// Wall-clock seconds since a steady_clock time point: the timings of reports and --stats-json.
// lapSeconds: the same, and the time point moved to now (for steps timed one after another).
#pragma once

#include <chrono>

namespace meshfuse {

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

inline double lapSeconds(std::chrono::steady_clock::time_point& t) {
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}

}  // namespace meshfuse
