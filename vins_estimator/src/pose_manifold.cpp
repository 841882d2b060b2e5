#include "vins/estimator/pose_manifold.h"

namespace vins::estimator {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

}  // namespace

Eigen::Quaterniond deltaQ(const Eigen::Vector3d& dtheta) {
  const Eigen::Vector3d half = 0.5 * dtheta;
  return Eigen::Quaterniond(1.0, half.x(), half.y(), half.z()).normalized();
}

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Eigen::Map<const Eigen::Vector3d> p(x);
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  const Eigen::Map<const Eigen::Vector3d> dp(delta);
  const Eigen::Map<const Eigen::Vector3d> dtheta(delta + 3);
  Eigen::Map<Eigen::Vector3d> p_out(x_plus_delta);
  Eigen::Map<Eigen::Quaterniond> q_out(x_plus_delta + 3);
  p_out = p + dp;
  q_out = (q * deltaQ(dtheta)).normalized();
  return true;
}

bool PoseManifold::PlusJacobian(const double* x, double* jacobian) const {
  // d(q ⊗ [0, dtheta/2]) / d dtheta = 0.5 [w I + [v]x ; -v^T] in (x, y, z, w) row order.
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.block<3, 3>(0, 0).setIdentity();
  J.block<3, 3>(3, 3) = 0.5 * (q.w() * Eigen::Matrix3d::Identity() + skew(q.vec()));
  J.block<1, 3>(6, 3) = -0.5 * q.vec().transpose();
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  const Eigen::Map<const Eigen::Vector3d> p_x(x);
  const Eigen::Map<const Eigen::Quaterniond> q_x(x + 3);
  const Eigen::Map<const Eigen::Vector3d> p_y(y);
  const Eigen::Map<const Eigen::Quaterniond> q_y(y + 3);
  Eigen::Map<Eigen::Vector3d> dp(y_minus_x);
  Eigen::Map<Eigen::Vector3d> dtheta(y_minus_x + 3);
  dp = p_y - p_x;
  Eigen::Quaterniond r = q_x.conjugate() * q_y;
  if (r.w() < 0.0) r.coeffs() = -r.coeffs();
  if (r.w() <= 0.0) return false;  // a half turn: outside the chart of the perturbation
  dtheta = 2.0 * r.vec() / r.w();
  return true;
}

Eigen::Matrix<double, 6, 7> poseMinusJacobian(const double* x) {
  // r = q_x^* ⊗ q_y; at y = x: d(2 r_vec / r_w) / d q_y = 2 [w I - [v]x, -v] (columns x, y, z, w).
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Matrix<double, 6, 7> J = Eigen::Matrix<double, 6, 7>::Zero();
  J.block<3, 3>(0, 0).setIdentity();
  J.block<3, 3>(3, 3) = 2.0 * (q.w() * Eigen::Matrix3d::Identity() - skew(q.vec()));
  J.block<3, 1>(3, 6) = -2.0 * q.vec();
  return J;
}

bool PoseManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J = poseMinusJacobian(x);
  return true;
}

}  // namespace vins::estimator
