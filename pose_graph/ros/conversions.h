#pragma once
/// @file
/// @brief ROS message conversions of the pose_graph node (the only pose-graph code that knows ROS).
///
/// `match_points` (sensor_msgs/PointCloud, published on ~match_points for the estimator's
/// relocalization when a verified loop is found and `fast_relocalization` is 1), the original's
/// layout:
///  - header.stamp: the stamp of the QUERY keyframe (a frame still in the estimator's window);
///    header.frame_id "world";
///  - points[i] = (x, y, id): (x, y) the matched point's normalized coordinates in the OLD
///    keyframe's camera (undistorted), z the estimator's feature id of the query point matched to
///    it (the id in keyframe_point); in increasing id order;
///  - one nameless channel of eight values: the old keyframe's loop-corrected body (IMU) position
///    (3) and orientation (w, x, y, z) in the pose graph's world, then the QUERY keyframe's
///    pose-graph index, which the estimator returns on relo_relative_pose (twist.linear.y).
///  An empty cloud is never published.

#include <geometry_msgs/Pose.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Header.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "visualization.h"
#include "vins/pose_graph/loop_closure.h"

namespace vins::pose_graph::ros_conversions {

/// @brief The stamp of @p header in integer nanoseconds.
std::int64_t stampNs(const std_msgs::Header& header);
using vins::ros_common::toRosTime;

/// @brief The pose of an Odometry message; nullopt when not finite or the quaternion is not of
/// unit norm (within 1e-3).
std::optional<Eigen::Isometry3d> fromOdometry(const nav_msgs::Odometry& msg);
geometry_msgs::Pose toPose(const Eigen::Isometry3d& T);

/// @brief The estimator's `keyframe_point` (points = world points; channel i = [x, y (normalized),
/// u, v (pixels), id] of point i). nullopt with a reason in @p error when the channel count
/// differs from the point count or a channel has fewer than 5 values. Non-finite entries are kept
/// (LoopClosure drops them).
std::optional<std::vector<KeyframePoint>> fromKeyframePoints(const sensor_msgs::PointCloud& msg,
                                                             std::string* error);

/// @brief An image as 8-bit grayscale (mono8 / 8UC1 shared, bgr8 / rgb8 / bgra8 / rgba8
/// converted); empty with a reason in @p error otherwise, or when the layout does not match the
/// data (step, size).
cv::Mat toMono8(const sensor_msgs::ImageConstPtr& msg, std::string* error);

/// @brief The `match_points` message of a loop (layout in the file comment).
sensor_msgs::PointCloud toMatchPoints(const RelocalizationMatch& match);

}  // namespace vins::pose_graph::ros_conversions
