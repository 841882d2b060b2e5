#pragma once
/// @file
/// @brief ROS message conversions of the pose_graph node (the only pose-graph code that knows ROS).
///
/// `match_points` (sensor_msgs/PointCloud, published on ~match_points for the estimator's
/// relocalization when a verified loop is found and `fast_relocalization` is 1):
///  - header.stamp: the stamp of the QUERY keyframe (a frame still in the estimator's window);
///    header.frame_id "world";
///  - points[i] = (x, y, 1): the matched point's normalized coordinates in the OLD keyframe's
///    camera (x/z, y/z, undistorted);
///  - channels, each with exactly points.size() values (the same value repeated where it belongs
///    to the whole match), found by name:
///      "feature_id"  the tracker's id of the query feature matched to points[i] (the id in the
///                    estimator's keyframe_point message);
///      "old_index"   the old keyframe's pose-graph index;
///      "old_px", "old_py", "old_pz", "old_qw", "old_qx", "old_qy", "old_qz"
///                    the old keyframe's loop-corrected body (IMU) pose T_w_b in the pose graph's
///                    world (what VINS-Mono sends as the loop frame's pose), Hamilton quaternion.
///  An empty cloud is never published.

#include <geometry_msgs/Pose.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/time.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vins/pose_graph/loop_closure.h"

namespace vins::pose_graph::ros_conversions {

/// @brief The stamp of @p header in integer nanoseconds.
std::int64_t stampNs(const std_msgs::Header& header);
/// @brief Integer nanoseconds as a ros::Time (negative stamps clamp to 0).
ros::Time toRosTime(std::int64_t t_ns);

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

/// @brief A Path of @p poses in "world", shifted by (@p shift_x, @p shift_y, 0).
nav_msgs::Path toPath(const std::vector<CorrectedPose>& poses, double shift_x, double shift_y,
                      const ros::Time& stamp);

/// @brief A camera drawn as a wire pyramid (LINE_LIST) of size @p size_m at @p T_w_c, plus its
/// optical axis, in a MarkerArray (namespace "camera_pose_visual").
visualization_msgs::MarkerArray toCameraMarkers(const Eigen::Isometry3d& T_w_c, double size_m,
                                                const ros::Time& stamp);

/// @brief A SPHERE_LIST of positions (the recent corrected odometry).
visualization_msgs::Marker toPositionsMarker(const std::vector<Eigen::Vector3d>& positions,
                                             const ros::Time& stamp);

}  // namespace vins::pose_graph::ros_conversions
