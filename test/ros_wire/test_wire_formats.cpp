// The messages between the three nodes against the original's layouts (docs/topics.md): each
// test builds a message from the layout description by hand and reads it with our reader, or
// reads our writer's message back by that description only (positions, not names).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "feature_tracker/ros/conversions.h"
#include "pose_graph/ros/conversions.h"
#include "vins_estimator/ros/conversions.h"

namespace {

namespace est_conv = vins::estimator::ros_conversions;
namespace pg_conv = vins::pose_graph::ros_conversions;
namespace tr_conv = vins::tracker::ros_conversions;

geometry_msgs::Point32 point(double x, double y, double z) {
  geometry_msgs::Point32 p;
  p.x = static_cast<float>(x);
  p.y = static_cast<float>(y);
  p.z = static_cast<float>(z);
  return p;
}

sensor_msgs::ChannelFloat32 nameless(std::vector<float> values) {
  sensor_msgs::ChannelFloat32 c;
  c.values = std::move(values);
  return c;
}

std_msgs::Header header(uint32_t sec, uint32_t nsec) {
  std_msgs::Header h;
  h.stamp.sec = sec;
  h.stamp.nsec = nsec;
  h.frame_id = "world";
  return h;
}

// /feature_tracker/feature as the original's tracker sends it: five nameless channels, id, u, v,
// velocity x, velocity y.
sensor_msgs::PointCloud originalFeature() {
  sensor_msgs::PointCloud m;
  m.header = header(12, 500000000);
  m.channels.assign(5, sensor_msgs::ChannelFloat32{});
  for (int i = 0; i < 3; ++i) {
    m.points.push_back(point(0.1 * i, -0.05 * i, 1.0));
    m.channels[0].values.push_back(static_cast<float>(40 + 3 * i));
    m.channels[1].values.push_back(static_cast<float>(100.5 + i));
    m.channels[2].values.push_back(static_cast<float>(200.25 - i));
    m.channels[3].values.push_back(static_cast<float>(0.01 * i));
    m.channels[4].values.push_back(static_cast<float>(-0.02 * i));
  }
  return m;
}

TEST(WireFeature, TheOriginalTrackersNamelessChannelsAreReadByPosition) {
  std::string error;
  const auto frame = est_conv::fromFeatureCloud(originalFeature(), &error);
  ASSERT_TRUE(frame.has_value()) << error;
  EXPECT_EQ(frame->t_ns, 12'500'000'000LL);
  ASSERT_EQ(frame->points.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const vins::tracker::FeaturePoint& p = frame->points[static_cast<size_t>(i)];
    EXPECT_EQ(p.id, 40 + 3 * i);
    EXPECT_NEAR(p.xyz.x(), 0.1 * i, 1e-6);
    EXPECT_NEAR(p.xyz.y(), -0.05 * i, 1e-6);
    EXPECT_NEAR(p.uv_px.x(), 100.5 + i, 1e-4);
    EXPECT_NEAR(p.uv_px.y(), 200.25 - i, 1e-4);
    EXPECT_NEAR(p.velocity_per_s.x(), 0.01 * i, 1e-6);
    EXPECT_NEAR(p.velocity_per_s.y(), -0.02 * i, 1e-6);
  }
}

TEST(WireFeature, AMissingOrShortChannelIsAnError) {
  std::string error;
  sensor_msgs::PointCloud four = originalFeature();
  four.channels.pop_back();
  EXPECT_FALSE(est_conv::fromFeatureCloud(four, &error).has_value());
  EXPECT_NE(error.find("velocity_y_of_point"), std::string::npos) << error;
  sensor_msgs::PointCloud short_channel = originalFeature();
  short_channel.channels[2].values.pop_back();
  EXPECT_FALSE(est_conv::fromFeatureCloud(short_channel, &error).has_value());
  // A channel of another name at a role's position is not taken for that role.
  sensor_msgs::PointCloud renamed = originalFeature();
  renamed.channels[1].name = "intensity";
  EXPECT_FALSE(est_conv::fromFeatureCloud(renamed, &error).has_value());
}

TEST(WireFeature, OurTrackersMessageDecodesByPosition) {
  vins::tracker::FeatureFrame frame;
  frame.t_ns = 7'000'000'123LL;
  for (int i = 0; i < 4; ++i) {
    vins::tracker::FeaturePoint p;
    p.id = 10 + i;
    p.uv_px = Eigen::Vector2d(50.0 + i, 60.0 + 2 * i);
    p.xyz = Eigen::Vector3d(0.2 * i, 0.1, 1.0);
    p.velocity_per_s = Eigen::Vector2d(0.5 * i, -0.25);
    p.track_count = i == 0 ? 1 : 3;  // a new point is not sent
    frame.points.push_back(p);
  }
  std_msgs::Header image_header = header(7, 123);
  image_header.frame_id = "cam0";
  const sensor_msgs::PointCloud m = tr_conv::toFeatureCloud(frame, image_header);
  EXPECT_EQ(m.header.stamp.sec, 7u);
  EXPECT_EQ(m.header.stamp.nsec, 123u);
  EXPECT_EQ(m.header.frame_id, "world");
  ASSERT_EQ(m.points.size(), 3u);
  ASSERT_GE(m.channels.size(), 5u);
  for (size_t c = 0; c < 5; ++c) ASSERT_EQ(m.channels[c].values.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const int i = static_cast<int>(k) + 1;
    EXPECT_FLOAT_EQ(m.points[k].x, static_cast<float>(0.2 * i));
    EXPECT_FLOAT_EQ(m.points[k].z, 1.0f);
    EXPECT_FLOAT_EQ(m.channels[0].values[k], static_cast<float>(10 + i));
    EXPECT_FLOAT_EQ(m.channels[1].values[k], static_cast<float>(50.0 + i));
    EXPECT_FLOAT_EQ(m.channels[2].values[k], static_cast<float>(60.0 + 2 * i));
    EXPECT_FLOAT_EQ(m.channels[3].values[k], static_cast<float>(0.5 * i));
    EXPECT_FLOAT_EQ(m.channels[4].values[k], -0.25f);
  }
}

// /pose_graph/match_points as the original's pose graph sends it.
sensor_msgs::PointCloud originalMatchPoints(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                                            int query_index) {
  sensor_msgs::PointCloud m;
  m.header = header(30, 250);
  for (int id : {5, 9, 17, 30, 31, 44}) m.points.push_back(point(0.01 * id, -0.02 * id, id));
  m.channels.push_back(nameless({static_cast<float>(p.x()), static_cast<float>(p.y()),
                                 static_cast<float>(p.z()), static_cast<float>(q.w()),
                                 static_cast<float>(q.x()), static_cast<float>(q.y()),
                                 static_cast<float>(q.z()), static_cast<float>(query_index)}));
  return m;
}

TEST(WireMatchPoints, TheOriginalLayoutIsRead) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()));
  const Eigen::Vector3d p(1.5, -2.25, 0.75);
  std::string error;
  const auto request = est_conv::fromMatchPoints(originalMatchPoints(p, q, 321), &error);
  ASSERT_TRUE(request.has_value()) << error;
  EXPECT_EQ(request->query_t_ns, 30'000'000'250LL);
  EXPECT_EQ(request->match_index, 321);
  EXPECT_LT((request->p_w_b_old - p).norm(), 1e-6);
  EXPECT_LT((request->R_w_b_old - q.toRotationMatrix()).norm(), 1e-6);
  ASSERT_EQ(request->points.size(), 6u);
  const int ids[6] = {5, 9, 17, 30, 31, 44};
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(request->points[i].feature_id, ids[i]);
    EXPECT_NEAR(request->points[i].old_norm.x(), 0.01 * ids[i], 1e-6);
    EXPECT_NEAR(request->points[i].old_norm.y(), -0.02 * ids[i], 1e-6);
  }
}

TEST(WireMatchPoints, AnInvalidPoseOrChannelIsAnError) {
  std::string error;
  sensor_msgs::PointCloud bad_q = originalMatchPoints(Eigen::Vector3d::Zero(),
                                                      Eigen::Quaterniond::Identity(), 3);
  bad_q.channels[0].values[3] = 2.0f;  // |q| = 2
  EXPECT_FALSE(est_conv::fromMatchPoints(bad_q, &error).has_value());
  sensor_msgs::PointCloud short_channel = bad_q;
  short_channel.channels[0].values.resize(7);
  EXPECT_FALSE(est_conv::fromMatchPoints(short_channel, &error).has_value());
  sensor_msgs::PointCloud empty;
  EXPECT_FALSE(est_conv::fromMatchPoints(empty, &error).has_value());
}

TEST(WireMatchPoints, OurPoseGraphsMessageDecodesWithTheOriginalLayout) {
  vins::pose_graph::RelocalizationMatch match;
  match.query_t_ns = 41'000'000'007LL;
  match.match.query_index = 88;
  match.match.old_index = 12;
  match.feature_ids = {70, 3, 55, 21};  // not in id order: the message must be
  for (int id : match.feature_ids) match.match.old_norm.emplace_back(0.001 * id, 0.5 - 0.01 * id);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(-1.2, Eigen::Vector3d(0.0, 0.1, 1.0).normalized()));
  match.T_w_b_old.linear() = q.toRotationMatrix();
  match.T_w_b_old.translation() = Eigen::Vector3d(3.0, 4.0, -1.0);
  const sensor_msgs::PointCloud m = pg_conv::toMatchPoints(match);
  EXPECT_EQ(est_conv::stampNs(m.header), match.query_t_ns);
  ASSERT_EQ(m.points.size(), 4u);
  const int sorted[4] = {3, 21, 55, 70};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_FLOAT_EQ(m.points[i].z, static_cast<float>(sorted[i]));
    EXPECT_FLOAT_EQ(m.points[i].x, static_cast<float>(0.001 * sorted[i]));
    EXPECT_FLOAT_EQ(m.points[i].y, static_cast<float>(0.5 - 0.01 * sorted[i]));
  }
  ASSERT_GE(m.channels.size(), 1u);
  const std::vector<float>& v = m.channels[0].values;
  ASSERT_EQ(v.size(), 8u);  // the original reads values 0..7 of channel 0
  EXPECT_FLOAT_EQ(v[0], 3.0f);
  EXPECT_FLOAT_EQ(v[1], 4.0f);
  EXPECT_FLOAT_EQ(v[2], -1.0f);
  const double sign = v[3] * q.w() < 0 ? -1.0 : 1.0;  // q and -q are one rotation
  EXPECT_NEAR(sign * v[3], q.w(), 1e-6);
  EXPECT_NEAR(sign * v[4], q.x(), 1e-6);
  EXPECT_NEAR(sign * v[5], q.y(), 1e-6);
  EXPECT_NEAR(sign * v[6], q.z(), 1e-6);
  EXPECT_FLOAT_EQ(v[7], 88.0f);  // the QUERY keyframe's index
}

TEST(WireReloRelativePose, CarriesTheIndexMatchPointsSent) {
  vins::estimator::RelocalizationResult r;
  r.query_t_ns = 41'000'000'007LL;
  r.match_index = 88;
  r.relative_yaw_deg = -12.5;
  r.p_old_query = Eigen::Vector3d(0.5, -0.25, 0.125);
  r.R_old_query = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const nav_msgs::Odometry m = est_conv::toReloRelativePose(r);
  EXPECT_EQ(pg_conv::stampNs(m.header), r.query_t_ns);
  EXPECT_DOUBLE_EQ(m.twist.twist.linear.x, -12.5);
  EXPECT_DOUBLE_EQ(m.twist.twist.linear.y, 88.0);
  EXPECT_DOUBLE_EQ(m.pose.pose.position.x, 0.5);
  EXPECT_DOUBLE_EQ(m.pose.pose.position.y, -0.25);
  EXPECT_DOUBLE_EQ(m.pose.pose.position.z, 0.125);
  EXPECT_NEAR(m.pose.pose.orientation.w, std::cos(0.15), 1e-12);
  EXPECT_NEAR(m.pose.pose.orientation.z, std::sin(0.15), 1e-12);
}

TEST(WireKeyframePoint, OurEstimatorsMessageDecodesWithTheOriginalLayout) {
  std::vector<vins::estimator::KeyframePoint> points(3);
  for (int i = 0; i < 3; ++i) {
    points[static_cast<size_t>(i)].id = 100 + i;
    points[static_cast<size_t>(i)].p_w = Eigen::Vector3d(1.0 + i, 2.0, 3.0 - i);
    points[static_cast<size_t>(i)].xyz = Eigen::Vector3d(0.1 * i, -0.1, 1.0);
    points[static_cast<size_t>(i)].uv_px = Eigen::Vector2d(300.0 + i, 200.0 - i);
  }
  const sensor_msgs::PointCloud m = est_conv::toKeyframePoints(points, est_conv::toRosTime(9));
  ASSERT_EQ(m.points.size(), 3u);
  ASSERT_EQ(m.channels.size(), 3u);  // one channel per point
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_FLOAT_EQ(m.points[i].x, static_cast<float>(1.0 + static_cast<double>(i)));
    const std::vector<float>& v = m.channels[i].values;
    ASSERT_EQ(v.size(), 5u);
    EXPECT_FLOAT_EQ(v[0], static_cast<float>(0.1 * static_cast<double>(i)));
    EXPECT_FLOAT_EQ(v[1], -0.1f);
    EXPECT_FLOAT_EQ(v[2], static_cast<float>(300.0 + static_cast<double>(i)));
    EXPECT_FLOAT_EQ(v[3], static_cast<float>(200.0 - static_cast<double>(i)));
    EXPECT_FLOAT_EQ(v[4], static_cast<float>(100 + i));
  }
}

TEST(WireKeyframePoint, TheOriginalLayoutIsReadByThePoseGraph) {
  sensor_msgs::PointCloud m;
  m.header = header(5, 0);
  for (int i = 0; i < 4; ++i) {
    m.points.push_back(point(i, 2.0 * i, -1.0));
    m.channels.push_back(nameless({0.05f * static_cast<float>(i), 0.1f, 320.0f + static_cast<float>(i),
                                   240.0f, static_cast<float>(7 * i)}));
  }
  std::string error;
  const auto points = pg_conv::fromKeyframePoints(m, &error);
  ASSERT_TRUE(points.has_value()) << error;
  ASSERT_EQ(points->size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const vins::pose_graph::KeyframePoint& p = (*points)[i];
    EXPECT_DOUBLE_EQ(p.p_w.y(), 2.0 * static_cast<double>(i));
    EXPECT_NEAR(p.norm.x(), 0.05 * static_cast<double>(i), 1e-6);
    EXPECT_DOUBLE_EQ(p.px.x(), 320.0 + static_cast<double>(i));
    EXPECT_EQ(p.feature_id, 7 * static_cast<int>(i));
  }
}

}  // namespace
