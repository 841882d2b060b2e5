#pragma once
/// @file
/// @brief Private helpers shared by the camera model sources (validation, YAML writing, printing).

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <opencv2/core.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace vins::camera_models::internal {

/// @brief (name, value) of one parameter.
using NamedValue = std::pair<const char*, double>;

/// @brief Throws std::invalid_argument unless the image size is >= 1 and every value is finite.
inline void requireValid(const std::string& model, int image_width, int image_height,
                         std::initializer_list<NamedValue> values) {
  if (image_width < 1 || image_height < 1) {
    throw std::invalid_argument(model + ": image size must be >= 1x1, got " +
                                std::to_string(image_width) + "x" + std::to_string(image_height));
  }
  for (const NamedValue& v : values) {
    if (!std::isfinite(v.second)) {
      throw std::invalid_argument(model + ": parameter " + v.first + " is not finite");
    }
  }
}

/// @brief Throws std::invalid_argument unless @p value > 0.
inline void requirePositive(const std::string& model, const NamedValue& value) {
  if (!(value.second > 0.0)) {
    std::ostringstream os;
    os << model << ": parameter " << value.first << " must be > 0, got " << value.second;
    throw std::invalid_argument(os.str());
  }
}

/// @brief Opens @p path for writing YAML and writes the header keys; throws std::runtime_error
/// when the file cannot be created.
inline cv::FileStorage openYamlForWrite(const std::string& path, const std::string& model_type,
                                        const std::string& camera_name, int image_width,
                                        int image_height) {
  // Probe first: cv::FileStorage would also log its own error line for an unwritable path.
  if (!std::ofstream(path)) throw std::runtime_error(path + ": cannot write the camera calibration");
  cv::FileStorage fs;
  bool opened = false;
  try {
    opened = fs.open(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write the camera calibration: " + e.msg);
  }
  if (!opened) throw std::runtime_error(path + ": cannot write the camera calibration");
  fs << "model_type" << model_type;
  fs << "camera_name" << camera_name;
  fs << "image_width" << image_width;
  fs << "image_height" << image_height;
  return fs;
}

/// @brief Writes the map @p block {name: value, ...}.
inline void writeBlock(cv::FileStorage& fs, const char* block,
                       std::initializer_list<NamedValue> values) {
  fs << block << "{";
  for (const NamedValue& v : values) fs << v.first << v.second;
  fs << "}";
}

/// @brief The shortest of %.15g, %.16g, %.17g that reads back as @p value.
inline std::string shortestRoundTrip(double value) {
  char buf[64];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

/// @brief "model_type: ...\ncamera_name: ...\n..." then one "name: value" line per parameter,
/// printed with the fewest digits that read back exactly.
inline std::string describe(const std::string& model_type, const std::string& camera_name,
                            int image_width, int image_height,
                            std::initializer_list<NamedValue> values) {
  std::ostringstream os;
  os << "model_type: " << model_type << "\ncamera_name: " << camera_name
     << "\nimage_width: " << image_width << "\nimage_height: " << image_height;
  for (const NamedValue& v : values) os << "\n" << v.first << ": " << shortestRoundTrip(v.second);
  os << "\n";
  return os.str();
}

}  // namespace vins::camera_models::internal
