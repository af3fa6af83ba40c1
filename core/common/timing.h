// Wall-clock intervals in milliseconds, the unit every report and metric of the project uses.
#pragma once

#include <chrono>

namespace deform {

using Clock = std::chrono::steady_clock;

/// Milliseconds elapsed since `start` on the steady clock.
inline double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace deform
