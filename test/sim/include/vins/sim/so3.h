#pragma once
/// @file
/// @brief Minimal SO(3) helpers on Hamilton unit quaternions (Eigen) for the simulator.
///
/// Exp maps a rotation vector (axis * angle, rad) to the unit quaternion [cos(a/2), sin(a/2) axis];
/// Log is its inverse on the shortest path (|angle| <= pi), so q and -q give the same result.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace vins::sim {

/// @brief Exp: rotation vector @p phi (rad) -> unit quaternion.
inline Eigen::Quaterniond expSO3(const Eigen::Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  double w;
  double k;  // sin(theta/2) / theta
  if (theta < 1e-6) {
    w = 1.0 - theta2 / 8.0;
    k = 0.5 - theta2 / 48.0;
  } else {
    w = std::cos(0.5 * theta);
    k = std::sin(0.5 * theta) / theta;
  }
  Eigen::Quaterniond q(w, k * phi.x(), k * phi.y(), k * phi.z());
  q.normalize();
  return q;
}

/// @brief Log: unit quaternion -> rotation vector (rad) on the shortest path.
inline Eigen::Vector3d logSO3(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();  // sin(theta/2)
  if (s < 1e-9) {
    // theta ~ 2 s: phi = 2 v / w (first order), exact enough below 1e-9.
    return 2.0 * v / q.w();
  }
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * v;
}

/// @brief Skew-symmetric matrix [v]x with [v]x w = v x w.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

/// @brief Rotation angle (rad, in [0, pi]) between two orientations, sign-insensitive.
inline double angleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return logSO3(a.conjugate() * b).norm();
}

}  // namespace vins::sim
