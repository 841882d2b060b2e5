// The template alignment of track_refinement on analytic images: a smooth random texture f(x, y)
// (a sum of sinusoids, band-limited so bilinear sampling is accurate) seen once as I1 = f and once
// through a known affine map and brightness change as I2(W(x)) = gain f(x) + offset.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "vins/feature_tracker/patch_refiner.h"

namespace vt = vins::tracker;

namespace {

struct Wave {
  double kx, ky, phase, amplitude;
};

std::vector<Wave> randomTexture(std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> freq(-0.35, 0.35);  // rad per px: periods >= 18 px
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  std::vector<Wave> waves;
  for (int i = 0; i < 24; ++i) waves.push_back({freq(rng), freq(rng), phase(rng), 5.0});
  return waves;
}

double texture(const std::vector<Wave>& waves, double x, double y) {
  double v = 0.0;
  for (const Wave& w : waves) v += w.amplitude * std::sin(w.kx * x + w.ky * y + w.phase);
  return v;
}

/// I(u) = gain f(W^-1(u)) + 128 + offset, quantized to 8 bits (@p M maps I1 pixels to I pixels).
cv::Mat renderImage(const std::vector<Wave>& waves, const Eigen::Matrix2d& A, const Eigen::Vector2d& t,
                    double gain, double offset) {
  cv::Mat im(240, 320, CV_8UC1);
  const Eigen::Matrix2d A_inv = A.inverse();
  for (int v = 0; v < im.rows; ++v) {
    for (int u = 0; u < im.cols; ++u) {
      const Eigen::Vector2d x = A_inv * (Eigen::Vector2d(u, v) - t);
      const double g = gain * texture(waves, x.x(), x.y()) + 128.0 + offset;
      im.at<std::uint8_t>(v, u) = cv::saturate_cast<std::uint8_t>(std::lround(g));
    }
  }
  return im;
}

Eigen::Matrix2d scaledRotation(double scale, double angle_deg) {
  return scale * Eigen::Rotation2Dd(angle_deg * M_PI / 180.0).toRotationMatrix();
}

}  // namespace

TEST(PatchRefiner, RecoversTheAffineWarpAndBrightnessFromAnOffsetStart) {
  const std::vector<Wave> waves = randomTexture(7);
  const cv::Mat I1 = renderImage(waves, Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero(), 1.0, 0.0);
  // 6 % larger, rotated 4 deg (more than a track deforms between two published images), shifted,
  // brighter with more contrast.
  const Eigen::Matrix2d A_true = scaledRotation(1.06, 4.0);
  const Eigen::Vector2d t_true(12.3, -7.6);
  const cv::Mat I2 = renderImage(waves, A_true, t_true, 1.25, 14.0);
  const vt::PatchRefineOptions options;
  int tested = 0;
  for (int v = 60; v <= 160; v += 50) {
    for (int u = 80; u <= 220; u += 70) {
      const Eigen::Vector2d c1(u, v);
      const std::optional<vt::PatchTemplate> tpl =
          vt::makePatchTemplate(I1, cv::Point2f(u, v), options.half_px);
      ASSERT_TRUE(tpl.has_value()) << u << " " << v;
      const Eigen::Vector2d c2 = A_true * c1 + t_true;
      vt::AffineWarp start;  // identity shape, 1 px off: what frame-to-frame LK hands over
      start.t_px = c2 + Eigen::Vector2d(0.8, -0.6);
      const vt::PatchRefineResult r = vt::refinePatch(I2, *tpl, start, options);
      ASSERT_EQ(r.status, vt::RefineStatus::kOk) << "at " << u << " " << v;
      // 8-bit quantization and bilinear sampling of the magnified image leave ~0.03 px.
      EXPECT_LT((r.warp.t_px - c2).norm(), 0.05) << "at " << u << " " << v;
      EXPECT_LE(r.iterations, 6);
      EXPECT_LT((r.warp.A - A_true).norm(), 0.01) << "at " << u << " " << v;
      EXPECT_GT(r.ncc, 0.99);
      ++tested;
    }
  }
  EXPECT_EQ(tested, 9);
}

TEST(PatchRefiner, SubPixelTemplateCentre) {
  // A template re-anchored at an LK position (not a pixel centre) is sampled bilinearly.
  const std::vector<Wave> waves = randomTexture(11);
  const cv::Mat I1 = renderImage(waves, Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero(), 1.0, 0.0);
  const Eigen::Vector2d t_true(-3.27, 5.61);
  const cv::Mat I2 = renderImage(waves, Eigen::Matrix2d::Identity(), t_true, 1.0, -6.0);
  const Eigen::Vector2d c1(150.4, 110.7);
  const auto tpl = vt::makePatchTemplate(I1, cv::Point2f(c1.x(), c1.y()), 10);
  ASSERT_TRUE(tpl.has_value());
  vt::AffineWarp start;
  start.t_px = c1 + t_true + Eigen::Vector2d(-0.5, 0.5);
  const vt::PatchRefineResult r = vt::refinePatch(I2, *tpl, start, vt::PatchRefineOptions{});
  ASSERT_EQ(r.status, vt::RefineStatus::kOk);
  EXPECT_LT((r.warp.t_px - (c1 + t_true)).norm(), 0.02);
}

TEST(PatchRefiner, NoTemplateOnAFlatPatchOrAtTheBorder) {
  const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(90));
  EXPECT_FALSE(vt::makePatchTemplate(flat, cv::Point2f(160, 120), 10).has_value());
  const cv::Mat I1 = renderImage(randomTexture(3), Eigen::Matrix2d::Identity(),
                                 Eigen::Vector2d::Zero(), 1.0, 0.0);
  EXPECT_TRUE(vt::makePatchTemplate(I1, cv::Point2f(11, 11), 10).has_value());
  EXPECT_FALSE(vt::makePatchTemplate(I1, cv::Point2f(10, 50), 10).has_value());  // no gradient ring
  EXPECT_FALSE(vt::makePatchTemplate(I1, cv::Point2f(50, 229), 10).has_value());
}

TEST(PatchRefiner, RejectsAnotherTextureAndAWarpLeavingTheImage) {
  const cv::Mat I1 = renderImage(randomTexture(5), Eigen::Matrix2d::Identity(),
                                 Eigen::Vector2d::Zero(), 1.0, 0.0);
  const cv::Mat other = renderImage(randomTexture(6), Eigen::Matrix2d::Identity(),
                                    Eigen::Vector2d::Zero(), 1.0, 0.0);
  const auto tpl = vt::makePatchTemplate(I1, cv::Point2f(160, 120), 10);
  ASSERT_TRUE(tpl.has_value());
  vt::AffineWarp start;
  start.t_px = Eigen::Vector2d(160, 120);
  // The same place in an image of another scene: never accepted.
  EXPECT_NE(vt::refinePatch(other, *tpl, start, vt::PatchRefineOptions{}).status,
            vt::RefineStatus::kOk);
  // The same image: accepted in place.
  const vt::PatchRefineResult same = vt::refinePatch(I1, *tpl, start, vt::PatchRefineOptions{});
  ASSERT_EQ(same.status, vt::RefineStatus::kOk);
  EXPECT_LT((same.warp.t_px - start.t_px).norm(), 1e-3);
  // A start whose patch crosses the image edge.
  start.t_px = Eigen::Vector2d(4.0, 120.0);
  EXPECT_EQ(vt::refinePatch(I1, *tpl, start, vt::PatchRefineOptions{}).status,
            vt::RefineStatus::kOutside);
}

TEST(PatchRefiner, GivesUpBeyondTheShiftBound) {
  // The true position is 3 px from the start, beyond max_shift_px (2): the point is not moved.
  const std::vector<Wave> waves = randomTexture(9);
  const cv::Mat I1 = renderImage(waves, Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero(), 1.0, 0.0);
  const cv::Mat I2 = renderImage(waves, Eigen::Matrix2d::Identity(), Eigen::Vector2d(3.0, 0.0), 1.0, 0.0);
  const auto tpl = vt::makePatchTemplate(I1, cv::Point2f(160, 120), 10);
  ASSERT_TRUE(tpl.has_value());
  vt::AffineWarp start;
  start.t_px = Eigen::Vector2d(160, 120);
  const vt::PatchRefineResult r = vt::refinePatch(I2, *tpl, start, vt::PatchRefineOptions{});
  EXPECT_EQ(r.status, vt::RefineStatus::kShifted);
  EXPECT_EQ(r.warp.t_px, start.t_px);
  vt::PatchRefineOptions wide;
  wide.max_shift_px = 4.0;
  const vt::PatchRefineResult w = vt::refinePatch(I2, *tpl, start, wide);
  ASSERT_EQ(w.status, vt::RefineStatus::kOk);
  EXPECT_LT((w.warp.t_px - Eigen::Vector2d(163, 120)).norm(), 0.02);
}
