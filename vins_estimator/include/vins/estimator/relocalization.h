#pragma once
/// @file
/// @brief Tightly coupled relocalization (the VINS-Mono T-RO paper, section VII-C; Cui Huakun's
/// notes, section 8, "fast relocalization"): the features of a verified loop, seen again in an old
/// keyframe, become visual terms of the sliding window.
///
/// As the original's code (setReloFrame / optimization / double2vector) and Cui Huakun's notes
/// describe it: the old keyframe's pose enters the window solve as one extra pose block, started at
/// the query frame's pose and left free, so that the window's many observations (not one PnP)
/// determine where the old keyframe is seen from the query frame. The result is the loop's refined
/// relative pose (relo_relative_pose, which replaces the loop edge's PnP value in the pose graph)
/// and the 4-DOF drift between the VIO world and the pose graph's (the old pose as the pose graph
/// knows it against the old pose as the window sees it). The paper's eq. 18 instead holds the old
/// pose constant at the pose graph's value; with the window's prior not invariant to the 4-DOF move
/// that would force on it (no first-estimate Jacobians), the original's free block is kept.
/// The terms are used in the one solve after the request and never marginalized.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace vins::estimator {

/// @brief One matched feature: the tracker's id of a window feature and its normalized
/// coordinates (x/z, y/z, undistorted) in the old keyframe's camera.
struct RelocalizationPoint {
  int64_t feature_id = -1;
  Eigen::Vector2d old_norm = Eigen::Vector2d::Zero();
};

/// @brief A verified loop as the pose graph sends it (/pose_graph/match_points).
struct RelocalizationRequest {
  int64_t query_t_ns = 0;  ///< image stamp of the query keyframe (a window frame)
  /// The pose graph's index of the match, returned with the result (relo_relative_pose); the
  /// original's pose graph sends the query keyframe's index.
  int match_index = -1;
  /// The old keyframe's body pose in the pose graph's (loop-corrected) world.
  Eigen::Matrix3d R_w_b_old = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_w_b_old = Eigen::Vector3d::Zero();
  std::vector<RelocalizationPoint> points;
};

/// @brief What one relocalized solve found.
struct RelocalizationResult {
  int64_t query_t_ns = 0;
  int match_index = -1;  ///< RelocalizationRequest::match_index of the request
  int window_index = -1;  ///< the query frame's window slot at the solve
  int terms = 0;          ///< visual terms added (matched features solved in the window)
  /// The old keyframe's body pose in the VIO world, as the window solved it.
  Eigen::Matrix3d R_vio_b_old = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_vio_b_old = Eigen::Vector3d::Zero();
  /// The query body pose in the old body frame (VINS' relo_relative_t / relo_relative_q):
  /// T_old_query = T_vio_old^-1 T_vio_query.
  Eigen::Matrix3d R_old_query = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_old_query = Eigen::Vector3d::Zero();
  /// Heading change from the old frame to the query [deg] in (-180, 180]: the angle of the
  /// rotation about world z nearest to R_vio_query R_vio_old^T (VINS' relo_relative_yaw, which
  /// takes yaw(R_query) - yaw(R_old) from yaw-pitch-roll angles, singular for EuRoC's IMU x axis
  /// up; the pose graph's LoopMatch::relative_yaw_deg uses this definition too).
  double relative_yaw_deg = 0.0;
  /// 4-DOF drift from the VIO world to the pose graph's: T_pg = [R_drift | p_drift] T_vio, with
  /// R_drift a rotation about z only (VINS' drift_correct_r / drift_correct_t).
  Eigen::Matrix3d R_drift = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_drift = Eigen::Vector3d::Zero();
};

/// @brief Fills the relative pose, relative yaw and drift of @p result from the solved old pose
/// (result->R/p_vio_b_old), the query frame's solved pose and the old pose in the pose graph.
void completeRelocalization(const Eigen::Matrix3d& R_vio_b_query,
                            const Eigen::Vector3d& p_vio_b_query,
                            const RelocalizationRequest& request, RelocalizationResult* result);

/// @brief The angle [rad] of the rotation about world z nearest to @p R, in (-pi, pi].
double nearestYawRad(const Eigen::Matrix3d& R);

}  // namespace vins::estimator
