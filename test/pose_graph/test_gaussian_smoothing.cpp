// GaussianSmoother against cv::GaussianBlur(BORDER_REFLECT_101): the same bytes on noise, flat,
// white and rendered images of many sizes (borders on every side, widths that leave every
// vector remainder) and on real EuRoC frames, for BRIEF's kernel and others.
#include <gtest/gtest.h>

#include <filesystem>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "pose_graph_test_helpers.h"
#include "vins/pose_graph/brief.h"
#include "vins/pose_graph/gaussian_smoothing.h"

namespace vins::pose_graph {
namespace {

cv::Mat openCvBlur(const cv::Mat& im, int k, double sigma) {
  cv::Mat out;
  cv::GaussianBlur(im, out, cv::Size(k, k), sigma, sigma, cv::BORDER_REFLECT_101);
  return out;
}

cv::Mat noiseImage(int cols, int rows, std::uint32_t seed) {
  std::mt19937 rng(seed);
  cv::Mat m(rows, cols, CV_8UC1);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(rng());
  }
  return m;
}

TEST(GaussianSmoother, BriefKernelIsOwnAndSymmetric) {
  // BRIEF's 9 x 9, sigma 2: the own filter is in use (else the other tests would compare
  // OpenCV with itself), with an integer kernel summing to 256, symmetric, peaked in the middle.
  const GaussianSmoother s(9, 2.0);
  ASSERT_TRUE(s.ownFilter());
  const std::vector<float>& k = s.taps();
  ASSERT_EQ(k.size(), 9u);
  EXPECT_EQ(std::accumulate(k.begin(), k.end(), 0.0f), 256.0f);
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(k[static_cast<std::size_t>(i)], k[static_cast<std::size_t>(8 - i)]);
    EXPECT_EQ(k[static_cast<std::size_t>(i)], std::floor(k[static_cast<std::size_t>(i)]));
    if (i > 0 && i <= 4) {
      EXPECT_GT(k[static_cast<std::size_t>(i)], k[static_cast<std::size_t>(i - 1)]);
    }
  }
  // Close to the sampled Gaussian (OpenCV's rounding moves a tap by at most one 1/256).
  const cv::Mat g = cv::getGaussianKernel(9, 2.0, CV_64F);
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR(k[static_cast<std::size_t>(i)] / 256.0, g.at<double>(i), 1.0 / 256.0) << i;
  }
}

TEST(GaussianSmoother, SameBytesAsOpenCV) {
  std::uint32_t seed = 1;
  for (const auto& [k, sigma] : std::vector<std::pair<int, double>>{
           {9, 2.0}, {3, 0.8}, {5, 1.0}, {7, 1.5}, {11, 3.0}, {9, 1.2}, {1, 1.0}, {3, 0.3}}) {
    const GaussianSmoother s(k, sigma);
    for (const auto& [cols, rows] : std::vector<std::pair<int, int>>{
             {752, 480}, {9, 9}, {10, 9}, {17, 23}, {31, 11}, {64, 48}, {5, 5}, {1, 1}, {3, 40}}) {
      const cv::Mat noise = noiseImage(cols, rows, seed++);
      const cv::Mat white(rows, cols, CV_8UC1, cv::Scalar(255));
      cv::Mat ramp(rows, cols, CV_8UC1);
      for (int y = 0; y < rows; ++y) {
        for (int x = 0; x < cols; ++x) {
          ramp.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((x * 7 + y * 3) % 256);
        }
      }
      for (const cv::Mat& im : {noise, white, ramp}) {
        const cv::Mat ours = s.apply(im);
        ASSERT_EQ(ours.size(), im.size());
        ASSERT_EQ(ours.type(), CV_8UC1);
        EXPECT_EQ(cv::norm(ours, openCvBlur(im, k, sigma), cv::NORM_INF), 0.0)
            << k << " px, sigma " << sigma << ", " << cols << " x " << rows
            << (s.ownFilter() ? " (own)" : " (OpenCV)");
      }
    }
  }
}

TEST(GaussianSmoother, SameBytesOnRenderedAndRealImages) {
  const BriefExtractor extractor;  // its smooth() is the smoother's
  auto scene = std::make_shared<render::Scene>(render::SceneParams{});
  render::RendererOptions ro;
  ro.supersampling = 1;
  const render::Renderer r(scene, vins_render_test::eurocCam0(), ro);
  for (double yaw : {0.0, 0.7, 1.9}) {
    const cv::Mat im =
        r.render(vins_render_test::lookPose(Eigen::Vector3d(0.2, -0.1, 1.5), yaw, 0.1));
    EXPECT_EQ(cv::norm(extractor.smooth(im), openCvBlur(im, 9, 2.0), cv::NORM_INF), 0.0);
  }
  const std::filesystem::path dir =
      std::filesystem::path(VINS_SHARED_DATA_DIR) / "euroc_micro_v1_01/mav0/cam0/data";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "no shared EuRoC images at " << dir;
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".png" || n >= 10) continue;
    const cv::Mat im = cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(im.empty());
    EXPECT_EQ(cv::norm(extractor.smooth(im), openCvBlur(im, 9, 2.0), cv::NORM_INF), 0.0)
        << e.path();
    ++n;
  }
  EXPECT_EQ(n, 10);
}

TEST(GaussianSmoother, RejectsBadKernels) {
  EXPECT_THROW(GaussianSmoother(4, 1.0), std::invalid_argument);
  EXPECT_THROW(GaussianSmoother(0, 1.0), std::invalid_argument);
  EXPECT_THROW(GaussianSmoother(5, 0.0), std::invalid_argument);
  const GaussianSmoother s(5, 1.0);
  EXPECT_THROW(s.apply(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(s.apply(cv::Mat(8, 8, CV_8UC3)), std::invalid_argument);
}

}  // namespace
}  // namespace vins::pose_graph
