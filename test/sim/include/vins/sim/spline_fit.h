#pragma once
/// @file
/// @brief Fitting a CubicBSplineTrajectory to ground-truth poses (TUM / EuRoC files).
///
/// Position: linear least squares over the control points,
///   sum_m |p(t_m) - p_m|^2 / sp^2 + sum_m |v(t_m) - v_m|^2 / sv^2 (optional)
///   + sum_i |jerk_i|^2 / sj^2,      jerk_i = (P_{i+3} - 3 P_{i+2} + 3 P_{i+1} - P_i) / dt^3
/// (the exact, constant third derivative on segment i), solved with a sparse LDLT.
/// Orientation: Gauss-Newton / Levenberg-Marquardt on right perturbations q_k <- q_k Exp(d_k) of
///   sum_m |Log(q_m^-1 q(t_m))|^2 / sr^2 + sum_i |(e_3 - 2 e_2 + e_1) / dt^3|^2 / saj^2,
/// e_j = Log(q_{i+j-1}^-1 q_{i+j}) (angular jerk on segment i), with central-difference Jacobians
/// per segment. The initial control rotations slerp the samples, so sign flips of the input
/// quaternions (q vs -q) are harmless: every residual goes through the shortest-path Log.

#include <cstddef>
#include <vector>

#include "vins/sim/io.h"
#include "vins/sim/spline.h"

namespace vins::sim {

struct SplineFitOptions {
  /// Knot spacing; <= 0 picks the median sample interval clamped to [0.025, 0.1] s (0.05 s for
  /// the 20 Hz V1_01 csv, 0.025 s for 200 Hz files).
  double knot_spacing_s = 0.0;
  double position_sigma_m = 1e-3;
  double rotation_sigma_rad = 1e-3;
  /// <= 0: velocities in the samples are ignored.
  double velocity_sigma_m_s = 0.0;
  /// Smoothing: prior std of the jerk on a segment; <= 0 disables it.
  double jerk_sigma_m_s3 = 200.0;
  /// Smoothing: prior std of the angular jerk on a segment; <= 0 disables it.
  double angular_jerk_sigma_rad_s3 = 200.0;
  /// Gauss-Newton iterations at most (stops when the cost improves by less than 1e-6, relative).
  int max_iterations = 10;
};

/// @brief How closely a spline passes through a set of poses.
struct SplineFitReport {
  size_t num_samples = 0;
  size_t num_control_points = 0;
  int iterations = 0;
  double position_rms_m = 0.0;
  double position_max_m = 0.0;
  double rotation_rms_rad = 0.0;
  double rotation_max_rad = 0.0;
};

/// @brief Fits a spline starting at the first sample's stamp and covering the last one.
/// Throws std::invalid_argument with fewer than 2 samples or invalid options.
CubicBSplineTrajectory fitSpline(const std::vector<PoseSample>& samples,
                                 const SplineFitOptions& options = {},
                                 SplineFitReport* report = nullptr);

/// @brief Residuals of @p traj against the samples inside its time range.
SplineFitReport evaluateFit(const CubicBSplineTrajectory& traj,
                            const std::vector<PoseSample>& samples);

/// @brief Pose at @p t_ns interpolated between the samples (linear / slerp), clamped at the ends.
PoseSample interpolatePose(const std::vector<PoseSample>& samples, int64_t t_ns);

}  // namespace vins::sim
