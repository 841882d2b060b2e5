#pragma once
/// @file
/// @brief Named trajectories for the sequence generator: procedural presets inside a hall
/// (deterministic from a seed) and replays of real EuRoC ground truth.
///
/// | name  | what |
/// | ----- | ---- |
/// | short | ~20 s, moderate (peak ~1.2 m/s, ~1 rad/s) |
/// | loop  | 75 s: 3 laps of one 25 s closed path (+ slow drift < 0.3 m), revisits places |
/// | loop_long | 30 min: 72 laps of such a path (the long run, scripts/long_run.sh) |
/// | fast  | 40 s, aggressive like MH_04/05 (peak 2.5 m/s, 2 rad/s) |
/// | mh01  | replay of the real MH_01_easy ground truth (euroc_gt/MH_01_easy.txt, 200 Hz) |
/// | v101  | replay of the real V1_01_easy ground truth (euroc_gt/V1_01_easy.csv, 20 Hz) |
/// Replays start 0.3 s before the recorded speed first exceeds 0.3 m/s (the recordings begin at
/// rest; VINS initializes from a moving start).
///
/// Procedural presets move from the first instant: the generator picks the first start phase (of
/// 200 candidates, else the best) whose speed and body rate stay above 0.4 m/s and 0.4 rad/s
/// through the first second (no static start, excitation for VINS' dynamic initialization); the
/// tests check > 0.3 for seeds 1-3. Short and fast are re-timed so their peaks hit the advertised
/// speed and rate exactly (on the analytic motion; the spline is within ~1 %). They keep the body inside the hall shrunk by its margin. Positions are sums of
/// sinusoids sampled into the spline's control points; since a B-spline stays in the convex hull of
/// its control points, control points inside the (convex) box keep the whole trajectory inside.
/// Orientation: R_w_b = Rz(yaw) Ry(pitch) Rx(roll) R_mount, yaw sweeping around the hall,
/// roll/pitch within +-20 degrees, and R_mount placing EuRoC's IMU frame on the flying frame: body
/// x up, y right, z forward (where EuRoC's cam0 looks), so a level body at rest reads +g on x,
/// as the real EuRoC IMU does.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vins/sim/spline.h"

namespace vins::sim {

/// @brief The room the procedural presets fly in (z up, floor at z = 0).
struct Hall {
  Eigen::Vector3d min_m = Eigen::Vector3d(-5.0, -4.0, 0.0);
  Eigen::Vector3d max_m = Eigen::Vector3d(5.0, 4.0, 4.0);
  double margin_m = 0.5;  ///< clearance the body keeps from walls, floor and ceiling
  /// @brief True when @p p is inside the hall shrunk by the margin (minus @p tol).
  bool containsWithMargin(const Eigen::Vector3d& p, double tol = 1e-9) const;
};

/// @brief A trajectory ready for the sensor simulators.
struct SimTrajectory {
  std::string name;
  CubicBSplineTrajectory spline;
  int64_t start_ns = 0;  ///< first stamp to simulate
  int64_t end_ns = 0;    ///< last stamp to simulate (<= spline.endNs())
  bool procedural = true;  ///< false for replays of real ground truth
  double advertised_speed_m_s = 0.0;  ///< peak speed the preset is built to reach
  double advertised_rate_rad_s = 0.0;  ///< peak body rate the preset is built to reach
};

/// @brief First stamp of the procedural presets (2020-09-13, in the EuRoC-like 1e18 ns range).
constexpr int64_t kPresetStartNs = 1600000000000000000LL;

/// @brief "short", "loop", "loop_long", "fast", "mh01", "v101".
std::vector<std::string> presetNames();

/// @brief Builds a preset. @p seed drives the procedural ones (ignored by replays);
/// @p shared_data_dir is the folder holding euroc_gt/ (needed by mh01 and v101).
/// Throws std::invalid_argument for an unknown name, std::runtime_error if a file is missing.
SimTrajectory makePreset(const std::string& name, uint32_t seed = 1,
                         const std::string& shared_data_dir = "");

/// @brief Largest speed and body rate on [start_ns, end_ns], sampled every @p step_s.
void peakSpeedAndRate(const SimTrajectory& traj, double step_s, double* speed_m_s,
                      double* rate_rad_s);

}  // namespace vins::sim
