#pragma once
// Shi-Tomasi corner detection: cv::goodFeaturesToTrack's rules (min-eigenvalue score of the 3x3
// sum of Sobel 3x3 gradient products, quality relative to the best usable score, non-maximum
// suppression over 3x3, strongest first with a minimum distance), computed faster and only where
// the mask leaves the image usable.
//
// In the tracker the mask is the detection mask: a disc of min_dist around every kept track.
// The image is cut into tiles; a tile holding no usable pixel is not scored. Each run of usable
// tiles is scored in one fused pass (integer gradients and sums, exact; the eigenvalue in float),
// 1 px around it included, with the pixels outside the image mirrored as OpenCV does. The
// selection then follows OpenCV's: the threshold is quality times the best score over the usable
// pixels, a candidate is a usable pixel in [1, cols-2] x [1, rows-2] whose score is above the
// threshold and not below any of its 8 neighbours, candidates are visited by decreasing score
// (ties: the later pixel in row-major order first), and one is taken when no taken corner lies
// within min_dist in the grid of min_dist cells.
//
// The score is OpenCV's cornerMinEigenVal times (4 * 3 * 255)^2, rounded differently (OpenCV
// rounds every product to float before summing), so near-equal candidates may swap places:
// test_shi_tomasi measures the agreement with cv::goodFeaturesToTrack (and the scores against
// cv::cornerMinEigenVal), and the bench compares the two detectors' time side by side.
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace vins::tracker {

struct ShiTomasiOptions {
  double quality = 0.01;  ///< threshold = quality * best usable score (OpenCV's qualityLevel)
  int tile_px = 32;       ///< side of the tiles that are scored or skipped as a whole
};

/// @brief The score of every pixel of @p rect (inside @p mono8, CV_8UC1): CV_32F of rect's size.
cv::Mat shiTomasiScore(const cv::Mat& mono8, const cv::Rect& rect);

/// @brief The detector; it keeps its score buffer between calls (one per tracker, not shared
/// between threads).
class ShiTomasiDetector {
 public:
  explicit ShiTomasiDetector(const ShiTomasiOptions& options = {}) : options_(options) {}

  /// @brief At most @p max_corners corners of @p mono8 (CV_8UC1) at usable pixels of @p mask
  /// (CV_8UC1 of the image's size, non-zero = usable; empty = all usable), at least
  /// @p min_dist_px apart (< 1: no distance rule), strongest first. max_corners <= 0: no limit.
  std::vector<cv::Point2f> detect(const cv::Mat& mono8, const cv::Mat& mask, int max_corners,
                                  double min_dist_px);

  /// @brief Fraction of the image's pixels scored by the last call (1 without a mask).
  double lastScoredFraction() const { return scored_fraction_; }

 private:
  ShiTomasiOptions options_;
  cv::Mat score_;  ///< CV_32F, image size; valid only where the last call scored
  std::vector<std::int32_t> scratch_;
  std::vector<unsigned char> tile_usable_;
  std::vector<unsigned char> peak_row_;
  double scored_fraction_ = 0.0;
};

}  // namespace vins::tracker
