#pragma once
/// @file
/// @brief Filled discs set to 0 in an 8-bit mask, pixel for pixel as cv::circle(mask, centre,
/// radius, 0, cv::FILLED, cv::LINE_8, shift) draws them, but as rows of memset.
///
/// With a sub-pixel shift, cv::circle fills a convex polygon through the disc's outline, so the
/// pixels it sets depend on the centre's fraction of a pixel (2^shift x 2^shift cases) and, for
/// a whole-pixel move of the centre, move with it. DiscStamper draws each case once with
/// cv::circle into a scratch image, keeps its rows as runs, and afterwards writes the runs at
/// the centre's whole pixel. A disc that the image's border cuts is drawn by cv::circle itself
/// (its clipped outline is not the uncut one moved). The tracker's mask step draws up to max_cnt
/// discs of min_dist_px per published image: 3.3 us each with cv::circle.

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace vins::tracker {

class DiscStamper {
 public:
  /// @brief Discs of @p radius_px whole pixels, centres in 1/2^@p shift px (0 <= shift <= 8).
  DiscStamper(int radius_px, int shift);

  int radiusPx() const { return radius_px_; }
  int shift() const { return shift_; }

  /// @brief Sets to 0 the pixels of @p mask (CV_8UC1) that cv::circle(mask, centre_fixed,
  /// radius << shift, 0, FILLED, LINE_8, shift) sets; @p centre_fixed in 1/2^shift px.
  void stamp(cv::Mat* mask, const cv::Point& centre_fixed);

 private:
  struct Run {
    std::int16_t dy;  ///< row relative to the centre's whole pixel
    std::int16_t x0;  ///< first column relative to it
    std::int16_t x1;  ///< one past the last column
  };
  const std::vector<Run>& runsFor(int fx, int fy);

  int radius_px_;
  int shift_;
  std::vector<std::vector<Run>> runs_;  ///< per fraction fy * 2^shift + fx, built when first used
  std::vector<unsigned char> built_;
};

}  // namespace vins::tracker
