#include "vins/feature_tracker/disc_stamp.h"

#include <cstring>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace vins::tracker {

DiscStamper::DiscStamper(int radius_px, int shift) : radius_px_(radius_px), shift_(shift) {
  if (radius_px < 0 || radius_px > 10000 || shift < 0 || shift > 8) {
    throw std::invalid_argument("DiscStamper: radius must be in [0, 10000] px, shift in [0, 8]");
  }
  const std::size_t cases = std::size_t{1} << (2 * shift);
  runs_.resize(cases);
  built_.assign(cases, 0);
}

const std::vector<DiscStamper::Run>& DiscStamper::runsFor(int fx, int fy) {
  const std::size_t k = (static_cast<std::size_t>(fy) << shift_) + static_cast<std::size_t>(fx);
  if (built_[k] != 0) return runs_[k];
  // The disc drawn by cv::circle with its centre at (margin + fx / 2^shift, margin + ...), a
  // margin wide enough that nothing is cut.
  const int margin = radius_px_ + 2;
  const int side = 2 * margin + 1;
  cv::Mat scratch(side, side, CV_8UC1, cv::Scalar(255));
  cv::circle(scratch, cv::Point((margin << shift_) + fx, (margin << shift_) + fy),
             radius_px_ << shift_, cv::Scalar(0), cv::FILLED, cv::LINE_8, shift_);
  std::vector<Run>& runs = runs_[k];
  for (int y = 0; y < side; ++y) {
    const unsigned char* row = scratch.ptr<unsigned char>(y);
    int x = 0;
    while (x < side) {
      if (row[x] != 0) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < side && row[x] == 0) ++x;
      runs.push_back({static_cast<std::int16_t>(y - margin),
                      static_cast<std::int16_t>(start - margin),
                      static_cast<std::int16_t>(x - margin)});
    }
  }
  built_[k] = 1;
  return runs;
}

void DiscStamper::stamp(cv::Mat* mask, const cv::Point& centre_fixed) {
  if (mask == nullptr || mask->type() != CV_8UC1) {
    throw std::invalid_argument("DiscStamper::stamp: the mask must be CV_8UC1");
  }
  const int unit = 1 << shift_;
  // Whole pixel and fraction, rounding down also for negative coordinates.
  const int cx = centre_fixed.x >> shift_;
  const int cy = centre_fixed.y >> shift_;
  const int fx = centre_fixed.x & (unit - 1);
  const int fy = centre_fixed.y & (unit - 1);
  // A disc the image's border cuts: cv::circle also draws the polygon's outline, clipped to the
  // image, and a clipped edge is rasterized from its clipped end, a pixel off the uncut shape
  // here and there (1-2 pixels for 8 % of the discs within 40 px of a border). Those are left to
  // cv::circle; in the tracker they are the discs within min_dist + 2 px of the border.
  const int reach = radius_px_ + 2;
  if (cx - reach < 0 || cy - reach < 0 || cx + reach >= mask->cols || cy + reach >= mask->rows) {
    cv::circle(*mask, centre_fixed, radius_px_ << shift_, cv::Scalar(0), cv::FILLED, cv::LINE_8,
               shift_);
    return;
  }
  for (const Run& r : runsFor(fx, fy)) {
    std::memset(mask->ptr<unsigned char>(cy + r.dy) + cx + r.x0, 0,
                static_cast<std::size_t>(r.x1 - r.x0));
  }
}

}  // namespace vins::tracker
