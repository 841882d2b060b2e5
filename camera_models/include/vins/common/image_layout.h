#pragma once
/// @file
/// @brief The layout check of an incoming image message, shared by the nodes' image conversions
/// (ROS-free: the message's fields are passed in).

#include <cstdint>
#include <limits>
#include <string>

namespace vins::common {

/// @brief Why an image of @p width x @p height pixels, @p step bytes per row and @p data_size
/// bytes does not hold what its encoding (@p bytes_per_pixel) needs ("" when it does). cv_bridge
/// checks step >= width * bytes per pixel and height * step == data size in 32-bit arithmetic, so
/// a step near a multiple of 2^32 / height passes there and the cv::Mat it makes points far past
/// the data (found by test/fuzz/fuzz_messages; regressions/fuzz_messages/image_step_wraps_32_bits):
/// this check is in 64 bits.
inline std::string imageLayoutProblem(std::uint64_t width, std::uint64_t height, std::uint64_t step,
                                      std::uint64_t data_size, std::uint64_t bytes_per_pixel) {
  const auto int_max = static_cast<std::uint64_t>(std::numeric_limits<int>::max());
  if (width == 0 || height == 0 || width > int_max || height > int_max) {
    return "empty or oversized image (" + std::to_string(width) + "x" + std::to_string(height) +
           ")";
  }
  if (step < width * bytes_per_pixel || height * step != data_size) {
    return "malformed image: " + std::to_string(width) + "x" + std::to_string(height) +
           ", step " + std::to_string(step) + ", " + std::to_string(data_size) +
           " bytes of data";
  }
  return "";
}

}  // namespace vins::common
