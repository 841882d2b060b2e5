#pragma once
/// @file
/// @brief Trajectory error for the end-to-end tests (the project's full evaluation is
/// scripts/vins_evaluate.py on evo; this is the one number the C++ tests assert on).

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

namespace vins_test {

/// Closed-form position + yaw alignment (4 DOF) of @p est onto @p gt; returns the RMSE [m].
inline double ateRmsePosYaw(const std::vector<Eigen::Vector3d>& est,
                            const std::vector<Eigen::Vector3d>& gt) {
  const std::size_t n = est.size();
  if (n < 3) return std::numeric_limits<double>::infinity();
  Eigen::Vector3d me = Eigen::Vector3d::Zero(), mg = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    me += est[i];
    mg += gt[i];
  }
  me /= static_cast<double>(n);
  mg /= static_cast<double>(n);
  double a = 0.0, b = 0.0;  // maximize sum g . Rz(yaw) e over the horizontal parts
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d e = est[i] - me, g = gt[i] - mg;
    a += g.x() * e.x() + g.y() * e.y();
    b += g.y() * e.x() - g.x() * e.y();
  }
  const double yaw = std::atan2(b, a);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += (R * (est[i] - me) + mg - gt[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(n));
}

}  // namespace vins_test
