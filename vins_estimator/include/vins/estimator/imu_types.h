#pragma once
/// @file
/// @brief IMU measurement and noise types of the estimator, and the one gravity convention.
///
/// Gravity convention (used by every IMU function of the estimator): `g_w` is the gravitational
/// acceleration acting on bodies, expressed in the z-up world frame, g_w = [0, 0, -g_norm]. The
/// accelerometer measures the specific force f_b = R_w_b^T (a_w - g_w), so a level IMU at rest
/// reads +g_norm on z, and the kinematics are a_w = R_w_b f_b + g_w. VINS-Mono stores
/// G = [0, 0, +g] and writes its residuals with +G; that is the same physics with G = -g_w. Here
/// only g_w appears: passing VINS' G where g_w is expected is wrong (the tests' negative control).

#include <Eigen/Core>
#include <cstdint>

namespace vins::estimator {

struct EstimatorParams;

/// @brief One IMU sample: specific force (accelerometer) and body rate (gyroscope) at t_ns.
struct ImuSample {
  int64_t t_ns = 0;
  Eigen::Vector3d acc_mps2 = Eigen::Vector3d::Zero();   ///< specific force f_b [m/s^2]
  Eigen::Vector3d gyr_radps = Eigen::Vector3d::Zero();  ///< angular rate omega_b [rad/s]
};

/// @brief IMU noise of the preintegration, with VINS-Mono's meaning and discretization.
///
/// VINS-Mono uses the config values directly as the standard deviations of discrete noise: every
/// midpoint step draws white noise of variance acc_n^2 (gyr_n^2) on each of its two samples, and a
/// bias increment of dt * n with n of variance acc_w^2 (gyr_w^2). See Preintegration for what
/// this means in continuous-time terms (the covariance depends on the IMU rate).
struct ImuNoise {
  double acc_n = 0.08;    ///< accelerometer white noise, per sample [m/s^2]
  double gyr_n = 0.004;   ///< gyroscope white noise, per sample [rad/s]
  double acc_w = 4.0e-5;  ///< accelerometer bias walk [m/s^3]
  double gyr_w = 2.0e-6;  ///< gyroscope bias walk [rad/s^2]

  /// @brief The `acc_n`, `gyr_n`, `acc_w`, `gyr_w` of an estimator config.
  static ImuNoise fromParams(const EstimatorParams& params);
};

/// @brief The gravity vector of the convention above: [0, 0, -g_norm].
inline Eigen::Vector3d gravityWorld(double g_norm) { return Eigen::Vector3d(0.0, 0.0, -g_norm); }

}  // namespace vins::estimator
