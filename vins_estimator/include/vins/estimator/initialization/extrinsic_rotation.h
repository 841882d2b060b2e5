#pragma once
/// @file
/// @brief Online calibration of the camera-IMU rotation q_b_c (VINS' ric) from the rotations of
/// consecutive frames, for estimate_extrinsic = 2 (no prior). The paper's hand-eye constraint:
///   q_bk_bk+1 ⊗ q_b_c = q_b_c ⊗ q_ck_ck+1
/// i.e. ([q_bk_bk+1]_L - [q_ck_ck+1]_R) q_b_c = 0, with [q]_L p = q ⊗ p and [p]_R q = q ⊗ p.
/// Every measurement is stacked (the whole history, as the original) with the weight
///   w = 1 if r <= h, h / r otherwise   (Huber-like; r the angle between q_ck_ck+1 and its
///   prediction q_b_c^-1 ⊗ q_bk_bk+1 ⊗ q_b_c from the current estimate, h = huber_threshold_deg)
/// and q_b_c is the right singular vector of the smallest singular value (SVD).
///
/// Convergence. The singular values s0 >= s1 >= s2 >= s3 of the stacked matrix: s3 is the
/// residual (noise) level, s2 measures the rotation seen about the least excited direction. A
/// motion that rotates about one body axis only leaves the rotation about that axis
/// unobservable: two singular values at the noise level, s2 ~ s3. The original reports
/// convergence when at least window_size measurements are in and s2 > 0.25. Two problems,
/// measured by test_initialization_extrinsic: (1) s2 is an absolute amount of rotation (about
/// sqrt(sum theta_k^2) in the weak direction, theta_k the rotation between frames), so at 10 Hz
/// with the `short` and `fast` presets the original's 0.25 takes 5 to 15 s even with exact data;
/// (2) with noisy camera rotations s2 also grows with the noise, ~ sqrt(N) eps, so on a
/// degenerate (pure yaw) motion it eventually passes any absolute threshold and the calibration
/// "converges" with an arbitrary rotation about the yaw axis. Here convergence needs
///   N >= window_size,
///   s2 > min_second_singular_value (default 0.05),
///   s2 > min_singular_value_ratio * s3 (default 4):
/// the ratio rejects degenerate motion at any noise level (it stays ~1 there), the
/// lower absolute threshold accepts exact or clean data within a few seconds.
///
/// Camera rotations come from the correspondences through solveRelativePose, with the cheirality
/// test counting points at any depth (consecutive frames have baselines of centimetres, and
/// OpenCV's default of 50 baselines rejects most points: a third of the pairs failed with it on
/// the `short` preset); a pair whose relative pose fails (too few correspondences or inliers,
/// e.g. without translation) is skipped.
/// The original adds an identity camera rotation when fewer than 9 correspondences are given,
/// a wrong constraint only attenuated by the weight.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "vins/estimator/initialization/relative_pose.h"

namespace vins::estimator {

/// @brief The original's absolute threshold on the second smallest singular value.
constexpr double kOriginalMinSecondSingularValue = 0.25;

/// @brief Thresholds of the rotation calibration (see the file comment).
struct ExtrinsicRotationParams {
  int window_size = 10;  ///< measurements needed (the original's WINDOW_SIZE)
  /// @brief Absolute threshold on the second smallest singular value (original: 0.25).
  double min_second_singular_value = 0.05;
  /// @brief Second smallest over smallest singular value must exceed this (not in the original;
  /// 0 disables it).
  double min_singular_value_ratio = 4.0;
  double huber_threshold_deg = 5.0;  ///< angular disagreement where down-weighting starts
};

/// @brief Accumulates measurements and solves for R_b_c (see the file comment).
class ExtrinsicRotationCalibrator {
 public:
  explicit ExtrinsicRotationCalibrator(const ExtrinsicRotationParams& params = {});

  /// @brief Adds the pair (k, k+1): @p corres_k_k1 are normalized correspondences (x_k, x_k+1),
  /// @p q_bk_bk1 the IMU rotation from k+1 into k (the preintegrated gamma). Returns true when
  /// calibrated, then writes @p R_b_c (may be null); leaves it untouched otherwise.
  bool addMeasurement(const Correspondences& corres_k_k1, const Eigen::Quaterniond& q_bk_bk1,
                      Eigen::Matrix3d* R_b_c);
  /// @brief Same with the camera rotation q_ck_ck1 (k+1 into k) already known.
  bool addRotationPair(const Eigen::Quaterniond& q_bk_bk1, const Eigen::Quaterniond& q_ck_ck1,
                       Eigen::Matrix3d* R_b_c);

  /// @brief The current estimate (identity before the first solve).
  const Eigen::Matrix3d& estimate() const { return R_b_c_; }
  bool calibrated() const { return calibrated_; }
  int numMeasurements() const { return static_cast<int>(q_b_.size()); }
  /// @brief Pairs skipped because their relative pose failed.
  int numSkipped() const { return skipped_; }
  /// @brief Second smallest singular value of the last solve (0 before).
  double secondSmallestSingularValue() const { return sigma2_; }
  /// @brief Smallest singular value of the last solve (0 before): the residual level.
  double smallestSingularValue() const { return sigma1_; }
  void reset();

 private:
  void solve();

  ExtrinsicRotationParams params_;
  std::vector<Eigen::Quaterniond> q_b_;  ///< q_bk_bk1, w >= 0
  std::vector<Eigen::Quaterniond> q_c_;  ///< q_ck_ck1, w >= 0
  Eigen::Matrix3d R_b_c_ = Eigen::Matrix3d::Identity();
  double sigma2_ = 0.0;
  double sigma1_ = 0.0;
  bool calibrated_ = false;
  int skipped_ = 0;
};

}  // namespace vins::estimator
