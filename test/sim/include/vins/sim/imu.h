#pragma once
/// @file
/// @brief IMU synthesis from a trajectory: ideal body rates and specific force, plus the EuRoC
/// (ADIS16448) noise model with white noise and bias random walks.
///
/// Model, per axis, sample k at rate 1/dt:
///   gyro_k  = omega_b(t_k) + b_g,k + n_g,k,       n_g,k ~ N(0, sigma_g^2 / dt)
///   accel_k = f_b(t_k)     + b_a,k + n_a,k,       n_a,k ~ N(0, sigma_a^2 / dt)
///   b_g,k+1 = b_g,k + N(0, sigma_bg^2 dt),         b_a,k+1 = b_a,k + N(0, sigma_ba^2 dt)
/// with f_b = R_w_b^T (a_w - g_w), g_w = [0, 0, -g]: a level IMU at rest reads +g on z.
/// sigma_g, sigma_a are the noise densities (unit/sqrt(Hz)), sigma_bg, sigma_ba the random walks.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "vins/sim/spline.h"

namespace vins::sim {

/// @brief One IMU sample: body angular rate and specific force (EuRoC imu0/data.csv row).
struct ImuSample {
  int64_t t_ns = 0;
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_m_s2 = Eigen::Vector3d::Zero();
};

/// @brief Noise and rate of the synthesized IMU; defaults are EuRoC's ADIS16448 sensor.yaml.
struct ImuNoiseParams {
  double rate_hz = 200.0;
  double gyroscope_noise_density = 1.6968e-04;     ///< rad/s/sqrt(Hz)
  double gyroscope_random_walk = 1.9393e-05;       ///< rad/s^2/sqrt(Hz)
  double accelerometer_noise_density = 2.0e-3;     ///< m/s^2/sqrt(Hz)
  double accelerometer_random_walk = 3.0e-3;       ///< m/s^3/sqrt(Hz)
  double gravity_m_s2 = 9.81;                      ///< |g_w|, g_w = [0, 0, -gravity]
  Eigen::Vector3d initial_gyro_bias_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d initial_accel_bias_m_s2 = Eigen::Vector3d::Zero();
  bool zero_noise = false;  ///< no white noise, no random walk (biases stay at their initial value)
  uint32_t seed = 1;        ///< std::mt19937 seed

  /// @brief Sample period in integer nanoseconds (round(1e9 / rate_hz)).
  int64_t periodNs() const;
  /// @brief The `acc_w` and `gyr_w` of a vins (VINS-Mono) config that model these random walks:
  /// the estimator draws each sample's bias increment as dt * N(0, w^2), so w = sigma / sqrt(dt).
  double vinsAccW() const;
  double vinsGyrW() const;
  /// @brief Throws std::invalid_argument on a non-positive rate or a negative noise parameter.
  void validate() const;
};

/// @brief Synthesized IMU stream with its ground truth.
struct ImuSimulation {
  std::vector<ImuSample> measured;  ///< what the sensor reports (truth + bias + noise)
  std::vector<ImuSample> ideal;     ///< noise- and bias-free omega_b and f_b
  std::vector<Eigen::Vector3d> gyro_bias_rad_s;  ///< true bias inside each measured sample
  std::vector<Eigen::Vector3d> accel_bias_m_s2;  ///< true bias inside each measured sample
};

/// @brief Ideal specific force f_b = R_w_b^T (a_w - g_w) for g_w = [0, 0, -gravity].
Eigen::Vector3d specificForce(const TrajectoryState& s, double gravity_m_s2 = 9.81);

/// @brief Samples the IMU at start_ns, start_ns + period, ... <= end_ns along @p traj.
/// Throws std::invalid_argument if [start_ns, end_ns] is empty or outside the trajectory.
ImuSimulation synthesizeImu(const CubicBSplineTrajectory& traj, int64_t start_ns, int64_t end_ns,
                            const ImuNoiseParams& params);

/// @brief Same model at arbitrary increasing stamps (e.g. a real log's, with its jitter); the
/// white-noise and random-walk sigmas use each sample's own interval (the nominal period for the
/// first one). Throws std::invalid_argument on stamps outside the trajectory or not increasing.
ImuSimulation synthesizeImuAtStamps(const CubicBSplineTrajectory& traj,
                                    const std::vector<int64_t>& stamps_ns,
                                    const ImuNoiseParams& params);

}  // namespace vins::sim
