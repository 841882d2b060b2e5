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

#include "visualization.h"
#include "vins/estimator/estimator.h"
#include "vins/estimator/feature_manager.h"
#include "vins/estimator/imu_propagator.h"
#include "vins/estimator/imu_types.h"
#include "vins/feature_tracker/feature_frame.h"

namespace vins::estimator::ros_conversions {

/// @brief The stamp of @p header in integer nanoseconds.
std::int64_t stampNs(const std_msgs::Header& header);
using vins::ros_common::toRosTime;

/// @brief The sample of a sensor_msgs/Imu (linear_acceleration = specific force [m/s^2],
/// angular_velocity [rad/s]), NaN and inf values included: the node's ImuGuard drops and counts
/// them.
ImuSample toImuSample(const sensor_msgs::Imu& msg);

/// @brief The FeatureFrame of VINS-Mono's `feature` message (points = (x, y, 1); channels
/// id_of_point, u_of_point, v_of_point, velocity_x_of_point, velocity_y_of_point, found by name,
/// or, as the original's tracker sends them, nameless in that order).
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

/// @brief The pose graph's `match_points`, the original's layout: header.stamp = the query
/// keyframe; points[i] = (x, y) on the old keyframe's normalized plane, z = the estimator's feature
/// id of the matched query point; channel 0 (its name is not read) holds eight values: the old
/// keyframe's body position (3) and orientation (w, x, y, z) in the pose graph's world, then the
/// match's index in the pose graph (the query keyframe's), returned on relo_relative_pose. nullopt
/// with a reason in @p error when the cloud is empty, channel 0 is shorter, or the pose or index
/// is not valid. Non-finite points are skipped.
std::optional<RelocalizationRequest> fromMatchPoints(const sensor_msgs::PointCloud& msg,
                                                     std::string* error);

/// @brief VINS-Mono's `relo_relative_pose`: header.stamp = the query frame, pose = the query body
/// pose in the old body frame, twist.linear.x = the relative yaw [deg], twist.linear.y = the
/// match's index as match_points sent it (the query keyframe's pose-graph index).
nav_msgs::Odometry toReloRelativePose(const RelocalizationResult& result);

}  // namespace vins::estimator::ros_conversions
