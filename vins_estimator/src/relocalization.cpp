// Relocalization results: the loop's relative pose and the VIO -> pose-graph drift from the
// window's solve (the original's double2vector, relocalization part).
#include "vins/estimator/relocalization.h"

#include <cmath>

namespace vins::estimator {

double nearestYawRad(const Eigen::Matrix3d& R) {
  // The rotation about z maximizing trace(Rz(psi)^T R): tan(psi) = (R10 - R01) / (R00 + R11).
  return std::atan2(R(1, 0) - R(0, 1), R(0, 0) + R(1, 1));
}

void completeRelocalization(const Eigen::Matrix3d& R_vio_b_query,
                            const Eigen::Vector3d& p_vio_b_query,
                            const RelocalizationRequest& request, RelocalizationResult* result) {
  const Eigen::Matrix3d& R_old = result->R_vio_b_old;
  const Eigen::Vector3d& p_old = result->p_vio_b_old;
  result->R_old_query = R_old.transpose() * R_vio_b_query;
  result->p_old_query = R_old.transpose() * (p_vio_b_query - p_old);
  result->relative_yaw_deg = nearestYawRad(R_vio_b_query * R_old.transpose()) * 180.0 / M_PI;
  // The pose graph holds the old keyframe at (R_w_b_old, p_w_b_old); the window sees it at
  // (R_old, p_old): the 4-DOF map between the two worlds.
  const double yaw = nearestYawRad(request.R_w_b_old * R_old.transpose());
  result->R_drift = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  result->p_drift = request.p_w_b_old - result->R_drift * p_old;
}

}  // namespace vins::estimator
