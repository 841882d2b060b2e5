#include "visualization.h"

#include <geometry_msgs/Point.h>
#include <geometry_msgs/PoseStamped.h>

namespace vins::ros_common {

namespace {

geometry_msgs::Point toPoint(const Eigen::Vector3d& p) {
  geometry_msgs::Point q;
  q.x = p.x();
  q.y = p.y();
  q.z = p.z();
  return q;
}

visualization_msgs::Marker marker(const ros::Time& stamp, const std::string& ns, int type,
                                  const Rgba& colour) {
  visualization_msgs::Marker m;
  m.header.stamp = stamp;
  m.header.frame_id = "world";
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.color.r = colour.r;
  m.color.g = colour.g;
  m.color.b = colour.b;
  m.color.a = colour.a;
  return m;
}

}  // namespace

ros::Time toRosTime(std::int64_t t_ns) {
  ros::Time t;
  t.fromNSec(t_ns > 0 ? static_cast<std::uint64_t>(t_ns) : 0U);
  return t;
}

visualization_msgs::MarkerArray toCameraMarkers(const Eigen::Isometry3d& T_w_c, double size_m,
                                                const ros::Time& stamp, const std::string& ns,
                                                const Rgba& colour) {
  visualization_msgs::Marker m =
      marker(stamp, ns, visualization_msgs::Marker::LINE_LIST, colour);
  m.scale.x = 0.02 * size_m / 0.4;
  // The optical centre and the four corners of an image plane at depth 0.6 size, aspect 4:3, in
  // the camera frame (z forward, x right, y down).
  const double d = 0.6 * size_m, hw = 0.5 * size_m, hh = 0.375 * size_m;
  const Eigen::Vector3d c = T_w_c * Eigen::Vector3d::Zero();
  const Eigen::Vector3d corners[4] = {
      T_w_c * Eigen::Vector3d(-hw, -hh, d), T_w_c * Eigen::Vector3d(hw, -hh, d),
      T_w_c * Eigen::Vector3d(hw, hh, d), T_w_c * Eigen::Vector3d(-hw, hh, d)};
  const auto add = [&m](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    m.points.push_back(toPoint(a));
    m.points.push_back(toPoint(b));
  };
  for (int i = 0; i < 4; ++i) {
    add(c, corners[i]);
    add(corners[i], corners[(i + 1) % 4]);
  }
  // The image's top side (y negative) marked by a small triangle.
  const Eigen::Vector3d top = T_w_c * Eigen::Vector3d(0.0, -1.6 * hh, d);
  add(corners[0], top);
  add(top, corners[1]);
  visualization_msgs::MarkerArray arr;
  arr.markers.push_back(m);
  return arr;
}

visualization_msgs::Marker toPositionsMarker(const std::vector<Eigen::Vector3d>& positions_w,
                                             const ros::Time& stamp, const std::string& ns,
                                             double size_m, const Rgba& colour) {
  visualization_msgs::Marker m =
      marker(stamp, ns, visualization_msgs::Marker::SPHERE_LIST, colour);
  m.scale.x = m.scale.y = m.scale.z = size_m;
  m.points.reserve(positions_w.size());
  for (const Eigen::Vector3d& p : positions_w) m.points.push_back(toPoint(p));
  return m;
}

visualization_msgs::Marker toSegmentsMarker(
    const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& segments_w,
    const ros::Time& stamp, const std::string& ns, double width_m, const Rgba& colour) {
  visualization_msgs::Marker m =
      marker(stamp, ns, visualization_msgs::Marker::LINE_LIST, colour);
  m.scale.x = width_m;
  m.points.reserve(2 * segments_w.size());
  for (const auto& [a, b] : segments_w) {
    m.points.push_back(toPoint(a));
    m.points.push_back(toPoint(b));
  }
  return m;
}

nav_msgs::Path toPath(const std::vector<PathPose>& poses, const ros::Time& stamp,
                      const Eigen::Vector3d& shift_w) {
  nav_msgs::Path path;
  path.header.stamp = stamp;
  path.header.frame_id = "world";
  path.poses.reserve(poses.size());
  for (const PathPose& pose : poses) {
    geometry_msgs::PoseStamped ps;
    ps.header.stamp = toRosTime(pose.t_ns);
    ps.header.frame_id = "world";
    const Eigen::Vector3d p = pose.T_w_b.translation() + shift_w;
    const Eigen::Quaterniond q = Eigen::Quaterniond(pose.T_w_b.linear()).normalized();
    ps.pose.position.x = p.x();
    ps.pose.position.y = p.y();
    ps.pose.position.z = p.z();
    ps.pose.orientation.w = q.w();
    ps.pose.orientation.x = q.x();
    ps.pose.orientation.y = q.y();
    ps.pose.orientation.z = q.z();
    path.poses.push_back(ps);
  }
  return path;
}

}  // namespace vins::ros_common
