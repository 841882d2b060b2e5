#pragma once
/// @file
/// @brief A sequence for the offline runner: the image stamps and the whole IMU log up front, each
/// image decoded when the runner reaches it (a long sequence's images do not fit in memory). Two
/// kinds: an EuRoC ASL folder (euroc_dataset.h) and, in ROS builds, a ROS bag (bag_dataset.h).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vins/estimator/imu_types.h"

namespace vins::runner {

/// @brief One image of the sequence, read and decoded.
struct ImageRead {
  enum class Status {
    kOk,          ///< `image` holds the 8-bit grey image
    kMissing,     ///< the image's file does not exist
    kUnreadable,  ///< it exists but does not decode (or has an unsupported encoding)
  };
  Status status = Status::kOk;
  cv::Mat image;      ///< CV_8UC1 when kOk, empty otherwise
  std::string error;  ///< when not kOk: the image and why ("image <file> does not exist")
};

/// @brief The input of one run (see the file comment).
class Dataset {
 public:
  virtual ~Dataset() = default;
  Dataset(const Dataset&) = delete;
  Dataset& operator=(const Dataset&) = delete;

  /// In stream order (file order, bag order), like a live stream: a stamp that goes back is the
  /// ImageGuard's to drop. Never empty.
  const std::vector<int64_t>& imageStamps() const { return image_t_ns_; }
  /// In stream order; NaN and inf are kept (the ImuGuard drops and counts them). Never empty.
  const std::vector<estimator::ImuSample>& imu() const { return imu_; }
  /// IMU rows or messages that do not parse, skipped.
  int64_t skippedImuRows() const { return skipped_imu_rows_; }
  /// Image rows or messages whose stamp cannot be read, skipped.
  int64_t skippedImageRows() const { return skipped_image_rows_; }
  /// Lines for the user about what loading skipped (a damaged bag); none for a folder.
  const std::vector<std::string>& notes() const { return notes_; }
  /// @brief Reads and decodes image @p k (k < imageStamps().size()); never throws.
  virtual ImageRead readImage(std::size_t k) = 0;

 protected:
  Dataset() = default;
  std::vector<int64_t> image_t_ns_;
  std::vector<estimator::ImuSample> imu_;
  int64_t skipped_imu_rows_ = 0;
  int64_t skipped_image_rows_ = 0;
  std::vector<std::string> notes_;
};

/// @brief True when @p path names a ROS bag rather than an ASL folder: a regular file, or a path
/// ending in ".bag" that is not a folder.
bool isBagPath(const std::string& path);

/// @brief Opens @p path: a ROS bag (isBagPath(); its @p image_topic and @p imu_topic, as the
/// config names them) or a folder holding mav0/ (or mav0 itself). Throws std::runtime_error with a
/// clear message on a missing or malformed input; a bag in a build without ROS is such an error.
std::unique_ptr<Dataset> openDataset(const std::string& path, const std::string& image_topic,
                                     const std::string& imu_topic);

}  // namespace vins::runner
