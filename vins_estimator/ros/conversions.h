#pragma once
/// @file
/// @brief ROS message conversions of the estimator node (the only estimator code that knows ROS).

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Header.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vins/estimator/estimator.h"
#include "vins/estimator/feature_manager.h"
#include "vins/estimator/imu_propagator.h"
#include "vins/estimator/imu_types.h"
#include "vins/feature_tracker/feature_frame.h"

namespace vins::estimator::ros_conversions {

/// @brief The stamp of @p header in integer nanoseconds.
std::int64_t stampNs(const std_msgs::Header& header);
/// @brief Integer nanoseconds as a ros::Time (negative stamps clamp to 0).
ros::Time toRosTime(std::int64_t t_ns);

/// @brief The sample of a sensor_msgs/Imu (linear_acceleration = specific force [m/s^2],
/// angular_velocity [rad/s]), NaN and inf values included: the node's ImuGuard drops and counts
/// them.
ImuSample toImuSample(const sensor_msgs::Imu& msg);

/// @brief The FeatureFrame of VINS-Mono's `feature` message (points = (x, y, 1); channels
/// id_of_point, u_of_point, v_of_point, velocity_x_of_point, velocity_y_of_point, found by name).
/// The message carries only points tracked at least twice, not their count: track_count is set to
/// 2 (publishable). The frame has publish = true and restart = false. Returns nullopt, with a
/// reason in @p error, when a channel is missing, its length differs from the points', or a value
/// is not finite.
std::optional<tracker::FeatureFrame> fromFeatureCloud(const sensor_msgs::PointCloud& msg,
                                                      std::string* error);

geometry_msgs::Pose toPose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q);

/// @brief Odometry with pose (p_w_b, q_w_b) and linear twist v_w of @p state, in @p frame_id.
nav_msgs::Odometry toOdometry(const NavState& state, const ros::Time& stamp,
                              const std::string& frame_id, const std::string& child_frame_id);
/// @brief Odometry of a pose only (zero twist).
nav_msgs::Odometry toOdometry(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                              const ros::Time& stamp, const std::string& frame_id,
                              const std::string& child_frame_id);

geometry_msgs::TransformStamped toTransform(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                                            const ros::Time& stamp, const std::string& parent,
                                            const std::string& child);

/// @brief A PointCloud of world points, without channels.
sensor_msgs::PointCloud toPointCloud(const std::vector<Eigen::Vector3d>& points_w,
                                     const ros::Time& stamp, const std::string& frame_id);

/// @brief The original's `keyframe_point` (Estimator::keyframePoints() of one window frame): the
/// world points; one channel per point holding [x, y (normalized, in that frame), u, v (pixels),
/// id] (VINS-Mono's layout, read by the pose graph).
sensor_msgs::PointCloud toKeyframePoints(const std::vector<KeyframePoint>& points,
                                         const ros::Time& stamp);

/// @brief The pose graph's `match_points` (layout in pose_graph/ros/conversions.h: points = old
/// normalized (x, y, 1), stamp = the query keyframe, channels "feature_id", "old_index", "old_px"
/// .. "old_qz" found by name, one value per point). nullopt with a reason in @p error when a
/// channel is missing or of the wrong length, the cloud is empty, or the old pose is not finite.
/// Non-finite points are skipped.
std::optional<RelocalizationRequest> fromMatchPoints(const sensor_msgs::PointCloud& msg,
                                                     std::string* error);

/// @brief VINS-Mono's `relo_relative_pose`: header.stamp = the query frame, pose = the query body
/// pose in the old body frame, twist.linear.x = the relative yaw [deg], twist.linear.y = the old
/// keyframe's pose-graph index.
nav_msgs::Odometry toReloRelativePose(const RelocalizationResult& result);

}  // namespace vins::estimator::ros_conversions
