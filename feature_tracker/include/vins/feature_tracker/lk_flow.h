#pragma once
/// @file
/// @brief Pyramidal Lucas-Kanade optical flow (Bouguet's formulation, the one of
/// cv::calcOpticalFlowPyrLK), for the tracker's pyramids.
///
/// For each point, from the coarsest level to the full-resolution one: the window of the previous
/// image around the point is sampled bilinearly, with its Scharr gradients, once; the window of
/// the next image is then moved by Gauss-Newton steps d = G^-1 sum (I - J) grad I, with
/// G = sum grad I grad I^T, until |d| <= epsilon or max_iterations. The level's result, doubled,
/// starts the next finer level; the coarsest starts at the point itself.
///
/// It keeps OpenCV's rules, so that it can stand in for it: the same pyramids (OpenCV's
/// buildOpticalFlowPyramid, with a border of at least the window on each side), the same window
/// bounds (a window whose integer top-left corner is more than one window outside the level, or
/// past its last row or column, is lost at level 0 and skipped at the others), Scharr gradients
/// inside the level and zero outside it, the same minimum-eigenvalue test (OpenCV's
/// minEigThreshold: the smaller eigenvalue of G in Scharr units over 2^20 and the window area),
/// the same stop on an oscillation (a step that undoes the previous one: half of it is taken back).
/// What differs: the bilinear weights and samples are float here, where OpenCV rounds the weights
/// to 14 bits and the samples to 1/32 grey level, so the two agree to about 0.01 px, not to the
/// bit. Where the window or the pyramids do not fit these rules, trackPyramidalLk() calls OpenCV.
///
/// The sums run eight lanes at a time in float (GCC vector extensions); the per-point routine is
/// also compiled for AVX2 and chosen at run time. Both variants do the same float operations in
/// the same order (no FMA), so they give the same result bit for bit.

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace vins::tracker {

/// @brief Settings of trackPyramidalLk() (defaults: VINS-Mono's call of cv::calcOpticalFlowPyrLK
/// with OpenCV's default termination).
struct LkFlowOptions {
  int window_px = 21;           ///< odd window side, 3..31 [px]
  int max_level = 3;            ///< levels above the full-resolution image
  int max_iterations = 30;      ///< per level
  double epsilon_px = 0.01;     ///< stop when a step is at most this long [px]
  double min_eigenvalue = 1e-4; ///< OpenCV's minEigThreshold
  /// The portable variant even where the AVX2 one runs (for tests and the benchmark).
  bool force_portable = false;
};

/// @brief Tracks @p prev_px from @p prev_pyramid into @p next_pyramid (both from
/// cv::buildOpticalFlowPyramid with the same window and no derivatives). Fills @p next_px and
/// @p status (1: found) with one entry per point.
void trackPyramidalLk(const std::vector<cv::Mat>& prev_pyramid,
                      const std::vector<cv::Mat>& next_pyramid,
                      const std::vector<cv::Point2f>& prev_px, std::vector<cv::Point2f>* next_px,
                      std::vector<std::uint8_t>* status, const LkFlowOptions& options = {});

/// @brief Which variant of the per-point routine this CPU runs ("avx2" or "portable").
const char* lkFlowVariant();

}  // namespace vins::tracker
