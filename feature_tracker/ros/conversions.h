#pragma once
/// @file
/// @brief ROS message conversions of the feature tracker node (the only code that knows ROS).

#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Header.h>

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "vins/feature_tracker/feature_frame.h"

namespace vins::tracker::ros_conversions {

/// @brief The stamp of @p header in integer nanoseconds.
std::int64_t stampNs(const std_msgs::Header& header);

/// @brief VINS-Mono's `feature` message: the points with track count >= 2 (isPublishable()), in
/// the frame's order (increasing id); points = undistorted normalized (x, y, 1); channels, in
/// this order: `id_of_point`, `u_of_point`, `v_of_point`, `velocity_x_of_point`,
/// `velocity_y_of_point` (float32, as the original: ids are exact up to 2^24). Header: the
/// image's stamp, frame_id "world" (as the original).
sensor_msgs::PointCloud toFeatureCloud(const FeatureFrame& frame,
                                       const std_msgs::Header& image_header);

/// @brief The image as mono8: mono8 and 8UC1 are shared without copy, bgr8/rgb8 (and bgra8/rgba8)
/// converted. Any other encoding, or a layout that does not match the data (step, size), gives an
/// empty Mat and a reason in @p error.
cv::Mat toMono8(const sensor_msgs::ImageConstPtr& msg, std::string* error);

}  // namespace vins::tracker::ros_conversions
