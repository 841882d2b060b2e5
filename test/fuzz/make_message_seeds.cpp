/// @file
/// @brief `fuzz_message_seeds <folder>`: writes the seed inputs of fuzz_messages (valid messages,
/// serialized with ros::serialization as roscpp sends them, behind the type byte; see
/// fuzz_messages.cpp) into the folder. The files in test/fuzz/corpus/fuzz_messages/ were made
/// with it; run it again after a change of the input layout.

#include <geometry_msgs/Point32.h>
#include <nav_msgs/Odometry.h>
#include <ros/serialization.h>
#include <sensor_msgs/ChannelFloat32.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

namespace {

namespace ser = ros::serialization;

constexpr uint32_t kSec = 1'403'636'580;  // an EuRoC-like stamp
constexpr int kWidth = 32, kHeight = 24;  // fuzz_messages.cpp's kSeedWidth x kSeedHeight

template <typename M>
void append(std::vector<uint8_t>* bytes, const M& msg) {
  const uint32_t n = ser::serializationLength(msg);
  const size_t at = bytes->size();
  bytes->resize(at + n);
  ser::OStream stream(bytes->data() + at, n);
  ser::serialize(stream, msg);
}

void writeSeed(const std::string& folder, const std::string& name, uint8_t type,
               const std::vector<uint8_t>& messages) {
  std::ofstream out(folder + "/" + name, std::ios::binary);
  out.put(static_cast<char>(type));
  out.write(reinterpret_cast<const char*>(messages.data()),
            static_cast<std::streamsize>(messages.size()));
  if (!out) throw std::runtime_error("cannot write " + folder + "/" + name);
}

std_msgs::Header header(uint32_t nsec, const std::string& frame = "world") {
  std_msgs::Header h;
  h.stamp.sec = kSec;
  h.stamp.nsec = nsec;
  h.frame_id = frame;
  return h;
}

sensor_msgs::ChannelFloat32 channel(const std::string& name, std::vector<float> values) {
  sensor_msgs::ChannelFloat32 c;
  c.name = name;
  c.values = std::move(values);
  return c;
}

geometry_msgs::Point32 point(float x, float y, float z) {
  geometry_msgs::Point32 p;
  p.x = x;
  p.y = y;
  p.z = z;
  return p;
}

sensor_msgs::PointCloud featureCloud(uint32_t nsec) {
  sensor_msgs::PointCloud m;
  m.header = header(nsec);
  std::vector<float> id, u, v, vx, vy;
  for (int i = 0; i < 5; ++i) {
    m.points.push_back(point(-0.2f + 0.1f * i, 0.05f * i, 1.0f));
    id.push_back(static_cast<float>(10 + i));
    u.push_back(100.0f + 40.0f * i);
    v.push_back(200.0f + 10.0f * i);
    vx.push_back(0.01f * i);
    vy.push_back(-0.02f);
  }
  m.channels = {channel("id_of_point", id), channel("u_of_point", u), channel("v_of_point", v),
                channel("velocity_x_of_point", vx), channel("velocity_y_of_point", vy)};
  return m;
}

// The original's layout: points (old x, old y, feature id); one nameless channel holding the old
// pose (p, q w x y z) and the query keyframe's index.
sensor_msgs::PointCloud matchPoints(uint32_t nsec) {
  sensor_msgs::PointCloud m;
  m.header = header(nsec);
  for (int i = 0; i < 4; ++i) m.points.push_back(point(0.1f * i, -0.1f * i, 20.0f + i));
  m.channels = {channel("", {1.0f, 2.0f, 0.5f, 1.0f, 0.0f, 0.0f, 0.0f, 3.0f})};
  return m;
}

sensor_msgs::PointCloud keyframePoints(uint32_t nsec) {
  sensor_msgs::PointCloud m;
  m.header = header(nsec);
  for (int i = 0; i < 3; ++i) {
    m.points.push_back(point(1.0f + i, 2.0f, 0.5f * i));
    m.channels.push_back(channel("", {0.1f * i, -0.1f, 300.0f + i, 200.0f, static_cast<float>(i)}));
  }
  return m;
}

sensor_msgs::Image image(uint32_t nsec, const std::string& encoding, int w, int h, int channels,
                         int seed) {
  sensor_msgs::Image m;
  m.header = header(nsec, "cam0");
  m.height = static_cast<uint32_t>(h);
  m.width = static_cast<uint32_t>(w);
  m.encoding = encoding;
  m.step = static_cast<uint32_t>(w * channels);
  m.data.resize(m.step * m.height);
  uint32_t state = 2166136261u + static_cast<uint32_t>(seed);
  for (uint8_t& b : m.data) {
    state = state * 1664525u + 1013904223u;  // LCG texture
    b = static_cast<uint8_t>(state >> 24);
  }
  return m;
}

sensor_msgs::Imu imu(uint32_t nsec, double ax) {
  sensor_msgs::Imu m;
  m.header = header(nsec, "imu4");
  m.orientation.w = 1.0;
  m.linear_acceleration.x = ax;
  m.linear_acceleration.y = 0.1;
  m.linear_acceleration.z = 0.2;
  m.angular_velocity.x = 0.01;
  m.angular_velocity.y = -0.02;
  m.angular_velocity.z = 0.03;
  return m;
}

nav_msgs::Odometry odometry(uint32_t nsec, double x, double yaw) {
  nav_msgs::Odometry m;
  m.header = header(nsec);
  m.child_frame_id = "body";
  m.pose.pose.position.x = x;
  m.pose.pose.position.y = 2.0;
  m.pose.pose.position.z = 1.0;
  m.pose.pose.orientation.w = std::cos(0.5 * yaw);
  m.pose.pose.orientation.z = std::sin(0.5 * yaw);
  m.twist.twist.linear.x = 0.5;
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_message_seeds <folder>\n";
    return 2;
  }
  const std::string dir = argv[1];
  try {
    std::vector<uint8_t> b;
    append(&b, featureCloud(0));
    writeSeed(dir, "pointcloud_feature", 0, b);
    b.clear();
    append(&b, matchPoints(0));
    writeSeed(dir, "pointcloud_match_points", 0, b);
    b.clear();
    append(&b, keyframePoints(0));
    writeSeed(dir, "pointcloud_keyframe_points", 0, b);
    b.clear();
    append(&b, featureCloud(50'000'000));
    append(&b, matchPoints(50'000'000));
    append(&b, keyframePoints(50'000'000));
    writeSeed(dir, "pointcloud_all_three", 0, b);

    b.clear();
    append(&b, image(0, "mono8", kWidth, kHeight, 1, 1));
    append(&b, image(50'000'000, "mono8", kWidth, kHeight, 1, 2));
    append(&b, image(100'000'000, "mono8", kWidth, kHeight, 1, 2));  // frozen
    append(&b, image(100'000'000, "mono8", kWidth, kHeight, 1, 3));  // duplicate stamp
    writeSeed(dir, "image_mono8_sequence", 1, b);
    b.clear();
    append(&b, image(0, "rgb8", kWidth, kHeight, 3, 4));
    append(&b, image(50'000'000, "bgra8", kWidth, kHeight, 4, 5));
    append(&b, image(100'000'000, "8UC1", kWidth, kHeight, 1, 6));
    writeSeed(dir, "image_colour", 1, b);
    b.clear();
    append(&b, image(0, "mono16", kWidth, kHeight, 2, 7));
    append(&b, image(50'000'000, "mono8", kWidth / 2, kHeight / 2, 1, 8));  // wrong size
    writeSeed(dir, "image_rejected", 1, b);

    b.clear();
    for (int i = 0; i < 24; ++i) append(&b, imu(static_cast<uint32_t>(i) * 5'000'000u, 9.8));
    writeSeed(dir, "imu_200hz", 2, b);
    b.clear();
    append(&b, imu(0, 9.8));
    append(&b, imu(5'000'000, std::numeric_limits<double>::quiet_NaN()));
    append(&b, imu(5'000'000, 9.8));
    append(&b, imu(5'000'000, 9.8));      // duplicate
    append(&b, imu(2'000'000, 9.8));      // out of order
    append(&b, imu(105'000'000, 9.8));    // gap, bridged
    append(&b, imu(905'000'000, 9.8));    // long gap, held
    append(&b, imu(910'000'000, 500.0));  // out of range
    append(&b, imu(915'000'000, 9.8));
    writeSeed(dir, "imu_faults", 2, b);

    b.clear();
    append(&b, odometry(0, 1.0, 0.3));
    append(&b, odometry(50'000'000, 1.1, 0.31));
    writeSeed(dir, "odometry", 3, b);
  } catch (const std::exception& e) {
    std::cerr << "fuzz_message_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
