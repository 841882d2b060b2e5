#pragma once
/// @file
/// @brief Vision-only structure from motion over the sliding window (paper section V-A; Cui
/// Huakun's notes, section 5.2 "GlobalSFM.construct").
///
/// Gauge: the reference frame l is the SfM frame (its camera pose is the identity) and the
/// distance from l to the last frame of the window is 1 (it is the unit-norm t_l_last of the
/// relative pose). Steps:
///  1. triangulate the features seen by l and the last frame;
///  2. frames l+1 .. last-1 in order: PnP from the triangulated points (initial guess: the pose
///     of the previous frame), then triangulate with the last frame; then triangulate each of
///     them with l;
///  3. frames l-1 .. 0 in order: PnP (initial guess: the next frame's pose), triangulate with l;
///  4. triangulate every feature still missing from its first and last observations;
///  5. bundle adjustment of all poses and points on the normalized reprojection error (AutoDiff,
///     DENSE_SCHUR). Gauge: frame l's pose constant and the last frame's distance to l held at 1
///     (the position moves on the unit sphere around l). The original holds the last frame's
///     whole position constant: that fixes 2 more degrees of freedom than the gauge needs, so the
///     direction error of the five-point solution (a few degrees with 1 px noise and the 0.3 px
///     RANSAC threshold) is frozen into every pose; SfmOptions::original_gauge restores it.
///
/// Rotations are optimized as Eigen quaternions with ceres::EigenQuaternionManifold. The house
/// rule against that manifold concerns factors whose Jacobians, covariances or priors are
/// written for the VINS perturbation; here only the minimizer is used (no Jacobian, covariance
/// or prior leaves this function), and it does not depend on the tangent convention.
///
/// Poses are returned camera-to-reference: q_l_c[k] rotates camera-k vectors into l and p_l_c[k]
/// is camera k's optical centre in l.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace vins::estimator {

/// @brief PnP fails with fewer triangulated points seen by the frame (the original's 10; it
/// warns below 15).
constexpr int kSfmMinPnpPoints = 10;
/// @brief The bundle adjustment is accepted when it converged or when its final cost (1/2 the
/// sum of squared normalized reprojection errors) is below this (the original's 5e-3).
constexpr double kSfmBaMaxAcceptedCost = 5e-3;
/// @brief Iteration cap of the bundle adjustment. The original caps the wall time at 0.2 s,
/// which makes the result depend on the machine's load; an iteration cap keeps it deterministic.
constexpr int kSfmBaMaxIterations = 50;

/// @brief Options of solveGlobalSfm.
struct SfmOptions {
  /// @brief Hold the last frame's whole position constant in the bundle adjustment (the
  /// original) instead of only its distance to l.
  bool original_gauge = false;
};

/// @brief One feature of the window: its observations as (frame index in the window,
/// normalized image coordinates x, y).
struct SfmFeature {
  int64_t id = 0;
  std::vector<std::pair<int, Eigen::Vector2d>> observations;
};

/// @brief The SfM solution (valid when ok).
struct SfmResult {
  bool ok = false;
  std::string failure;                    ///< why it failed (empty when ok)
  std::vector<Eigen::Quaterniond> q_l_c;  ///< camera k into the reference frame l
  std::vector<Eigen::Vector3d> p_l_c;     ///< camera k's centre in l (last frame at distance 1)
  std::map<int64_t, Eigen::Vector3d> points_l;  ///< triangulated features, in l
};

/// @brief Linear (DLT) triangulation by SVD from two views with projection matrices
/// P = [R_c_ref | t_c_ref] (reference point into camera) and normalized observations x0, x1.
/// Returns the point in the reference frame.
Eigen::Vector3d triangulatePoint(const Eigen::Matrix<double, 3, 4>& P0,
                                 const Eigen::Matrix<double, 3, 4>& P1, const Eigen::Vector2d& x0,
                                 const Eigen::Vector2d& x1);

/// @brief Runs the SfM described in the file comment.
/// @param num_frames  frames in the window (indices 0 .. num_frames-1); l < num_frames - 1.
/// @param l           the reference frame.
/// @param R_l_last, t_l_last  pose of the last frame in l (solveRelativePose(l, last)), |t| = 1.
SfmResult solveGlobalSfm(int num_frames, int l, const Eigen::Matrix3d& R_l_last,
                         const Eigen::Vector3d& t_l_last, const std::vector<SfmFeature>& features,
                         const SfmOptions& options = {});

}  // namespace vins::estimator
