#pragma once
// Private helpers shared by the Estimator's translation units.

#include <chrono>

namespace vins::estimator {

inline double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace vins::estimator
