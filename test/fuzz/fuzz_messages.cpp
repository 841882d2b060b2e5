/// @file
/// @brief libFuzzer target `fuzz_messages`: the input bytes as serialized ROS messages, through
/// the conversions (and the guards after them) that the nodes' callbacks run on what they receive.
///
/// Input layout: byte 0 selects the type (modulo 4), the rest is a sequence of serialized messages
/// of that type (ros::serialization, as roscpp reads them off the wire), fed in order to the same
/// guards, so the guards' state (stamps, previous image) is exercised too:
///   0  sensor_msgs/PointCloud  -> estimator fromFeatureCloud, estimator fromMatchPoints,
///                                 pose_graph fromKeyframePoints
///   1  sensor_msgs/Image       -> feature_tracker toMono8 -> ImageGuard (the node's, of the
///                                 camera's size, and one accepting any size); pose_graph toMono8
///   2  sensor_msgs/Imu         -> toImuSample -> ImuGuard
///   3  nav_msgs/Odometry       -> pose_graph fromOdometry
///
/// The node callbacks do not catch exceptions from these functions (an exception there ends
/// ros::spin() and the node): every exception out of a conversion or a guard is a finding here;
/// only a malformed message (ros::serialization's StreamOverrunException) is fine.
///
/// roscpp's vector deserializer resizes a vector to the length its prefix claims before it
/// checks that the bytes are there (ros/serialization.h, VectorSerializer::read), so a 4-byte
/// prefix of 0xffffffff allocates gigabytes: that is roscpp's and is kept out of the way by
/// walkMessage(), which rejects a message whose length prefixes claim more than the input holds.

#include <nav_msgs/Odometry.h>
#include <ros/serialization.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Header.h>

#include <boost/make_shared.hpp>
#include <cstdint>
#include <cstring>
#include <exception>
#include <opencv2/core.hpp>
#include <string>

#include "feature_tracker/ros/conversions.h"
#include "pose_graph/ros/conversions.h"
#include "vins/estimator/imu_guard.h"
#include "vins/feature_tracker/image_guard.h"
#include "vins_estimator/ros/conversions.h"

namespace {

namespace ser = ros::serialization;

/// The camera size the image seeds use (test/fuzz/make_message_seeds.py).
constexpr int kSeedWidth = 32;
constexpr int kSeedHeight = 24;
/// At most this many messages per input.
constexpr int kMaxMessages = 64;

/// Walks serialized bytes without allocating; a length prefix that claims more bytes than remain
/// makes the walk fail.
class Walker {
 public:
  Walker(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  size_t consumed() const { return pos_; }

  bool skip(size_t n) {
    if (n > size_ - pos_) return false;
    pos_ += n;
    return true;
  }
  bool u32(uint32_t* v) {
    if (size_ - pos_ < 4) return false;
    std::memcpy(v, data_ + pos_, 4);
    pos_ += 4;
    return true;
  }
  /// A string or a vector of @p element_size -byte elements (length prefix, then the elements).
  bool array(size_t element_size) {
    uint32_t n = 0;
    return u32(&n) && n <= (size_ - pos_) / element_size && skip(n * element_size);
  }
  bool header() { return skip(12) && array(1); }  // seq, stamp (sec, nsec), frame_id

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

template <typename M>
size_t fixedLength() {
  return ser::serializationLength(M());
}

/// The length of the message of type @p type at the front of @p data, 0 when it is malformed.
size_t walkMessage(int type, const uint8_t* data, size_t size) {
  Walker w(data, size);
  bool ok = w.header();
  switch (type) {
    case 0: {  // PointCloud: points (Point32), channels (name, float32[])
      ok = ok && w.array(fixedLength<geometry_msgs::Point32>());
      uint32_t channels = 0;
      ok = ok && w.u32(&channels) && channels <= (size - w.consumed()) / 8;
      for (uint32_t c = 0; ok && c < channels; ++c) ok = w.array(1) && w.array(sizeof(float));
      break;
    }
    case 1:  // Image: height, width, encoding, is_bigendian, step, data
      ok = ok && w.skip(8) && w.array(1) && w.skip(5) && w.array(1);
      break;
    case 2:  // Imu: fixed after the header
      ok = ok && w.skip(fixedLength<sensor_msgs::Imu>() - fixedLength<std_msgs::Header>());
      break;
    case 3:  // Odometry: child_frame_id, then fixed
      ok = ok && w.array(1) && w.skip(fixedLength<geometry_msgs::PoseWithCovariance>()) &&
           w.skip(fixedLength<geometry_msgs::TwistWithCovariance>());
      break;
    default:
      ok = false;
  }
  return ok ? w.consumed() : 0;
}

template <typename M>
M deserialize(const uint8_t* data, size_t size) {
  M msg;
  ser::IStream stream(const_cast<uint8_t*>(data), static_cast<uint32_t>(size));
  ser::deserialize(stream, msg);
  return msg;
}

/// Every function the nodes call on one message, with the guards that live across messages.
class Receiver {
 public:
  Receiver() : image_guard_(cameraSize()), any_size_guard_(vins::tracker::ImageGuardOptions{}) {}

  void pointCloud(const sensor_msgs::PointCloud& msg) {
    std::string error;
    vins::estimator::ros_conversions::fromFeatureCloud(msg, &error);
    vins::estimator::ros_conversions::fromMatchPoints(msg, &error);
    vins::pose_graph::ros_conversions::fromKeyframePoints(msg, &error);
  }

  void image(const sensor_msgs::ImageConstPtr& msg) {
    std::string error, message;
    const cv::Mat mono = vins::tracker::ros_conversions::toMono8(msg, &error);
    if (!mono.empty()) {
      // As the tracker node: the guard only sees what the conversion accepted.
      const int64_t t_ns = vins::tracker::ros_conversions::stampNs(msg->header);
      image_guard_.check(t_ns, mono, &message);
      any_size_guard_.check(t_ns, mono, &message);
    }
    const cv::Mat pg = vins::pose_graph::ros_conversions::toMono8(msg, &error);
    if (!pg.empty()) {
      // The pose graph hands it to BRIEF: every pixel must be readable.
      volatile double sum = cv::sum(pg)[0];
      (void)sum;
    }
  }

  void imu(const sensor_msgs::Imu& msg) {
    std::string message;
    imu_guard_.check(vins::estimator::ros_conversions::toImuSample(msg), &message);
  }

  void odometry(const nav_msgs::Odometry& msg) {
    vins::pose_graph::ros_conversions::fromOdometry(msg);
  }

 private:
  static vins::tracker::ImageGuardOptions cameraSize() {
    vins::tracker::ImageGuardOptions o;
    o.image_width = kSeedWidth;
    o.image_height = kSeedHeight;
    return o;
  }

  vins::tracker::ImageGuard image_guard_;
  vins::tracker::ImageGuard any_size_guard_;
  vins::estimator::ImuGuard imu_guard_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int type = data[0] % 4;
  Receiver receiver;
  size_t pos = 1;
  for (int n = 0; n < kMaxMessages && pos < size; ++n) {
    const size_t length = walkMessage(type, data + pos, size - pos);
    if (length == 0) break;
    const uint8_t* msg = data + pos;
    pos += length;
    try {
      switch (type) {
        case 0:
          receiver.pointCloud(deserialize<sensor_msgs::PointCloud>(msg, length));
          break;
        case 1:
          receiver.image(boost::make_shared<const sensor_msgs::Image>(
              deserialize<sensor_msgs::Image>(msg, length)));
          break;
        case 2:
          receiver.imu(deserialize<sensor_msgs::Imu>(msg, length));
          break;
        default:
          receiver.odometry(deserialize<nav_msgs::Odometry>(msg, length));
          break;
      }
    } catch (const ser::StreamOverrunException&) {
      break;  // malformed: roscpp drops such a message before any callback
    }
  }
  return 0;
}
