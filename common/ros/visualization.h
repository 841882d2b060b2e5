#pragma once
/// @file
/// @brief rviz markers and paths the nodes share (ROS builds only): the camera as a wire pyramid,
/// a list of positions, a list of segments, a path of stamped poses.

#include <nav_msgs/Path.h>
#include <ros/time.h>
#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace vins::ros_common {

/// @brief An RGBA colour, each in [0, 1].
struct Rgba {
  float r = 0.0f, g = 0.0f, b = 0.0f, a = 1.0f;
};

/// @brief A camera drawn as a wire pyramid (LINE_LIST) of size @p size_m at @p T_w_c (z forward,
/// y down), with a small triangle on the image's top side, in a MarkerArray of namespace @p ns.
visualization_msgs::MarkerArray toCameraMarkers(const Eigen::Isometry3d& T_w_c, double size_m,
                                                const ros::Time& stamp, const std::string& ns,
                                                const Rgba& colour);

/// @brief A SPHERE_LIST of @p positions_w in "world" (namespace @p ns, sphere diameter
/// @p size_m).
visualization_msgs::Marker toPositionsMarker(const std::vector<Eigen::Vector3d>& positions_w,
                                             const ros::Time& stamp, const std::string& ns,
                                             double size_m, const Rgba& colour);

/// @brief A LINE_LIST of @p segments_w (each a pair of world points) in "world".
visualization_msgs::Marker toSegmentsMarker(
    const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& segments_w,
    const ros::Time& stamp, const std::string& ns, double width_m, const Rgba& colour);

/// @brief A pose of a path: its stamp [ns] and the body pose T_w_b.
struct PathPose {
  std::int64_t t_ns = 0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
};

/// @brief A Path in "world" of @p poses, each shifted by @p shift_w (the pose graph's
/// visualization_shift_x/y).
nav_msgs::Path toPath(const std::vector<PathPose>& poses, const ros::Time& stamp,
                      const Eigen::Vector3d& shift_w = Eigen::Vector3d::Zero());

/// @brief Integer nanoseconds as a ros::Time (negative stamps clamp to 0).
ros::Time toRosTime(std::int64_t t_ns);

}  // namespace vins::ros_common
