#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "vins/feature_tracker/feature_tracker.h"

namespace vins::tracker {

cv::Mat drawTracks(const cv::Mat& mono8, const FeatureFrame& frame, int saturation_count) {
  cv::Mat bgr;
  if (mono8.channels() == 1) {
    cv::cvtColor(mono8, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = mono8.clone();
  }
  const double sat = std::max(1, saturation_count);
  for (const FeaturePoint& p : frame.points) {
    const double len = std::min(1.0, p.track_count / sat);
    cv::circle(bgr, cv::Point(cvRound(p.uv_px.x()), cvRound(p.uv_px.y())), 2,
               cv::Scalar(255.0 * (1.0 - len), 0.0, 255.0 * len), 2);
  }
  return bgr;
}

}  // namespace vins::tracker
