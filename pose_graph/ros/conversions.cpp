#include "conversions.h"

#include <cv_bridge/cv_bridge.h>
#include <geometry_msgs/Point.h>
#include <sensor_msgs/ChannelFloat32.h>
#include <sensor_msgs/image_encodings.h>

#include <algorithm>
#include <cmath>

#include "vins/common/image_layout.h"

namespace vins::pose_graph::ros_conversions {

namespace enc = sensor_msgs::image_encodings;

std::int64_t stampNs(const std_msgs::Header& header) {
  return static_cast<std::int64_t>(header.stamp.sec) * 1'000'000'000LL +
         static_cast<std::int64_t>(header.stamp.nsec);
}

ros::Time toRosTime(std::int64_t t_ns) {
  if (t_ns < 0) t_ns = 0;
  ros::Time t;
  t.sec = static_cast<uint32_t>(t_ns / 1'000'000'000LL);
  t.nsec = static_cast<uint32_t>(t_ns % 1'000'000'000LL);
  return t;
}

std::optional<Eigen::Isometry3d> fromOdometry(const nav_msgs::Odometry& msg) {
  const auto& p = msg.pose.pose.position;
  const auto& o = msg.pose.pose.orientation;
  const Eigen::Vector3d t(p.x, p.y, p.z);
  Eigen::Quaterniond q(o.w, o.x, o.y, o.z);
  if (!t.allFinite() || !q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-3) {
    return std::nullopt;
  }
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = t;
  return T;
}

geometry_msgs::Pose toPose(const Eigen::Isometry3d& T) {
  geometry_msgs::Pose pose;
  pose.position.x = T.translation().x();
  pose.position.y = T.translation().y();
  pose.position.z = T.translation().z();
  const Eigen::Quaterniond q = Eigen::Quaterniond(T.linear()).normalized();
  pose.orientation.w = q.w();
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  return pose;
}

std::optional<std::vector<KeyframePoint>> fromKeyframePoints(const sensor_msgs::PointCloud& msg,
                                                             std::string* error) {
  if (msg.channels.size() != msg.points.size()) {
    *error = std::to_string(msg.points.size()) + " points but " +
             std::to_string(msg.channels.size()) + " channels (one per point expected)";
    return std::nullopt;
  }
  std::vector<KeyframePoint> out;
  out.reserve(msg.points.size());
  for (size_t i = 0; i < msg.points.size(); ++i) {
    const std::vector<float>& v = msg.channels[i].values;
    if (v.size() < 5) {
      *error = "channel " + std::to_string(i) + " has " + std::to_string(v.size()) +
               " values (x, y, u, v, id expected)";
      return std::nullopt;
    }
    KeyframePoint kp;
    kp.p_w = Eigen::Vector3d(msg.points[i].x, msg.points[i].y, msg.points[i].z);
    kp.norm = Eigen::Vector2d(v[0], v[1]);
    kp.px = Eigen::Vector2d(v[2], v[3]);
    kp.feature_id = std::isfinite(v[4]) ? static_cast<int>(std::lround(v[4])) : -1;
    out.push_back(kp);
  }
  return out;
}

cv::Mat toMono8(const sensor_msgs::ImageConstPtr& msg, std::string* error) {
  const std::string& e = msg->encoding;
  const bool mono = e == enc::MONO8 || e == enc::TYPE_8UC1;
  const bool rgb = e == enc::BGR8 || e == enc::RGB8;
  if (!mono && !rgb && e != enc::BGRA8 && e != enc::RGBA8) {
    *error = "unsupported encoding '" + e + "' (expected mono8, bgr8 or rgb8)";
    return cv::Mat();
  }
  const std::string malformed = vins::common::imageLayoutProblem(
      msg->width, msg->height, msg->step, msg->data.size(), mono ? 1 : rgb ? 3 : 4);
  if (!malformed.empty()) {
    *error = malformed;
    return cv::Mat();
  }
  try {
    // 8UC1 carries no colour meaning; take it as mono8 like the original does.
    if (mono) return cv_bridge::toCvShare(msg, e)->image;
    return cv_bridge::toCvCopy(msg, enc::MONO8)->image;
  } catch (const cv_bridge::Exception& ex) {
    *error = std::string("cv_bridge: ") + ex.what();
  } catch (const cv::Exception& ex) {
    *error = std::string("OpenCV: ") + ex.what();
  }
  return cv::Mat();
}

sensor_msgs::PointCloud toMatchPoints(const RelocalizationMatch& match) {
  sensor_msgs::PointCloud cloud;
  cloud.header.stamp = toRosTime(match.query_t_ns);
  cloud.header.frame_id = "world";
  const char* names[9] = {"feature_id", "old_index", "old_px", "old_py", "old_pz",
                          "old_qw",     "old_qx",    "old_qy", "old_qz"};
  cloud.channels.resize(9);
  for (int c = 0; c < 9; ++c) cloud.channels[c].name = names[c];
  const Eigen::Vector3d p = match.T_w_b_old.translation();
  const Eigen::Quaterniond q = Eigen::Quaterniond(match.T_w_b_old.linear()).normalized();
  const float whole[8] = {static_cast<float>(match.match.old_index),
                          static_cast<float>(p.x()),
                          static_cast<float>(p.y()),
                          static_cast<float>(p.z()),
                          static_cast<float>(q.w()),
                          static_cast<float>(q.x()),
                          static_cast<float>(q.y()),
                          static_cast<float>(q.z())};
  const size_t n = std::min(match.feature_ids.size(), match.match.old_norm.size());
  for (size_t i = 0; i < n; ++i) {
    geometry_msgs::Point32 pt;
    pt.x = static_cast<float>(match.match.old_norm[i].x());
    pt.y = static_cast<float>(match.match.old_norm[i].y());
    pt.z = 1.0f;
    cloud.points.push_back(pt);
    cloud.channels[0].values.push_back(static_cast<float>(match.feature_ids[i]));
    for (int c = 0; c < 8; ++c) cloud.channels[c + 1].values.push_back(whole[c]);
  }
  return cloud;
}

nav_msgs::Path toPath(const std::vector<CorrectedPose>& poses, double shift_x, double shift_y,
                      const ros::Time& stamp) {
  nav_msgs::Path path;
  path.header.stamp = stamp;
  path.header.frame_id = "world";
  path.poses.reserve(poses.size());
  for (const CorrectedPose& c : poses) {
    geometry_msgs::PoseStamped ps;
    ps.header.stamp = toRosTime(c.t_ns);
    ps.header.frame_id = "world";
    ps.pose = toPose(c.T_w_b);
    ps.pose.position.x += shift_x;
    ps.pose.position.y += shift_y;
    path.poses.push_back(ps);
  }
  return path;
}

visualization_msgs::MarkerArray toCameraMarkers(const Eigen::Isometry3d& T_w_c, double size_m,
                                                const ros::Time& stamp) {
  visualization_msgs::Marker m;
  m.header.stamp = stamp;
  m.header.frame_id = "world";
  m.ns = "camera_pose_visual";
  m.id = 0;
  m.type = visualization_msgs::Marker::LINE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = 0.02 * size_m / 0.4;
  m.color.r = 0.0f;
  m.color.g = 1.0f;
  m.color.b = 0.0f;
  m.color.a = 1.0f;
  // A pyramid: the optical centre and the four corners of an image plane at depth 0.6 size,
  // aspect 4:3, in the camera frame (z forward, x right, y down).
  const double d = 0.6 * size_m, hw = 0.5 * size_m, hh = 0.375 * size_m;
  const Eigen::Vector3d c = T_w_c * Eigen::Vector3d::Zero();
  const Eigen::Vector3d corners[4] = {
      T_w_c * Eigen::Vector3d(-hw, -hh, d), T_w_c * Eigen::Vector3d(hw, -hh, d),
      T_w_c * Eigen::Vector3d(hw, hh, d), T_w_c * Eigen::Vector3d(-hw, hh, d)};
  auto add = [&m](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    geometry_msgs::Point pa, pb;
    pa.x = a.x();
    pa.y = a.y();
    pa.z = a.z();
    pb.x = b.x();
    pb.y = b.y();
    pb.z = b.z();
    m.points.push_back(pa);
    m.points.push_back(pb);
  };
  for (int i = 0; i < 4; ++i) {
    add(c, corners[i]);
    add(corners[i], corners[(i + 1) % 4]);
  }
  // The "up" side of the image (y negative) marked by a small triangle.
  const Eigen::Vector3d top = T_w_c * Eigen::Vector3d(0.0, -1.6 * hh, d);
  add(corners[0], top);
  add(top, corners[1]);
  visualization_msgs::MarkerArray arr;
  arr.markers.push_back(m);
  return arr;
}

visualization_msgs::Marker toPositionsMarker(const std::vector<Eigen::Vector3d>& positions,
                                             const ros::Time& stamp) {
  visualization_msgs::Marker m;
  m.header.stamp = stamp;
  m.header.frame_id = "world";
  m.ns = "key_odometrys";
  m.id = 0;
  m.type = visualization_msgs::Marker::SPHERE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 0.1;
  m.color.r = 1.0f;
  m.color.a = 1.0f;
  for (const Eigen::Vector3d& p : positions) {
    geometry_msgs::Point q;
    q.x = p.x();
    q.y = p.y();
    q.z = p.z();
    m.points.push_back(q);
  }
  return m;
}

}  // namespace vins::pose_graph::ros_conversions
