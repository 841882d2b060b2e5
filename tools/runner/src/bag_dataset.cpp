#include "vins/runner/bag_dataset.h"

#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace vins::runner {

namespace {

namespace fs = std::filesystem;

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kImuType = "sensor_msgs/Imu";

int64_t stampNs(const ros::Time& stamp) {
  return static_cast<int64_t>(stamp.sec) * 1'000'000'000LL + static_cast<int64_t>(stamp.nsec);
}

/// "/a, /b" or "none".
std::string joined(const std::set<std::string>& topics) {
  if (topics.empty()) return "none";
  std::string out;
  for (const std::string& t : topics) out += (out.empty() ? "" : ", ") + t;
  return out;
}

/// The image as 8-bit grey: mono8 (and 8UC1, as the tracker node takes it) copied, bgr8, rgb8,
/// bgra8 and rgba8 converted with cv::cvtColor. Otherwise an empty Mat and the reason in @p error.
cv::Mat toGrey(const sensor_msgs::Image& msg, std::string* error) {
  struct Encoding {
    const char* name;
    int channels;
    int to_grey;  ///< the cv::cvtColor code, -1 for grey
  };
  static constexpr Encoding kEncodings[] = {{"mono8", 1, -1},
                                            {"8UC1", 1, -1},
                                            {"bgr8", 3, cv::COLOR_BGR2GRAY},
                                            {"rgb8", 3, cv::COLOR_RGB2GRAY},
                                            {"bgra8", 4, cv::COLOR_BGRA2GRAY},
                                            {"rgba8", 4, cv::COLOR_RGBA2GRAY}};
  const std::string& e = msg.encoding;
  const Encoding* encoding = nullptr;
  for (const Encoding& c : kEncodings) {
    if (e == c.name) encoding = &c;
  }
  if (encoding == nullptr) {
    *error = "has the unsupported encoding '" + e +
             "' (mono8, 8UC1, bgr8, rgb8, bgra8 and rgba8 are read)";
    return cv::Mat();
  }
  const int channels = encoding->channels;
  constexpr uint32_t kMaxSide = 1u << 16;
  const uint64_t row_bytes = static_cast<uint64_t>(msg.width) * static_cast<uint64_t>(channels);
  if (msg.width == 0 || msg.height == 0 || msg.width > kMaxSide || msg.height > kMaxSide ||
      msg.step < row_bytes ||
      static_cast<uint64_t>(msg.step) * msg.height > static_cast<uint64_t>(msg.data.size())) {
    *error = "is malformed (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) +
             " " + e + ", step " + std::to_string(msg.step) + ", " +
             std::to_string(msg.data.size()) + " bytes of data)";
    return cv::Mat();
  }
  // cv::Mat wants a non-const pointer; the header is only read from.
  const cv::Mat view(static_cast<int>(msg.height), static_cast<int>(msg.width), CV_8UC(channels),
                     const_cast<uint8_t*>(msg.data.data()), msg.step);
  if (channels == 1) return view.clone();
  cv::Mat grey;
  cv::cvtColor(view, grey, encoding->to_grey);
  return grey;
}

}  // namespace

struct BagDataset::Impl {
  std::string image_topic;
  rosbag::Bag bag;
  /// References into `bag` (its connection table and index), one per stamp of image_t_ns_.
  std::vector<rosbag::MessageInstance> images;
};

BagDataset::BagDataset(const std::string& path, const std::string& image_topic,
                       const std::string& imu_topic)
    : impl_(std::make_unique<Impl>()) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw std::runtime_error("bag " + path + " does not exist");
  {
    // Every bag starts with its format's version line ("#ROSBAG V2.0\n").
    std::ifstream f(path, std::ios::binary);
    char magic[9] = {};
    if (!f.read(magic, sizeof(magic)) || std::string(magic, sizeof(magic)) != "#ROSBAG V") {
      throw std::runtime_error(path + " is not a ROS bag (it does not start with '#ROSBAG V'); "
                               "--dataset takes a .bag or an EuRoC ASL folder holding mav0/");
    }
  }
  impl_->image_topic = image_topic;
  rosbag::Bag& bag = impl_->bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    throw std::runtime_error("bag " + path + " is not indexed (it was not closed after "
                             "recording, or is truncated): run `rosbag reindex " + path + "`");
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("bag " + path + " cannot be opened: it is truncated, damaged or not " +
                             "indexed (" + e.what() + "); try `rosbag reindex " + path + "`");
  }

  // The topics the config asks for must be there, with the right types.
  std::map<std::string, std::string> types;  // topic -> datatype
  std::set<std::string> image_topics, imu_topics;
  {
    rosbag::View all(bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      types[c->topic] = c->datatype;
      if (c->datatype == kImageType) image_topics.insert(c->topic);
      if (c->datatype == kImuType) imu_topics.insert(c->topic);
    }
  }
  const auto require = [&](const char* key, const std::string& topic, const char* type) {
    const std::string has = "; the bag's " + std::string(kImageType) + " topics: " +
                            joined(image_topics) + ", its " + kImuType + " topics: " +
                            joined(imu_topics);
    const auto it = types.find(topic);
    if (it == types.end()) {
      throw std::runtime_error("bag " + path + " has no topic '" + topic + "' (the config's " +
                               key + ")" + has);
    }
    if (it->second != type) {
      throw std::runtime_error("bag " + path + ": topic '" + topic + "' (the config's " + key +
                               ") holds " + it->second + ", not " + type + has);
    }
  };
  require("image_topic", image_topic, kImageType);
  require("imu_topic", imu_topic, kImuType);

  // One pass in bag order: the IMU decoded, each image's stamp read and a reference kept.
  std::string first_imu_error, first_image_error;
  rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{image_topic, imu_topic}));
  for (const rosbag::MessageInstance& msg : view) {
    const bool is_imu = msg.getTopic() == imu_topic;
    try {
      if (is_imu) {
        const sensor_msgs::Imu::ConstPtr imu = msg.instantiate<sensor_msgs::Imu>();
        if (!imu) throw std::runtime_error("its definition (md5sum) is not sensor_msgs/Imu's");
        estimator::ImuSample s;
        s.t_ns = stampNs(imu->header.stamp);
        s.gyr_radps = Eigen::Vector3d(imu->angular_velocity.x, imu->angular_velocity.y,
                                      imu->angular_velocity.z);
        s.acc_mps2 = Eigen::Vector3d(imu->linear_acceleration.x, imu->linear_acceleration.y,
                                     imu->linear_acceleration.z);
        imu_.push_back(s);
      } else {
        const sensor_msgs::Image::ConstPtr image = msg.instantiate<sensor_msgs::Image>();
        if (!image) throw std::runtime_error("its definition (md5sum) is not sensor_msgs/Image's");
        image_t_ns_.push_back(stampNs(image->header.stamp));
        impl_->images.push_back(msg);
      }
    } catch (const std::exception& e) {
      // A damaged chunk or record (rosbag::BagException, a stream overrun): skipped, counted.
      std::string& first = is_imu ? first_imu_error : first_image_error;
      if (first.empty()) first = e.what();
      ++(is_imu ? skipped_imu_rows_ : skipped_image_rows_);
    }
  }
  const auto damaged = [&](const std::string& topic, int64_t skipped, const std::string& first) {
    return "bag " + path + ": " + std::to_string(skipped) + " message(s) on " + topic +
           " cannot be read (the first: " + first + "): the bag is damaged or truncated";
  };
  const auto check = [&](const char* key, const std::string& topic, bool none, int64_t skipped,
                         const std::string& first) {
    if (none && skipped > 0) {
      throw std::runtime_error(damaged(topic, skipped, first) + "; try `rosbag reindex " + path +
                               "`");
    }
    if (none) {
      throw std::runtime_error("bag " + path + ": no message on " + topic + " (the config's " +
                               key + ")");
    }
    if (skipped > 0) notes_.push_back(damaged(topic, skipped, first) + "; skipped");
  };
  check("imu_topic", imu_topic, imu_.empty(), skipped_imu_rows_, first_imu_error);
  check("image_topic", image_topic, image_t_ns_.empty(), skipped_image_rows_, first_image_error);
}

BagDataset::~BagDataset() = default;

ImageRead BagDataset::readImage(std::size_t k) {
  ImageRead r;
  const std::string name = "image " + std::to_string(k) + " on " + impl_->image_topic + " (t_ns " +
                           std::to_string(image_t_ns_.at(k)) + ")";
  std::string error;
  try {
    const sensor_msgs::Image::ConstPtr msg = impl_->images.at(k).instantiate<sensor_msgs::Image>();
    if (msg) {
      r.image = toGrey(*msg, &error);
    } else {
      error = "is not a sensor_msgs/Image";
    }
  } catch (const std::exception& e) {
    error = std::string("cannot be read from the bag (") + e.what() + ")";
  }
  if (r.image.empty()) {
    r.status = ImageRead::Status::kUnreadable;
    r.error = name + " " + error;
  }
  return r;
}

}  // namespace vins::runner
