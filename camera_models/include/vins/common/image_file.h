#pragma once
/// @file
/// @brief Reading an image file as 8-bit grey, with OpenCV's image codecs loaded on first use.
///
/// libopencv_imgcodecs pulls in about 120 more shared libraries (GDAL, GDCM, libde265, ...), and
/// loading and relocating them costs a process 0.09-0.10 CPU s at start, whether it reads an
/// image through them or not. vins_run reads its PNG files with its own reader and the tracker
/// reads a file only for a fisheye mask, so the codecs are opened with dlopen when a file first
/// needs them, and programs that never do skip the cost.

#include <opencv2/core.hpp>
#include <string>

namespace vins::common {

/// @brief cv::imread(@p path, cv::IMREAD_GRAYSCALE): empty when the file cannot be read or
/// decoded, or when OpenCV's image codecs cannot be loaded (then *error, when given, says so).
cv::Mat readGrayImage(const std::string& path, std::string* error = nullptr);

}  // namespace vins::common
