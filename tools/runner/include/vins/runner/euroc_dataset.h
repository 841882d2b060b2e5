#pragma once
/// @file
/// @brief Reads an EuRoC ASL sequence folder (mav0/cam0, mav0/imu0) for the offline runner.

#include <cstdint>
#include <string>
#include <vector>

#include "vins/estimator/imu_types.h"

namespace vins::runner {

/// @brief One camera image of the sequence (the file is read on demand).
struct ImageEntry {
  int64_t t_ns = 0;
  std::string path;
};

/// @brief The cam0 image list and the whole imu0 log of an ASL folder.
struct EurocDataset {
  /// In file order, like a live stream: a stamp that goes back is the ImageGuard's to drop.
  std::vector<ImageEntry> images;
  /// In file order; NaN and inf values are kept (the ImuGuard drops and counts them).
  std::vector<estimator::ImuSample> imu;
  int64_t skipped_imu_rows = 0;              ///< malformed rows (not 7 numbers), skipped
  int64_t skipped_image_rows = 0;            ///< malformed rows, skipped

  /// @brief Reads @p folder (the folder holding mav0/, or mav0 itself). Throws
  /// std::runtime_error naming the file when a file is missing or has no usable row.
  static EurocDataset load(const std::string& folder);
};

}  // namespace vins::runner
