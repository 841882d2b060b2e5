#pragma once
/// @file
/// @brief Median, 95th percentile and mean of a sample (the benchmarks' tables).
#include <algorithm>
#include <cstddef>
#include <vector>

namespace vins {

struct SampleStats {
  double median = 0.0;
  double p95 = 0.0;  ///< the value at rank floor(0.95 n) of the sorted sample
  double mean = 0.0;
};

/// @brief The statistics of @p v (all zero when it is empty).
inline SampleStats sampleStats(std::vector<double> v) {
  SampleStats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(v.size())))];
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  return s;
}

}  // namespace vins
