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
  // The original's estimator walks the points in increasing id order.
  const size_t n = std::min(match.feature_ids.size(), match.match.old_norm.size());
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&match](size_t a, size_t b) {
    return match.feature_ids[a] < match.feature_ids[b];
  });
  cloud.points.reserve(n);
  for (const size_t i : order) {
    geometry_msgs::Point32 pt;
    pt.x = static_cast<float>(match.match.old_norm[i].x());
    pt.y = static_cast<float>(match.match.old_norm[i].y());
    pt.z = static_cast<float>(match.feature_ids[i]);
    cloud.points.push_back(pt);
  }
  const Eigen::Vector3d p = match.T_w_b_old.translation();
  const Eigen::Quaterniond q = Eigen::Quaterniond(match.T_w_b_old.linear()).normalized();
  sensor_msgs::ChannelFloat32 pose_and_index;
  pose_and_index.values = {static_cast<float>(p.x()),  static_cast<float>(p.y()),
                           static_cast<float>(p.z()),  static_cast<float>(q.w()),
                           static_cast<float>(q.x()),  static_cast<float>(q.y()),
                           static_cast<float>(q.z()),  static_cast<float>(match.match.query_index)};
  cloud.channels.push_back(std::move(pose_and_index));
  return cloud;
}

}  // namespace vins::pose_graph::ros_conversions
