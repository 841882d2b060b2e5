#pragma once
/// @file
/// @brief Reads a ROS 1 bag (an EuRoC bag, or asl_to_rosbag.py's) for the offline runner with
/// librosbag: the IMU messages up front, the images on demand. Compiled in ROS builds only; this
/// header itself is ROS-free.

#include <cstddef>
#include <memory>
#include <string>

#include "vins/runner/dataset.h"

namespace vins::runner {

/// @brief The bag's `image_topic` (sensor_msgs/Image: mono8 and 8UC1 as they are, bgr8, rgb8,
/// bgra8, rgba8 converted to grey; any other encoding is unreadable) and `imu_topic`
/// (sensor_msgs/Imu: angular_velocity, linear_acceleration), both in bag order, stamped with
/// header.stamp in integer nanoseconds (sec * 1e9 + nsec). Only a reference to each image message
/// is kept; its pixels are read when readImage() asks for them.
class BagDataset final : public Dataset {
 public:
  /// @brief Opens and indexes @p path (one pass over the two topics). Throws std::runtime_error
  /// naming the bag on a missing file, a file that is not a bag, a truncated or unindexed bag
  /// (suggesting `rosbag reindex`), a topic that is absent (listing the bag's image and IMU
  /// topics) or of another type, or one without a readable message. Messages that do not
  /// deserialize are skipped, counted (skippedImuRows(), skippedImageRows()) and noted (notes()).
  BagDataset(const std::string& path, const std::string& image_topic, const std::string& imu_topic);
  ~BagDataset() override;

  ImageRead readImage(std::size_t k) override;

 private:
  struct Impl;  // the open rosbag::Bag and a rosbag::MessageInstance per image
  std::unique_ptr<Impl> impl_;
};

}  // namespace vins::runner
