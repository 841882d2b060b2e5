#include "conversions.h"

#include <geometry_msgs/Point32.h>
#include <sensor_msgs/ChannelFloat32.h>

#include <array>
#include <cmath>

namespace vins::estimator::ros_conversions {

namespace {

geometry_msgs::Point32 toPoint32(const Eigen::Vector3d& p) {
  geometry_msgs::Point32 q;
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
  return q;
}

}  // namespace

std::int64_t stampNs(const std_msgs::Header& header) {
  return static_cast<std::int64_t>(header.stamp.sec) * 1'000'000'000LL +
         static_cast<std::int64_t>(header.stamp.nsec);
}

ImuSample toImuSample(const sensor_msgs::Imu& msg) {
  const auto& a = msg.linear_acceleration;
  const auto& w = msg.angular_velocity;
  ImuSample s;
  s.t_ns = stampNs(msg.header);
  s.acc_mps2 = Eigen::Vector3d(a.x, a.y, a.z);
  s.gyr_radps = Eigen::Vector3d(w.x, w.y, w.z);
  return s;
}

namespace {

/// The channel of @p msg holding role @p c of @p names: the one named names[c], else (the
/// original's layout, nameless channels in the role order) channel c when its name is empty. It
/// must hold one value per point. nullptr with a reason in @p error otherwise.
template <std::size_t N>
const std::vector<float>* findChannel(const sensor_msgs::PointCloud& msg,
                                      const std::array<const char*, N>& names, std::size_t c,
                                      std::string* error) {
  const std::vector<float>* found = nullptr;
  for (const sensor_msgs::ChannelFloat32& channel : msg.channels) {
    if (channel.name == names[c]) found = &channel.values;
  }
  if (found == nullptr && c < msg.channels.size() && msg.channels[c].name.empty()) {
    found = &msg.channels[c].values;
  }
  if (found == nullptr) {
    *error = std::string("no channel '") + names[c] + "' and no nameless channel " +
             std::to_string(c);
    return nullptr;
  }
  if (found->size() != msg.points.size()) {
    *error = std::string("channel '") + names[c] + "' has " + std::to_string(found->size()) +
             " values for " + std::to_string(msg.points.size()) + " points";
    return nullptr;
  }
  return found;
}

}  // namespace

std::optional<tracker::FeatureFrame> fromFeatureCloud(const sensor_msgs::PointCloud& msg,
                                                      std::string* error) {
  const std::array<const char*, 5> names = {"id_of_point", "u_of_point", "v_of_point",
                                            "velocity_x_of_point", "velocity_y_of_point"};
  std::array<const std::vector<float>*, 5> ch{};
  for (std::size_t c = 0; c < names.size(); ++c) {
    ch[c] = findChannel(msg, names, c, error);
    if (ch[c] == nullptr) return std::nullopt;
  }
  tracker::FeatureFrame frame;
  frame.t_ns = stampNs(msg.header);
  frame.publish = true;
  frame.points.reserve(msg.points.size());
  for (std::size_t i = 0; i < msg.points.size(); ++i) {
    const geometry_msgs::Point32& q = msg.points[i];
    tracker::FeaturePoint p;
    p.id = static_cast<std::int64_t>(std::llround((*ch[0])[i]));
    p.xyz = Eigen::Vector3d(q.x, q.y, q.z);
    p.uv_px = Eigen::Vector2d((*ch[1])[i], (*ch[2])[i]);
    p.velocity_per_s = Eigen::Vector2d((*ch[3])[i], (*ch[4])[i]);
    p.track_count = 2;
    if (!p.xyz.allFinite() || !p.uv_px.allFinite() || !p.velocity_per_s.allFinite() ||
        !std::isfinite((*ch[0])[i])) {
      *error = "point " + std::to_string(i) + " is not finite";
      return std::nullopt;
    }
    frame.points.push_back(p);
  }
  return frame;
}

geometry_msgs::Pose toPose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  geometry_msgs::Pose pose;
  pose.position.x = p.x();
  pose.position.y = p.y();
  pose.position.z = p.z();
  pose.orientation.w = q.w();
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  return pose;
}

nav_msgs::Odometry toOdometry(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                              const ros::Time& stamp, const std::string& frame_id,
                              const std::string& child_frame_id) {
  nav_msgs::Odometry odom;
  odom.header.stamp = stamp;
  odom.header.frame_id = frame_id;
  odom.child_frame_id = child_frame_id;
  odom.pose.pose = toPose(p, q);
  return odom;
}

nav_msgs::Odometry toOdometry(const NavState& state, const ros::Time& stamp,
                              const std::string& frame_id, const std::string& child_frame_id) {
  nav_msgs::Odometry odom = toOdometry(state.p_w_b, state.q_w_b, stamp, frame_id, child_frame_id);
  odom.twist.twist.linear.x = state.v_w.x();
  odom.twist.twist.linear.y = state.v_w.y();
  odom.twist.twist.linear.z = state.v_w.z();
  return odom;
}

geometry_msgs::TransformStamped toTransform(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                                            const ros::Time& stamp, const std::string& parent,
                                            const std::string& child) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = p.x();
  t.transform.translation.y = p.y();
  t.transform.translation.z = p.z();
  t.transform.rotation.w = q.w();
  t.transform.rotation.x = q.x();
  t.transform.rotation.y = q.y();
  t.transform.rotation.z = q.z();
  return t;
}

sensor_msgs::PointCloud toPointCloud(const std::vector<Eigen::Vector3d>& points_w,
                                     const ros::Time& stamp, const std::string& frame_id) {
  sensor_msgs::PointCloud cloud;
  cloud.header.stamp = stamp;
  cloud.header.frame_id = frame_id;
  cloud.points.reserve(points_w.size());
  for (const Eigen::Vector3d& p : points_w) cloud.points.push_back(toPoint32(p));
  return cloud;
}

sensor_msgs::PointCloud toKeyframePoints(const std::vector<KeyframePoint>& points,
                                         const ros::Time& stamp) {
  sensor_msgs::PointCloud cloud;
  cloud.header.stamp = stamp;
  cloud.header.frame_id = "world";
  for (const KeyframePoint& p : points) {
    cloud.points.push_back(toPoint32(p.p_w));
    sensor_msgs::ChannelFloat32 ch;
    ch.values = {static_cast<float>(p.xyz.x()), static_cast<float>(p.xyz.y()),
                 static_cast<float>(p.uv_px.x()), static_cast<float>(p.uv_px.y()),
                 static_cast<float>(p.id)};
    cloud.channels.push_back(std::move(ch));
  }
  return cloud;
}

std::optional<RelocalizationRequest> fromMatchPoints(const sensor_msgs::PointCloud& msg,
                                                     std::string* error) {
  if (msg.points.empty()) {
    *error = "no points";
    return std::nullopt;
  }
  if (msg.channels.empty() || msg.channels[0].values.size() < 8) {
    *error = "channel 0 must hold the old pose (px, py, pz, qw, qx, qy, qz) and the index";
    return std::nullopt;
  }
  const std::vector<float>& whole = msg.channels[0].values;
  const Eigen::Vector3d p(whole[0], whole[1], whole[2]);
  const Eigen::Quaterniond q(whole[3], whole[4], whole[5], whole[6]);
  const double index = whole[7];
  if (!std::isfinite(index) || index < 0.0 || !p.allFinite() || !q.coeffs().allFinite() ||
      std::abs(q.norm() - 1.0) > 1e-3) {
    *error = "the old keyframe's pose or the match's index is not valid";
    return std::nullopt;
  }
  RelocalizationRequest request;
  request.query_t_ns = stampNs(msg.header);
  request.match_index = static_cast<int>(std::lround(index));
  request.R_w_b_old = q.normalized().toRotationMatrix();
  request.p_w_b_old = p;
  for (const geometry_msgs::Point32& pt : msg.points) {
    if (!std::isfinite(pt.z) || !std::isfinite(pt.x) || !std::isfinite(pt.y)) continue;
    request.points.push_back({static_cast<std::int64_t>(std::llround(pt.z)),
                              Eigen::Vector2d(pt.x, pt.y)});
  }
  return request;
}

nav_msgs::Odometry toReloRelativePose(const RelocalizationResult& result) {
  nav_msgs::Odometry odom;
  odom.header.stamp = toRosTime(result.query_t_ns);
  odom.header.frame_id = "world";
  odom.pose.pose = toPose(result.p_old_query, Eigen::Quaterniond(result.R_old_query).normalized());
  odom.twist.twist.linear.x = result.relative_yaw_deg;
  odom.twist.twist.linear.y = result.match_index;
  return odom;
}

}  // namespace vins::estimator::ros_conversions
