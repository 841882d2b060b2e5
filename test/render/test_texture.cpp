// MipTexture and procedural texture tests.
#include <gtest/gtest.h>

#include <cmath>

#include "vins/render/texture.h"

namespace {

using vins::render::MipTexture;
using vins::render::TextureParams;

TEST(MipTexture, PyramidHalvesAndKeepsTheMean) {
  cv::Mat img(37, 64, CV_8UC1);
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      img.at<uint8_t>(v, u) = static_cast<uint8_t>((u * 7 + v * 13) % 256);
    }
  }
  const MipTexture tex(img, 0.01);
  ASSERT_GE(tex.numLevels(), 4);
  for (int k = 1; k < tex.numLevels(); ++k) {
    EXPECT_EQ(tex.level(k).cols, (tex.level(k - 1).cols + 1) / 2);
    EXPECT_EQ(tex.level(k).rows, (tex.level(k - 1).rows + 1) / 2);
  }
  EXPECT_LE(std::min(tex.level(tex.numLevels() - 1).cols, tex.level(tex.numLevels() - 1).rows), 4);
  EXPECT_NEAR(cv::mean(tex.level(1))[0], cv::mean(tex.level(0))[0], 3.0);
}

TEST(MipTexture, SamplesTexelCentresExactlyAndFiltersWithTheFootprint) {
  // 1-texel checkerboard of 0/255: level 0 at a texel centre is exact; a footprint of 8 texels
  // samples level 3, which is the mean grey.
  cv::Mat img(64, 64, CV_8UC1);
  for (int v = 0; v < 64; ++v) {
    for (int u = 0; u < 64; ++u) img.at<uint8_t>(v, u) = ((u + v) % 2) ? 255 : 0;
  }
  const double s = 0.01;
  const MipTexture tex(img, s);
  EXPECT_FLOAT_EQ(tex.sample(10.5 * s, 20.5 * s, 0.0), 0.0f);
  EXPECT_FLOAT_EQ(tex.sample(11.5 * s, 20.5 * s, 0.5 * s), 255.0f);
  EXPECT_NEAR(tex.sample(11.5 * s, 20.5 * s, 8.0 * s), 127.5, 1.0);
  // Half way between two texels: the bilinear mean.
  EXPECT_FLOAT_EQ(tex.sample(11.0 * s, 20.5 * s, 0.0), 127.5f);
}

TEST(ProceduralTexture, DeterministicPerSeedAndRichInContrast) {
  TextureParams p;
  const MipTexture a = MipTexture::procedural(2.0, 1.5, 5, p);
  const MipTexture b = MipTexture::procedural(2.0, 1.5, 5, p);
  const MipTexture c = MipTexture::procedural(2.0, 1.5, 6, p);
  ASSERT_EQ(a.level(0).size(), b.level(0).size());
  EXPECT_EQ(cv::norm(a.level(0), b.level(0), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.level(0), c.level(0), cv::NORM_L1) / a.level(0).total(), 10.0);
  EXPECT_EQ(a.level(0).cols, static_cast<int>(std::ceil(2.0 / p.texel_size_m)) + 1);
  cv::Scalar mean, stddev;
  cv::meanStdDev(a.level(0), mean, stddev);
  EXPECT_GT(stddev[0], 25.0);
}

}  // namespace
