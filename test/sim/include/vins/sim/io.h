#pragma once
/// @file
/// @brief Readers and writers for ground-truth trajectories (TUM, EuRoC ASL csv) and EuRoC IMU
/// folders (mav0/imu0/data.csv, sensor.yaml, mav0/state_groundtruth_estimate0/data.csv).
///
/// All stamps are integer nanoseconds. Quaternions are Hamilton, q_w_b (body into world); EuRoC
/// files store them w, x, y, z and TUM files x, y, z, w. Errors throw std::runtime_error naming the
/// file and the line.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "vins/sim/imu.h"
#include "vins/sim/spline.h"

namespace vins::sim {

/// @brief One ground-truth pose, with the optional EuRoC extras (velocity, biases).
struct PoseSample {
  int64_t t_ns = 0;
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  bool has_velocity = false;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  bool has_biases = false;
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_m_s2 = Eigen::Vector3d::Zero();
};

/// @brief TUM trajectory: `t[s] tx ty tz qx qy qz qw` per line, '#' comments, spaces or commas.
std::vector<PoseSample> readTumTrajectory(const std::string& path);
/// @brief EuRoC ASL ground truth csv: `t[ns], p xyz, q wxyz[, v xyz, b_w xyz, b_a xyz]`; lines
/// starting with '#' are headers. Rows with 8 columns give poses only.
std::vector<PoseSample> readEurocGroundTruth(const std::string& path);
/// @brief Either format, chosen by extension (.csv: EuRoC, anything else: TUM).
std::vector<PoseSample> readGroundTruth(const std::string& path);

/// @brief The exact EuRoC imu0/data.csv header.
extern const char* const kEurocImuHeader;
/// @brief The exact EuRoC state_groundtruth_estimate0/data.csv header.
extern const char* const kEurocGroundTruthHeader;

/// @brief Writes an EuRoC imu0/data.csv (17 significant digits, round-trips exactly).
void writeEurocImu(const std::string& path, const std::vector<ImuSample>& samples);
/// @brief Reads an EuRoC imu0/data.csv.
std::vector<ImuSample> readEurocImu(const std::string& path);
/// @brief Writes an EuRoC imu0/sensor.yaml (identity T_BS, rate, noise densities, random walks).
void writeEurocImuSensorYaml(const std::string& path, const ImuNoiseParams& params);
/// @brief Writes state_groundtruth_estimate0/data.csv: the trajectory sampled at the IMU stamps,
/// with the true biases of each sample.
void writeEurocGroundTruth(const std::string& path, const CubicBSplineTrajectory& traj,
                           const ImuSimulation& imu);
/// @brief Writes <dir>/mav0/imu0/{data.csv,sensor.yaml} and
/// <dir>/mav0/state_groundtruth_estimate0/data.csv, creating the folders.
void writeEurocImuFolder(const std::string& dir, const CubicBSplineTrajectory& traj,
                         const ImuSimulation& imu, const ImuNoiseParams& params);

}  // namespace vins::sim
