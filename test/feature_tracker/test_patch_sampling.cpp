// track_refinement's sampling loop (patch_sampling.h) against a plain double-precision loop, on
// random warps that put the 2x2 neighbourhoods in one row pair and across row pairs, stretched
// along the rows, at the image's four borders and on an image with a row step larger than its
// width.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "vins/feature_tracker/patch_refiner.h"
#include "vins/feature_tracker/patch_sampling.h"

namespace vt = vins::tracker;

namespace {

struct Warp {
  double a[4];
  double t[2];
};

/// The sums written the obvious way, in double, pixel by pixel.
vt::PatchSampleSums reference(const cv::Mat& im, const vt::PatchTemplate& tpl, const Warp& w) {
  vt::PatchSampleSums s;
  const int half = tpl.half_px;
  const std::size_t plane = static_cast<std::size_t>(2 * half + 1) * tpl.row_stride;
  for (int dy = -half; dy <= half; ++dy) {
    for (int dx = -half; dx <= half; ++dx) {
      const double x = w.a[0] * dx + w.a[1] * dy + w.t[0];
      const double y = w.a[2] * dx + w.a[3] * dy + w.t[1];
      const int x0 = static_cast<int>(std::floor(x));
      const int y0 = static_cast<int>(std::floor(y));
      const double ax = x - x0;
      const double ay = y - y0;
      const double g = (1 - ay) * ((1 - ax) * im.at<std::uint8_t>(y0, x0) +
                                   ax * im.at<std::uint8_t>(y0, x0 + 1)) +
                       ay * ((1 - ax) * im.at<std::uint8_t>(y0 + 1, x0) +
                             ax * im.at<std::uint8_t>(y0 + 1, x0 + 1));
      const std::size_t k = static_cast<std::size_t>(dy + half) * tpl.row_stride + dx + half;
      s.sum_i += g;
      s.sum_ii += g * g;
      s.sum_it += g * tpl.grey[k];
      for (int j = 0; j < 6; ++j) s.sd_i[j] += g * tpl.steepest[j * plane + k];
    }
  }
  return s;
}

vt::PatchSampleInput inputFor(const cv::Mat& im, const vt::PatchTemplate& tpl, const Warp& w) {
  vt::AffineWarp warp;
  warp.A << w.a[0], w.a[1], w.a[2], w.a[3];
  warp.t_px = Eigen::Vector2d(w.t[0], w.t[1]);
  return vt::patchSampleInput(im, tpl, warp);
}

/// Compares the loop with the reference for @p warps on @p im.
void check(const cv::Mat& im, const vt::PatchTemplate& tpl, const std::vector<Warp>& warps) {
  for (const Warp& w : warps) {
    const vt::PatchSampleSums ref = reference(im, tpl, w);
    const vt::PatchSampleInput in = inputFor(im, tpl, w);
    vt::PatchSampleSums sums;
    vt::samplePatch(in, &sums);
    // Float positions (6e-5 px at 750 px) and float products: relative to the sum of |terms|.
    const double n = static_cast<double>(tpl.pixels);
    EXPECT_NEAR(sums.sum_i, ref.sum_i, 1e-5 * 255.0 * n);
    EXPECT_NEAR(sums.sum_ii, ref.sum_ii, 1e-5 * 255.0 * 255.0 * n);
    EXPECT_NEAR(sums.sum_it, ref.sum_it, 1e-5 * 255.0 * 255.0 * n);
    for (int j = 0; j < 6; ++j) {
      double magnitude = 0.0;
      const std::size_t plane = static_cast<std::size_t>(2 * tpl.half_px + 1) * tpl.row_stride;
      for (std::size_t k = 0; k < plane; ++k) magnitude += std::abs(tpl.steepest[j * plane + k]);
      EXPECT_NEAR(sums.sd_i[j], ref.sd_i[j], 1e-5 * 255.0 * magnitude) << "parameter " << j;
    }
  }
}

cv::Mat noiseImage(int rows, int cols, std::uint32_t seed) {
  cv::Mat im(rows, cols, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(im, cv::RNG::UNIFORM, 0, 256);
  return im;
}

}  // namespace

TEST(PatchSampling, MatchesADoubleLoop) {
  const cv::Mat im = noiseImage(480, 752, 3);
  const std::optional<vt::PatchTemplate> tpl = vt::makePatchTemplate(im, cv::Point2f(300, 200), 10);
  ASSERT_TRUE(tpl.has_value());
  EXPECT_EQ(tpl->row_stride % vt::kPatchLanes, 0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> near_identity(-0.04, 0.04);
  std::uniform_real_distribution<double> strong(-0.6, 0.6);
  std::uniform_real_distribution<double> where(40.0, 700.0);
  std::vector<Warp> warps;
  warps.push_back({{1, 0, 0, 1}, {300.0, 200.0}});  // integer position: weights 0
  warps.push_back({{1, 0, 0, 1}, {300.25, 200.75}});
  for (int i = 0; i < 200; ++i) {
    const bool mild = i % 2 == 0;
    auto d = [&] { return mild ? near_identity(rng) : strong(rng); };
    warps.push_back({{1 + d(), d(), d(), 1 + d()}, {where(rng), std::min(where(rng), 430.0)}});
  }
  // Stretched along the rows: a block of 8 neighbourhoods spans 13 to 18 bytes of one row.
  for (double sx = 1.8; sx <= 2.45; sx += 0.05) {
    warps.push_back({{sx, 0, 0, 1}, {where(rng) * 0.8 + 20.0, std::min(where(rng), 430.0)}});
  }
  check(im, *tpl, warps);
}

TEST(PatchSampling, AtTheImageBordersAndWithAWideRowStep) {
  // The patch's corner neighbourhoods touch every border (the loads must stay inside the image),
  // on a continuous image and on a view into a wider one.
  const cv::Mat parent = noiseImage(120, 200, 5);
  const cv::Mat continuous = parent(cv::Rect(0, 0, 160, 120)).clone();
  const cv::Mat view = parent(cv::Rect(20, 0, 160, 120));
  ASSERT_GT(view.step[0], static_cast<std::size_t>(view.cols));
  for (const cv::Mat* im : {&continuous, &view}) {
    const std::optional<vt::PatchTemplate> tpl =
        vt::makePatchTemplate(*im, cv::Point2f(80, 60), 10);
    ASSERT_TRUE(tpl.has_value());
    const double lo = 10.0;                          // the patch's left/top edge at 0
    const double hi_x = im->cols - 1 - 10.0 - 1e-3;  // its right edge just inside cols - 1
    const double hi_y = im->rows - 1 - 10.0 - 1e-3;
    const std::vector<Warp> warps = {
        {{1, 0, 0, 1}, {lo, lo}},         {{1, 0, 0, 1}, {hi_x, lo}},
        {{1, 0, 0, 1}, {lo, hi_y}},       {{1, 0, 0, 1}, {hi_x, hi_y}},
        {{1, 0, 0, 1}, {lo + 0.5, 30.3}}, {{1, 0, 0, 1}, {hi_x - 0.2, 70.6}}};
    check(*im, *tpl, warps);
  }
}

TEST(PatchSampling, TemplatesOutsideTheLoopsRangeAreRefused) {
  const cv::Mat im = noiseImage(400, 400, 9);
  EXPECT_TRUE(vt::makePatchTemplate(im, cv::Point2f(200, 200), vt::kMaxPatchHalf).has_value());
  EXPECT_FALSE(vt::makePatchTemplate(im, cv::Point2f(200, 200), vt::kMaxPatchHalf + 1).has_value());
}
