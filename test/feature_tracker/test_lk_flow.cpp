// The pyramidal Lucas-Kanade of lk_flow.h against cv::calcOpticalFlowPyrLK (which it replaces in
// the tracker) and against exact shifts, its two variants against each other, and the cases it
// leaves to OpenCV.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <utility>
#include <vector>

#include "tracker_test_helpers.h"
#include "vins/feature_tracker/lk_flow.h"
#include "vins/feature_tracker/tracker_steps.h"

namespace vt = vins::tracker;
using vins_tracker_test::kCols;
using vins_tracker_test::kRows;

namespace {

std::vector<cv::Mat> pyramid(const cv::Mat& img, int win = 21, int levels = 3) {
  std::vector<cv::Mat> p;
  cv::buildOpticalFlowPyramid(img, p, cv::Size(win, win), levels, false);
  return p;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

/// A pair of blob images moved by (du, dv), with noise on the second, and the corners of the
/// first plus points at and beyond its edges.
struct Pair {
  cv::Mat a, b;
  std::vector<cv::Point2f> pts;
};
Pair makePair(double du, double dv, double noise_sigma = 3.0) {
  const auto blobs = vins_tracker_test::randomBlobs();
  Pair p;
  p.a = vins_tracker_test::blobImage(blobs);
  p.b = vins_tracker_test::blobImage(blobs, du, dv);
  if (noise_sigma > 0.0) {
    cv::Mat noise(p.a.size(), CV_8UC1);
    cv::randn(noise, 0, noise_sigma);
    p.b += noise;
  }
  p.pts = vt::detectCorners(p.a, cv::Mat(), 150, 30, {});
  for (const cv::Point2f& e :
       {cv::Point2f(0.5f, 0.5f), cv::Point2f(1.0f, 200.0f), cv::Point2f(kCols - 1.5f, kRows - 1.2f),
        cv::Point2f(300.25f, kRows - 2.0f), cv::Point2f(-8.0f, 100.0f),
        cv::Point2f(kCols + 4.0f, 30.0f), cv::Point2f(-300.0f, -300.0f)}) {
    p.pts.push_back(e);
  }
  return p;
}

}  // namespace

TEST(LkFlow, AgreesWithOpenCv) {
  for (const auto& [du, dv] :
       {std::pair<double, double>{2.6, -1.7}, {-21.3, 12.4}, {0.0, 0.0}, {7.25, 5.5}}) {
    const Pair p = makePair(du, dv);
    std::vector<cv::Point2f> ours, ref;
    std::vector<std::uint8_t> status, ref_status;
    std::vector<float> err;
    vt::trackPyramidalLk(pyramid(p.a), pyramid(p.b), p.pts, &ours, &status);
    cv::calcOpticalFlowPyrLK(p.a, p.b, p.pts, ref, ref_status, err, cv::Size(21, 21), 3);
    ASSERT_EQ(ours.size(), p.pts.size());
    int status_differs = 0;
    std::vector<double> diff;
    for (std::size_t i = 0; i < p.pts.size(); ++i) {
      status_differs += status[i] != ref_status[i];
      if (status[i] && ref_status[i]) diff.push_back(std::hypot(ours[i].x - ref[i].x, ours[i].y - ref[i].y));
    }
    std::printf("shift (%.2f, %.2f): %zu points, status differs on %d, |ours - OpenCV| median "
                "%.4f, 95 %% %.4f, max %.4f px\n",
                du, dv, p.pts.size(), status_differs, quantile(diff, 0.5), quantile(diff, 0.95),
                quantile(diff, 1.0));
    EXPECT_EQ(status_differs, 0);
    EXPECT_LT(quantile(diff, 0.5), 0.005);
    EXPECT_LT(quantile(diff, 0.95), 0.02);
    // The point far outside is lost by both.
    EXPECT_EQ(status.back(), 0);
  }
}

TEST(LkFlow, RecoversExactShiftsAsWellAsOpenCv) {
  for (const auto& [du, dv] : {std::pair<double, double>{2.6, -1.7}, {-21.3, 12.4}}) {
    const Pair p = makePair(du, dv, 0.0);
    std::vector<cv::Point2f> ours, ref;
    std::vector<std::uint8_t> status, ref_status;
    std::vector<float> err;
    vt::trackPyramidalLk(pyramid(p.a), pyramid(p.b), p.pts, &ours, &status);
    cv::calcOpticalFlowPyrLK(p.a, p.b, p.pts, ref, ref_status, err, cv::Size(21, 21), 3);
    std::vector<double> e_ours, e_ref;
    for (std::size_t i = 0; i < p.pts.size(); ++i) {
      const cv::Point2f truth(p.pts[i].x + static_cast<float>(du),
                              p.pts[i].y + static_cast<float>(dv));
      if (!vt::inBorder(truth, kCols, kRows, 15) || !vt::inBorder(p.pts[i], kCols, kRows, 15)) {
        continue;
      }
      if (status[i]) e_ours.push_back(std::hypot(ours[i].x - truth.x, ours[i].y - truth.y));
      if (ref_status[i]) e_ref.push_back(std::hypot(ref[i].x - truth.x, ref[i].y - truth.y));
    }
    std::printf("shift (%.2f, %.2f): error to the truth, ours median %.4f 95 %% %.4f, OpenCV "
                "median %.4f 95 %% %.4f px (%zu / %zu points)\n",
                du, dv, quantile(e_ours, 0.5), quantile(e_ours, 0.95), quantile(e_ref, 0.5),
                quantile(e_ref, 0.95), e_ours.size(), e_ref.size());
    EXPECT_EQ(e_ours.size(), e_ref.size());
    EXPECT_LE(quantile(e_ours, 0.5), quantile(e_ref, 0.5) * 1.1 + 1e-3);
    EXPECT_LE(quantile(e_ours, 0.95), quantile(e_ref, 0.95) * 1.1 + 1e-3);
  }
}

TEST(LkFlow, VariantsGiveTheSameBits) {
  std::printf("variant on this CPU: %s\n", vt::lkFlowVariant());
#if !defined(__x86_64__)
  // The AVX2 variant is built for x86-64 only: elsewhere (arm64) the portable one is chosen, and
  // the other tests here check it against OpenCV.
  EXPECT_STREQ(vt::lkFlowVariant(), "portable");
#endif
  for (const auto& [du, dv] : {std::pair<double, double>{2.6, -1.7}, {-21.3, 12.4}}) {
    const Pair p = makePair(du, dv);
    const auto pa = pyramid(p.a), pb = pyramid(p.b);
    std::vector<cv::Point2f> best, portable;
    std::vector<std::uint8_t> s_best, s_portable;
    vt::LkFlowOptions o;
    vt::trackPyramidalLk(pa, pb, p.pts, &best, &s_best, o);
    o.force_portable = true;
    vt::trackPyramidalLk(pa, pb, p.pts, &portable, &s_portable, o);
    ASSERT_EQ(s_best, s_portable);
    for (std::size_t i = 0; i < p.pts.size(); ++i) {
      EXPECT_EQ(best[i].x, portable[i].x) << i;
      EXPECT_EQ(best[i].y, portable[i].y) << i;
    }
  }
}

TEST(LkFlow, LosesWhatOpenCvLoses) {
  // A uniform image: no gradient, G singular at every level (the minimum-eigenvalue test).
  const cv::Mat flat(kRows, kCols, CV_8UC1, cv::Scalar(90));
  const std::vector<cv::Point2f> pts = {{100.0f, 100.0f}, {400.5f, 300.25f}};
  std::vector<cv::Point2f> out, ref;
  std::vector<std::uint8_t> status, ref_status;
  std::vector<float> err;
  vt::trackPyramidalLk(pyramid(flat), pyramid(flat), pts, &out, &status);
  cv::calcOpticalFlowPyrLK(flat, flat, pts, ref, ref_status, err, cv::Size(21, 21), 3);
  EXPECT_EQ(status, ref_status);
  EXPECT_EQ(status, std::vector<std::uint8_t>(2, 0));
  // No points: nothing out.
  vt::trackPyramidalLk(pyramid(flat), pyramid(flat), {}, &out, &status);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(status.empty());
}

TEST(LkFlow, LeavesOtherWindowsAndBordersToOpenCv) {
  const Pair p = makePair(2.6, -1.7);
  std::vector<cv::Point2f> ours, ref;
  std::vector<std::uint8_t> status, ref_status;
  std::vector<float> err;
  // An even window and one wider than 31 px: OpenCV's own result, bit for bit.
  for (const int win : {20, 33}) {
    vt::LkFlowOptions o;
    o.window_px = win;
    vt::trackPyramidalLk(pyramid(p.a, win), pyramid(p.b, win), p.pts, &ours, &status, o);
    cv::calcOpticalFlowPyrLK(p.a, p.b, p.pts, ref, ref_status, err, cv::Size(win, win), 3);
    ASSERT_EQ(status, ref_status) << win;
    for (std::size_t i = 0; i < p.pts.size(); ++i) {
      if (!status[i]) continue;
      EXPECT_EQ(ours[i].x, ref[i].x) << win << " " << i;
      EXPECT_EQ(ours[i].y, ref[i].y) << win << " " << i;
    }
  }
  // Pyramids built for a smaller window have too narrow a border for a 21 px window: OpenCV
  // refuses them, and so do we, through it.
  EXPECT_THROW(vt::trackPyramidalLk(pyramid(p.a, 9), pyramid(p.b, 9), p.pts, &ours, &status),
               cv::Exception);
  EXPECT_THROW(cv::calcOpticalFlowPyrLK(pyramid(p.a, 9), pyramid(p.b, 9), p.pts, ref, ref_status,
                                        err, cv::Size(21, 21), 3),
               cv::Exception);
}
