#pragma once
// Accuracy of an InitializationReport against the generator's ground truth: the definitions of
// scripts/vins_init_report.py (there for the runner's initialization.json, here for the cheap
// harness runs), so the tests assert the same numbers the script reports:
//   scale error  100 (1/s - 1), s the Sim(3) (Umeyama) scale of p_gt ~ s R p_est + t;
//   gravity      angle between R_w_b^T e_z of the estimate and the truth (yaw-free), max;
//   gyro bias    |bg_est - bg_true|, max over the window;
//   velocity     RMS of |R_z(psi) v_est - v_gt|, psi the least-squares yaw of sum R_gt R_est^T;
//   delay        initialization (newest state) minus max(motion start, first frame).

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "estimator_sim_harness.h"

namespace vins_test {

struct InitMetrics {
  double delay_s = 0.0;
  double scale_error_pct = 0.0;
  double gravity_deg_max = 0.0;
  double gyro_bias_err_max = 0.0;
  double velocity_rms = 0.0;
  double position_rmse_m = 0.0;  ///< residual of the Sim(3) alignment
};

/// First 5 ms sample of the ground truth moving faster than 0.2 m/s or 0.2 rad/s (the script's
/// default motion start).
inline int64_t motionStartNs(const vins::sim::SimTrajectory& traj) {
  for (int64_t t = traj.start_ns; t <= traj.end_ns; t += 5'000'000) {
    const vins::sim::TrajectoryState s = traj.spline.evaluateNs(t);
    if (s.v_w.norm() > 0.2 || s.omega_b.norm() > 0.2) return t;
  }
  return traj.end_ns;
}

/// Metrics of @p window (InitializationReport::aligned or ::optimized) of @p report.
inline InitMetrics initMetrics(const vins::estimator::InitializationReport& report,
                               const std::vector<vins::estimator::NavState>& window,
                               const SimRunResult& run) {
  InitMetrics m;
  const int64_t td_ns = std::llround(report.td_s * 1e9);
  const int64_t t_from = std::max(motionStartNs(run.traj), report.first_frame_ns + td_ns);
  m.delay_s = 1e-9 * static_cast<double>(report.t_ns + td_ns - t_from);
  const int n = static_cast<int>(window.size());
  if (n < 3) {
    m.scale_error_pct = m.gravity_deg_max = m.gyro_bias_err_max = m.velocity_rms = 1e9;
    return m;
  }
  Eigen::Matrix3Xd est(3, n), gt(3, n);
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  std::vector<vins::sim::TrajectoryState> truth;
  for (int i = 0; i < n; ++i) {
    const vins::estimator::NavState& x = window[static_cast<std::size_t>(i)];
    const int64_t t = x.t_ns + td_ns;
    truth.push_back(run.traj.spline.evaluateNs(t));
    const vins::sim::TrajectoryState& g = truth.back();
    est.col(i) = x.p_w_b;
    gt.col(i) = g.p_w_b;
    const Eigen::Matrix3d R_est = x.q_w_b.normalized().toRotationMatrix();
    const Eigen::Matrix3d R_gt = g.q_w_b.normalized().toRotationMatrix();
    M += R_gt * R_est.transpose();
    const Eigen::Vector3d up_est = R_est.transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_gt = R_gt.transpose() * Eigen::Vector3d::UnitZ();
    const double angle = std::atan2(up_est.cross(up_gt).norm(), up_est.dot(up_gt));
    m.gravity_deg_max = std::max(m.gravity_deg_max, angle * 180.0 / M_PI);
    m.gyro_bias_err_max = std::max(m.gyro_bias_err_max, (x.bg - run.trueGyroBias(t)).norm());
  }
  const Eigen::Matrix4d T = Eigen::umeyama(est, gt, true);
  const double s = std::cbrt(T.topLeftCorner<3, 3>().determinant());
  m.scale_error_pct = 100.0 * (1.0 / s - 1.0);
  const Eigen::Matrix3Xd aligned =
      (T.topLeftCorner<3, 3>() * est).colwise() + T.topRightCorner<3, 1>();
  m.position_rmse_m = std::sqrt((aligned - gt).squaredNorm() / n);
  const double psi = std::atan2(M(1, 0) - M(0, 1), M(0, 0) + M(1, 1));
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    sum += (Rz * window[static_cast<std::size_t>(i)].v_w - truth[static_cast<std::size_t>(i)].v_w)
               .squaredNorm();
  }
  m.velocity_rms = std::sqrt(sum / n);
  return m;
}

inline std::ostream& operator<<(std::ostream& o, const InitMetrics& m) {
  return o << "delay " << m.delay_s << " s, scale " << m.scale_error_pct << " %, gravity "
           << m.gravity_deg_max << " deg, gyro bias " << m.gyro_bias_err_max << " rad/s, velocity "
           << m.velocity_rms << " m/s, position rmse " << m.position_rmse_m << " m";
}

}  // namespace vins_test
