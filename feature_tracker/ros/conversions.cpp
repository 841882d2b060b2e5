#include "conversions.h"

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/ChannelFloat32.h>
#include <sensor_msgs/image_encodings.h>

#include <opencv2/imgproc.hpp>

#include "vins/common/image_layout.h"

namespace vins::tracker::ros_conversions {

namespace enc = sensor_msgs::image_encodings;

std::int64_t stampNs(const std_msgs::Header& header) {
  return static_cast<std::int64_t>(header.stamp.sec) * 1'000'000'000LL +
         static_cast<std::int64_t>(header.stamp.nsec);
}

sensor_msgs::PointCloud toFeatureCloud(const FeatureFrame& frame,
                                       const std_msgs::Header& image_header) {
  sensor_msgs::PointCloud cloud;
  cloud.header = image_header;
  cloud.header.frame_id = "world";
  const char* names[5] = {"id_of_point", "u_of_point", "v_of_point", "velocity_x_of_point",
                          "velocity_y_of_point"};
  cloud.channels.resize(5);
  for (int c = 0; c < 5; ++c) cloud.channels[c].name = names[c];
  for (const FeaturePoint& p : frame.points) {
    if (!isPublishable(p)) continue;
    geometry_msgs::Point32 q;
    q.x = static_cast<float>(p.xyz.x());
    q.y = static_cast<float>(p.xyz.y());
    q.z = static_cast<float>(p.xyz.z());
    cloud.points.push_back(q);
    cloud.channels[0].values.push_back(static_cast<float>(p.id));
    cloud.channels[1].values.push_back(static_cast<float>(p.uv_px.x()));
    cloud.channels[2].values.push_back(static_cast<float>(p.uv_px.y()));
    cloud.channels[3].values.push_back(static_cast<float>(p.velocity_per_s.x()));
    cloud.channels[4].values.push_back(static_cast<float>(p.velocity_per_s.y()));
  }
  return cloud;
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

}  // namespace vins::tracker::ros_conversions
