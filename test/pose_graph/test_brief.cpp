// BRIEF: the fixed test pattern, descriptor stability under integer shifts, distinctiveness, the
// border rule and FAST selection.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <set>
#include <vector>

#include "pose_graph_test_helpers.h"
#include "vins/pose_graph/brief.h"
#include "vins/pose_graph/keyframe_features.h"

namespace vins::pose_graph {
namespace {

/// Golden checksum of the pattern: changing the generator, its seed or its Box-Muller changes
/// every descriptor and invalidates the shipped vocabulary.
constexpr uint64_t kGoldenPatternChecksum = 0xac414f50a65b705full;

const cv::Mat& renderedImage() {
  static const cv::Mat img = [] {
    auto scene = std::make_shared<render::Scene>(render::SceneParams{});
    render::RendererOptions ro;
    ro.supersampling = 1;
    const render::Renderer r(scene, vins_render_test::eurocCam0(), ro);
    return r.render(vins_render_test::lookPose(Eigen::Vector3d(0.0, 0.0, 1.5), 0.4, 0.1));
  }();
  return img;
}

TEST(BriefPattern, ChecksumIsGolden) {
  EXPECT_EQ(briefPatternChecksum(), kGoldenPatternChecksum)
      << std::hex << "actual 0x" << briefPatternChecksum();
}

TEST(BriefPattern, GaussianInsideThePatchWithoutDegenerateTests) {
  double sum = 0.0, sum2 = 0.0;
  std::set<std::array<int, 4>> distinct;
  for (const BriefTest& t : briefPattern()) {
    for (int v : {t.ax, t.ay, t.bx, t.by}) {
      EXPECT_LE(std::abs(v), kBriefMaxOffsetPx);
      sum += v;
      sum2 += v * v;
    }
    EXPECT_FALSE(t.ax == t.bx && t.ay == t.by);
    distinct.insert({t.ax, t.ay, t.bx, t.by});
  }
  const double n = 4.0 * kBriefBits;
  const double mean = sum / n;
  const double sigma = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 1.0);
  // sigma of N(0, 48^2/25) = 9.6, a little less after re-drawing beyond +-23.
  EXPECT_GT(sigma, 8.5);
  EXPECT_LT(sigma, 10.0);
  EXPECT_GE(distinct.size(), 250u);
}

TEST(Brief, HammingDistanceCountsBits) {
  const BriefDescriptor a{0, 0, 0, 0};
  const BriefDescriptor b{0xFFull, 1ull << 63, 0, ~0ull};
  EXPECT_EQ(hammingDistance(a, a), 0);
  EXPECT_EQ(hammingDistance(a, b), 8 + 1 + 64);
  EXPECT_EQ(hammingDistance(b, a), hammingDistance(a, b));
}

TEST(Brief, IntegerShiftKeepsDescriptors) {
  const cv::Mat& img = renderedImage();
  const int dx = 7, dy = 4;
  // shifted(y, x) = img(y + dy, x + dx): the point p of img is at p - (dx, dy) in shifted.
  const cv::Mat shifted = img(cv::Rect(dx, dy, img.cols - dx, img.rows - dy)).clone();
  cv::Mat noisy = shifted.clone();
  cv::RNG rng(3);
  cv::Mat noise(noisy.size(), CV_16SC1);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  noisy.convertTo(noisy, CV_16SC1);
  noisy = noisy + noise;
  noisy.convertTo(noisy, CV_8UC1);

  const BriefExtractor ex;
  const cv::Mat s1 = ex.smooth(img), s2 = ex.smooth(shifted), s3 = ex.smooth(noisy);
  const std::vector<cv::Point2f> corners = detectFastCorners(img);
  ASSERT_GT(corners.size(), 200u);
  int compared = 0, max_exact = 0;
  double sum_noisy = 0.0;
  for (const cv::Point2f& p : corners) {
    // stay clear of the border, where the reflected smoothing border differs
    if (p.x < 40 || p.y < 40 || p.x > img.cols - 40 || p.y > img.rows - 40) continue;
    BriefDescriptor d1, d2, d3;
    const cv::Point2f q(p.x - dx, p.y - dy);
    ASSERT_TRUE(ex.describe(s1, p, &d1));
    ASSERT_TRUE(ex.describe(s2, q, &d2));
    ASSERT_TRUE(ex.describe(s3, q, &d3));
    max_exact = std::max(max_exact, hammingDistance(d1, d2));
    sum_noisy += hammingDistance(d1, d3);
    ++compared;
  }
  ASSERT_GT(compared, 100);
  EXPECT_EQ(max_exact, 0);  // the same pixels: the same bits
  EXPECT_LT(sum_noisy / compared, 25.0) << "sensor noise sigma 3 should flip few bits";
}

TEST(Brief, DifferentPointsDifferByAboutHalfTheBits) {
  const cv::Mat& img = renderedImage();
  const BriefExtractor ex;
  const cv::Mat s = ex.smooth(img);
  const std::vector<cv::Point2f> corners = detectFastCorners(img);
  std::vector<BriefDescriptor> d;
  std::vector<cv::Point2f> pts;
  for (const cv::Point2f& p : corners) {
    BriefDescriptor x;
    ASSERT_TRUE(ex.describe(s, p, &x));
    d.push_back(x);
    pts.push_back(p);
  }
  double sum = 0.0;
  int n = 0, close = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    for (size_t j = i + 1; j < d.size(); ++j) {
      if (std::hypot(pts[i].x - pts[j].x, pts[i].y - pts[j].y) < 60.0) continue;  // no overlap
      const int h = hammingDistance(d[i], d[j]);
      sum += h;
      close += h < 80 ? 1 : 0;
      ++n;
    }
  }
  ASSERT_GT(n, 10000);
  EXPECT_GT(sum / n, 110.0);
  EXPECT_LT(sum / n, 140.0);
  EXPECT_LT(static_cast<double>(close) / n, 0.02) << "unrelated points matching below 80 bits";
}

TEST(Brief, BorderPointsAreDropped) {
  const int w = 100, h = 80;
  EXPECT_FALSE(BriefExtractor::inBounds({22.0f, 40.0f}, w, h));
  EXPECT_TRUE(BriefExtractor::inBounds({23.0f, 40.0f}, w, h));
  EXPECT_TRUE(BriefExtractor::inBounds({22.6f, 40.0f}, w, h));  // nearest pixel 23
  EXPECT_TRUE(BriefExtractor::inBounds({76.0f, 56.0f}, w, h));
  EXPECT_FALSE(BriefExtractor::inBounds({77.0f, 40.0f}, w, h));
  EXPECT_FALSE(BriefExtractor::inBounds({40.0f, 57.0f}, w, h));
  EXPECT_FALSE(BriefExtractor::inBounds({NAN, 40.0f}, w, h));

  const cv::Mat& img = renderedImage();
  const std::vector<cv::Point2f> window = {
      {10.0f, 100.0f}, {300.0f, 200.0f}, {740.0f, 30.0f}, {400.0f, 470.0f}, {500.0f, 300.0f}};
  const KeyframeFeatures f = extractKeyframeFeatures(img, window);
  ASSERT_EQ(f.window_ids, (std::vector<int>{1, 4}));
  EXPECT_EQ(f.window_px[1], window[4]);
  EXPECT_EQ(f.window_descriptors.size(), 2u);
  EXPECT_EQ(f.numFast(), 500u);
  EXPECT_EQ(f.allDescriptors().size(), 502u);
}

/// The descriptor by its definition: bit i set when the smoothed grey at test i's first pixel
/// (around the nearest pixel) is below the one at its second.
BriefDescriptor describedByDefinition(const cv::Mat& smoothed, const cv::Point2f& px) {
  const int x = static_cast<int>(std::lround(px.x)), y = static_cast<int>(std::lround(px.y));
  BriefDescriptor d{0, 0, 0, 0};
  for (int i = 0; i < kBriefBits; ++i) {
    const BriefTest& t = briefPattern()[static_cast<std::size_t>(i)];
    if (smoothed.at<uint8_t>(y + t.ay, x + t.ax) < smoothed.at<uint8_t>(y + t.by, x + t.bx)) {
      d[static_cast<std::size_t>(i / 64)] |= uint64_t{1} << (i % 64);
    }
  }
  return d;
}

TEST(Brief, DescribeAndDescribeAllFollowTheDefinition) {
  // On the image and on a view into a wider copy (a row step that is not the width).
  const cv::Mat& img = renderedImage();
  cv::Mat wide(img.rows, img.cols + 40, CV_8UC1, cv::Scalar(0));
  img.copyTo(wide(cv::Rect(17, 0, img.cols, img.rows)));
  const BriefExtractor extractor;
  for (const cv::Mat& im : {img, cv::Mat(wide(cv::Rect(17, 0, img.cols, img.rows)))}) {
    const cv::Mat smoothed = extractor.smooth(im);
    std::vector<cv::Point2f> px;
    for (float y = 3.0f; y < im.rows; y += 37.3f) {
      for (float x = 1.0f; x < im.cols; x += 41.7f) px.emplace_back(x, y);
    }
    std::vector<BriefDescriptor> all;
    std::vector<uint8_t> described;
    const std::size_t n = extractor.describeAll(smoothed, px, &all, &described);
    ASSERT_EQ(all.size(), px.size());
    std::size_t inside = 0;
    for (std::size_t i = 0; i < px.size(); ++i) {
      const bool in = BriefExtractor::inBounds(px[i], im.cols, im.rows);
      ASSERT_EQ(described[i] != 0, in) << px[i];
      BriefDescriptor one{1, 1, 1, 1};
      ASSERT_EQ(extractor.describe(smoothed, px[i], &one), in);
      if (!in) continue;
      ++inside;
      const BriefDescriptor expected = describedByDefinition(smoothed, px[i]);
      EXPECT_EQ(all[i], expected) << px[i];
      EXPECT_EQ(one, expected) << px[i];
    }
    EXPECT_EQ(n, inside);
    EXPECT_GT(inside, 100u);
  }
}

TEST(Brief, FastKeepsTheStrongestInBounds) {
  const cv::Mat& img = renderedImage();
  const std::vector<cv::Point2f> all = detectFastCorners(img, FastParams{20, 0});
  const std::vector<cv::Point2f> best = detectFastCorners(img, FastParams{20, 500});
  ASSERT_GT(all.size(), 500u);
  ASSERT_EQ(best.size(), 500u);
  for (size_t i = 0; i < best.size(); ++i) EXPECT_EQ(best[i], all[i]);
  for (const cv::Point2f& p : all) EXPECT_TRUE(BriefExtractor::inBounds(p, img.cols, img.rows));
  EXPECT_EQ(detectFastCorners(img), best);  // deterministic
  EXPECT_THROW(detectFastCorners(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(BriefExtractor(BriefParams{2.0, 8, nullptr}), std::invalid_argument);
}

TEST(Brief, FastThresholdHintChangesNothingButTheSearch) {
  // A walk through the scene (consecutive keyframes), then an image with far fewer corners (the
  // hint from the textured ones is then too high and the detection must run again), then a
  // blank one (no corner at all).
  auto scene = std::make_shared<render::Scene>(render::SceneParams{});
  render::RendererOptions ro;
  ro.supersampling = 1;
  const render::Renderer r(scene, vins_render_test::eurocCam0(), ro);
  std::vector<cv::Mat> images;
  for (int i = 0; i < 6; ++i) {
    images.push_back(r.render(
        vins_render_test::lookPose(Eigen::Vector3d(0.1 * i, -0.05 * i, 1.5), 0.4 + 0.05 * i, 0.1)));
  }
  cv::Mat soft;
  cv::GaussianBlur(images[0], soft, cv::Size(7, 7), 3.0);
  images.push_back(soft);
  images.push_back(cv::Mat(images[0].size(), CV_8UC1, cv::Scalar(90)));

  for (const FastParams params : {FastParams{20, 500}, FastParams{20, 50}, FastParams{35, 200},
                                  FastParams{20, 0}}) {
    FastThresholdHint hint;
    for (size_t i = 0; i < images.size(); ++i) {
      const std::vector<cv::Point2f> plain = detectFastCorners(images[i], params);
      EXPECT_EQ(detectFastCorners(images[i], params, &hint), plain)
          << "image " << i << ", max " << params.max_corners;
    }
    EXPECT_EQ(hint.runs, static_cast<int>(images.size()));
    if (params.max_corners == 0) {
      EXPECT_EQ(hint.weakest_kept_response, 0);  // nothing to search for without a cap
      continue;
    }
    EXPECT_GE(hint.reruns, 1) << "the blurred image needs the configured threshold";
    EXPECT_LE(hint.reruns, 2);
    EXPECT_EQ(hint.weakest_kept_response, 0);  // after the blank image
  }
  // A hint far too high or far too low still gives the plain result.
  for (int start : {255, 21, 1000}) {
    FastThresholdHint hint;
    hint.weakest_kept_response = start;
    EXPECT_EQ(detectFastCorners(images[2], FastParams{}, &hint),
              detectFastCorners(images[2], FastParams{}));
    EXPECT_GT(hint.weakest_kept_response, 20);
  }
}

}  // namespace
}  // namespace vins::pose_graph
