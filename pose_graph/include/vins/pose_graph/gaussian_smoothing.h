#pragma once
/// @file
/// @brief cv::GaussianBlur(src, dst, Size(k, k), sigma, sigma, BORDER_REFLECT_101) on mono8
/// images, the same bytes in two thirds of the time (BRIEF smooths every keyframe with it;
/// 752x480 in vins_pose_graph_bench: 0.35 instead of 0.53 ms).
///
/// What OpenCV computes for 8-bit images (its bit-exact fixed-point path): a kernel k of
/// integers summing to 256 (8 fraction bits), the rows filtered first, each sum
/// r = sum_j k_j I(x + j) kept exactly (at most 255 * 256), then the columns,
/// out = (sum_i k_i r(y + i) + 2^15) >> 16. Every product and every partial sum here is an
/// integer below 2^24, so float lanes hold them exactly and the order of the additions does not
/// matter: the result is OpenCV's to the bit.
///
/// The kernel is OpenCV's own, read from a blurred impulse (each tap is below 127 for the
/// kernels this accepts, so the rounding of the read loses nothing), and the whole filter is then
/// compared with cv::GaussianBlur on noise and white images; both once per kernel and sigma in a
/// process (about 0.1 ms), at the first construction. A kernel that cannot be read that way or is
/// not symmetric, a failed comparison, or an image smaller than the kernel leaves the work to
/// cv::GaussianBlur.

#include <opencv2/core.hpp>
#include <vector>

namespace vins::pose_graph {

class GaussianSmoother {
 public:
  /// @param kernel_px odd side of the kernel; @param sigma_px its sigma (both as cv::GaussianBlur).
  GaussianSmoother(int kernel_px, double sigma_px);

  /// @brief The smoothed copy of @p mono8 (CV_8UC1, not empty).
  cv::Mat apply(const cv::Mat& mono8) const;

  /// @brief True when apply() runs its own filter (false: it calls cv::GaussianBlur).
  bool ownFilter() const { return !taps_.empty(); }

  /// @brief The kernel's integer taps (sum 256) read from OpenCV; empty when not own.
  const std::vector<float>& taps() const { return taps_; }

 private:
  /// Sets taps_ to OpenCV's kernel when it can be read and the own filter then matches OpenCV's
  /// on the check images; leaves them empty otherwise.
  void readAndCheckTaps();
  cv::Mat applyOwn(const cv::Mat& mono8) const;
  cv::Mat applyOpenCV(const cv::Mat& mono8) const;

  int kernel_px_;
  double sigma_px_;
  std::vector<float> taps_;
};

}  // namespace vins::pose_graph
