#include "vins/estimator/frame_consistency.h"

#include <algorithm>
#include <limits>
#include <vector>

namespace vins::estimator {

namespace {
constexpr double kMinDepthM = 1e-3;
}  // namespace

FrameConsistency checkFrameConsistency(
    const tracker::FeatureFrame& frame,
    const std::unordered_map<std::int64_t, Eigen::Vector3d>& points_w, const Eigen::Matrix3d& R_w_c,
    const Eigen::Vector3d& p_w_c, const FrameConsistencyParams& params) {
  FrameConsistency out;
  std::vector<double> errors;
  errors.reserve(frame.points.size());
  const double gate = params.gate_px / params.focal_px;
  for (const tracker::FeaturePoint& p : frame.points) {
    const auto it = points_w.find(p.id);
    if (it == points_w.end()) continue;
    const Eigen::Vector3d p_c = R_w_c.transpose() * (it->second - p_w_c);
    double error = std::numeric_limits<double>::infinity();
    if (p_c.z() > kMinDepthM && p.xyz.z() > 0.0) {
      error = (p_c.head<2>() / p_c.z() - p.xyz.head<2>() / p.xyz.z()).norm();
    }
    ++out.checked;
    if (error <= gate) ++out.agreeing;
    errors.push_back(error * params.focal_px);
  }
  if (!errors.empty()) {
    const auto mid = errors.begin() + static_cast<std::ptrdiff_t>(errors.size() / 2);
    std::nth_element(errors.begin(), mid, errors.end());
    out.median_error_px = *mid;
  }
  out.consistent = !params.enabled || out.checked < params.min_checked ||
                   static_cast<double>(out.agreeing) >=
                       params.min_agreeing_fraction * static_cast<double>(out.checked);
  return out;
}

}  // namespace vins::estimator
