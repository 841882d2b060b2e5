#pragma once
/// @file
/// @brief Relative pose of two frames from normalized correspondences (paper section V-A: the
/// five-point method [34] with RANSAC), and the mean parallax the initialization tests first.
///
/// Convention: a correspondence is (x_a, x_b), the normalized image coordinates (x, y, 1) of one
/// point in frames a and b. The result R_a_b rotates frame-b vectors into frame a and t_a_b is
/// the position of b's optical centre in a, of unit norm (the scale is unobservable), so a point
/// X_b in b is X_a = R_a_b X_b + t_a_b in a.

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace vins::estimator {

/// @brief Normalized correspondences (x_a, x_b), each (x, y, 1).
using Correspondences = std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>;

/// @brief The virtual focal length [px] that converts normalized distances into pixels for the
/// thresholds of the initialization (the original's FOCAL_LENGTH).
constexpr double kVirtualFocalPx = 460.0;
/// @brief RANSAC inlier threshold on the Sampson-type epipolar distance, in pixels at the
/// virtual focal length (the original's 0.3 / 460).
constexpr double kRelativePoseRansacThresholdPx = 0.3;
/// @brief RANSAC confidence (the original's 0.99).
constexpr double kRelativePoseRansacConfidence = 0.99;
/// @brief Minimum number of correspondences to attempt a solution (the original's 15).
constexpr int kRelativePoseMinCorrespondences = 15;
/// @brief The pose is accepted only with MORE than this many inliers that also pass the
/// cheirality test of the pose recovery (the original's "inlier_cnt > 12").
constexpr int kRelativePoseMinInliers = 12;

/// @brief Cheirality test of the pose recovery: a point counts as an inlier only if it
/// triangulates in front of both cameras closer than this many baselines (OpenCV's and thus the
/// original's default of 50). With small baselines (consecutive frames, as the rotation
/// calibration needs) most points are farther: pass a large value there.
constexpr double kRelativePoseMaxDepthBaselines = 50.0;
/// @brief The refinement uses every correspondence whose Sampson distance to the current model
/// is below a gate [px at the virtual focal length], not only the RANSAC inliers: first this,
/// then 4 robust sigmas of the previous round's residuals (at least the RANSAC threshold, at
/// most this); three rounds.
constexpr double kRelativePoseRefineGatePx = 2.0;
/// @brief Gauss-Newton (Levenberg-Marquardt) iterations refining the RANSAC pose on its inliers.
constexpr int kRelativePoseRefineIterations = 10;

/// @brief Mean distance between the two observations of each correspondence, in pixels at
/// @p focal_px (0 for no correspondences). The initialization uses it with 460 px.
double averageParallaxPx(const Correspondences& corres, double focal_px = kVirtualFocalPx);

/// @brief Five-point essential matrix with RANSAC (OpenCV, deterministic), the pose recovery
/// with the cheirality test, then a refinement of the 5-DOF pose minimizing the Sampson errors of
/// the correspondences within kRelativePoseRefineGatePx (the original keeps the RANSAC model of
/// a minimal sample, whose error with 0.1 px noise is a few tenths of a degree, and a few
/// degrees with 1 px noise, where its 0.3 px threshold keeps a third of the points). Returns false
/// with fewer than kRelativePoseMinCorrespondences correspondences or at most
/// kRelativePoseMinInliers inliers.
/// @param R_a_b, t_a_b  see the file comment; t_a_b has unit norm.
/// @param inliers       number of inliers passing cheirality (may be null); set on failure too.
/// @param max_depth_baselines  see kRelativePoseMaxDepthBaselines.
bool solveRelativePose(const Correspondences& corres, Eigen::Matrix3d* R_a_b,
                       Eigen::Vector3d* t_a_b, int* inliers = nullptr,
                       double max_depth_baselines = kRelativePoseMaxDepthBaselines);

}  // namespace vins::estimator
