#include "vins/feature_tracker/lk_flow.h"

#include <algorithm>
#include <opencv2/video/tracking.hpp>

#include "lk_flow_kernel.h"
#include "vins/common/avx2_dispatch.h"

namespace vins::tracker {

bool lkTrackPointPortable(const LkLevelView* levels, const LkKernelParams& p, float prev_x,
                          float prev_y, float* out_x, float* out_y) {
  return trackPointImpl(levels, p, prev_x, prev_y, out_x, out_y);
}

namespace {

using TrackPoint = bool (*)(const LkLevelView*, const LkKernelParams&, float, float, float*,
                            float*);

TrackPoint pickVariant() {
#if defined(VINS_HAVE_LK_AVX2)
  if (common::cpuHasAvx2()) return &lkTrackPointAvx2;
#endif
  return &lkTrackPointPortable;
}

/// Pixels kept around @p m inside its parent buffer on its narrowest side.
int borderOf(const cv::Mat& m) {
  cv::Size whole;
  cv::Point ofs;
  m.locateROI(whole, ofs);
  return std::min({ofs.x, ofs.y, whole.width - ofs.x - m.cols, whole.height - ofs.y - m.rows});
}

}  // namespace

const char* lkFlowVariant() { return pickVariant() == &lkTrackPointPortable ? "portable" : "avx2"; }

void trackPyramidalLk(const std::vector<cv::Mat>& prev_pyramid,
                      const std::vector<cv::Mat>& next_pyramid,
                      const std::vector<cv::Point2f>& prev_px, std::vector<cv::Point2f>* next_px,
                      std::vector<std::uint8_t>* status, const LkFlowOptions& options) {
  next_px->assign(prev_px.size(), cv::Point2f());
  status->assign(prev_px.size(), 0);
  if (prev_px.empty()) return;
  const int win = options.window_px;
  const int max_level = std::min<int>(
      options.max_level, static_cast<int>(std::min(prev_pyramid.size(), next_pyramid.size())) - 1);
  bool fits = win >= 3 && win <= kLkMaxWindow && win % 2 == 1 && max_level >= 0 &&
              options.max_iterations >= 1;
  std::vector<LkLevelView> levels(static_cast<std::size_t>(std::max(max_level, 0)) + 1);
  for (int l = 0; fits && l <= max_level; ++l) {
    const cv::Mat& a = prev_pyramid[static_cast<std::size_t>(l)];
    const cv::Mat& b = next_pyramid[static_cast<std::size_t>(l)];
    fits = a.type() == CV_8UC1 && b.type() == CV_8UC1 && a.size() == b.size() && !a.empty();
    if (!fits) break;
    LkLevelView& v = levels[static_cast<std::size_t>(l)];
    v.prev = a.ptr<std::uint8_t>(0);
    v.next = b.ptr<std::uint8_t>(0);
    v.prev_step = static_cast<std::ptrdiff_t>(a.step[0]);
    v.next_step = static_cast<std::ptrdiff_t>(b.step[0]);
    v.cols = a.cols;
    v.rows = a.rows;
    v.border = std::min(borderOf(a), borderOf(b));
    fits = v.border >= win;  // OpenCV reads up to a window outside the level
  }
  if (!fits) {
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_pyramid, next_pyramid, prev_px, *next_px, *status, err,
                             cv::Size(win, win), options.max_level,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                              options.max_iterations, options.epsilon_px),
                             0, options.min_eigenvalue);
    return;
  }
  LkKernelParams p;
  p.window = win;
  p.max_level = max_level;
  p.max_iterations = options.max_iterations;
  p.epsilon_sq = static_cast<float>(options.epsilon_px * options.epsilon_px);
  p.min_eigenvalue = static_cast<float>(options.min_eigenvalue);
  static const TrackPoint best = pickVariant();
  const TrackPoint track = options.force_portable ? &lkTrackPointPortable : best;
  for (std::size_t i = 0; i < prev_px.size(); ++i) {
    float x = 0.0f, y = 0.0f;
    (*status)[i] = track(levels.data(), p, prev_px[i].x, prev_px[i].y, &x, &y) ? 1 : 0;
    (*next_px)[i] = cv::Point2f(x, y);
  }
}

}  // namespace vins::tracker
