// ImageGuard: every kind of unusable image is dropped and counted, with a rate-limited message;
// a clock that goes back for good is accepted, and the tracker then restarts by itself.
#include <gtest/gtest.h>

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "vins/camera_models/pinhole_camera.h"
#include "vins/feature_tracker/feature_tracker.h"
#include "vins/feature_tracker/image_guard.h"

namespace vins::tracker {
namespace {

constexpr int kW = 160;
constexpr int kH = 120;
constexpr int64_t kT0 = 1'600'000'000'000'000'000;
constexpr int64_t kDt = 50'000'000;  // 20 Hz

/// A textured image; @p seed changes its content (noise pattern).
cv::Mat texture(int seed, int w = kW, int h = kH) {
  cv::Mat img(h, w, CV_8UC1);
  cv::RNG rng(static_cast<uint64_t>(seed) + 1);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  return img;
}

ImageGuardOptions options() {
  ImageGuardOptions o;
  o.image_width = kW;
  o.image_height = kH;
  return o;
}

TEST(ImageGuard, AcceptsAnOrdinaryStream) {
  ImageGuard g(options());
  for (int i = 0; i < 20; ++i) {
    std::string msg;
    EXPECT_EQ(g.check(kT0 + i * kDt, texture(i), &msg), ImageVerdict::kAccepted) << i;
    EXPECT_TRUE(msg.empty()) << msg;
  }
  EXPECT_EQ(g.counts().accepted, 20);
  EXPECT_EQ(g.counts().dropped(), 0);
}

TEST(ImageGuard, DropsEmptyWrongTypeAndWrongSize) {
  ImageGuard g(options());
  std::string msg;
  EXPECT_EQ(g.check(kT0, cv::Mat(), &msg), ImageVerdict::kEmpty);
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
  cv::Mat bgr;
  cv::cvtColor(texture(1), bgr, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(g.check(kT0 + kDt, bgr, &msg), ImageVerdict::kWrongType);
  EXPECT_NE(msg.find("mono8"), std::string::npos) << msg;
  EXPECT_EQ(g.check(kT0 + 2 * kDt, texture(2, kW + 1, kH), &msg), ImageVerdict::kWrongSize);
  EXPECT_NE(msg.find("161x120"), std::string::npos) << msg;
  EXPECT_NE(msg.find("image_width"), std::string::npos) << msg;
  EXPECT_EQ(g.check(kT0 + 3 * kDt, texture(3, kW, kH - 1)), ImageVerdict::kWrongSize);
  EXPECT_EQ(g.counts().empty, 1);
  EXPECT_EQ(g.counts().wrong_type, 1);
  EXPECT_EQ(g.counts().wrong_size, 2);
  // A size of 0 in the options accepts any size.
  ImageGuard any(ImageGuardOptions{});
  EXPECT_EQ(any.check(kT0, texture(4, 33, 17)), ImageVerdict::kAccepted);
}

TEST(ImageGuard, DropsDuplicateAndBackwardStamps) {
  ImageGuard g(options());
  EXPECT_EQ(g.check(kT0, texture(0)), ImageVerdict::kAccepted);
  EXPECT_EQ(g.check(kT0 + kDt, texture(1)), ImageVerdict::kAccepted);
  std::string msg;
  EXPECT_EQ(g.check(kT0 + kDt, texture(2), &msg), ImageVerdict::kDuplicateStamp);
  EXPECT_NE(msg.find("same stamp"), std::string::npos) << msg;
  EXPECT_EQ(g.check(kT0 - 5 * kDt, texture(3), &msg), ImageVerdict::kOutOfOrder);
  EXPECT_NE(msg.find("before the previous"), std::string::npos) << msg;
  EXPECT_EQ(g.check(kT0 + 2 * kDt, texture(4)), ImageVerdict::kAccepted);
  EXPECT_EQ(g.counts().duplicate_stamp, 1);
  EXPECT_EQ(g.counts().out_of_order, 1);
  EXPECT_EQ(*g.lastAcceptedNs(), kT0 + 2 * kDt);
}

TEST(ImageGuard, DropsBlackWhiteAndNearlyUniformImages) {
  ImageGuard g(options());
  EXPECT_EQ(g.check(kT0, texture(0)), ImageVerdict::kAccepted);
  std::string msg;
  EXPECT_EQ(g.check(kT0 + kDt, cv::Mat(kH, kW, CV_8UC1, cv::Scalar(0)), &msg),
            ImageVerdict::kUniform);
  EXPECT_NE(msg.find("uniform"), std::string::npos) << msg;
  EXPECT_EQ(g.check(kT0 + 2 * kDt, cv::Mat(kH, kW, CV_8UC1, cv::Scalar(255))),
            ImageVerdict::kUniform);
  // Grey with sensor noise of one grey level: still no scene.
  cv::Mat noisy(kH, kW, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(noisy, cv::RNG::NORMAL, 128, 1.0);
  EXPECT_EQ(g.check(kT0 + 3 * kDt, noisy), ImageVerdict::kUniform);
  // A dark, low-contrast but real scene passes.
  const cv::Mat dark = texture(5) / 3;
  cv::Scalar mean, stddev;
  cv::meanStdDev(dark, mean, stddev);
  ASSERT_LT(mean[0], 50.0);
  ASSERT_LT(stddev[0], 8.0);
  EXPECT_EQ(g.check(kT0 + 4 * kDt, dark), ImageVerdict::kAccepted) << stddev[0];
  EXPECT_EQ(g.counts().uniform, 3);
}

TEST(ImageGuard, DropsAFrozenImageEvenWithANewStamp) {
  ImageGuard g(options());
  const cv::Mat a = texture(0);
  EXPECT_EQ(g.check(kT0, a), ImageVerdict::kAccepted);
  std::string msg;
  EXPECT_EQ(g.check(kT0 + kDt, a.clone(), &msg), ImageVerdict::kFrozen);
  EXPECT_NE(msg.find("identical"), std::string::npos) << msg;
  EXPECT_EQ(g.check(kT0 + 2 * kDt, a.clone()), ImageVerdict::kFrozen);
  // One pixel changed: a new image.
  cv::Mat b = a.clone();
  b.at<uint8_t>(kH - 1, kW - 1) ^= 1;
  EXPECT_EQ(g.check(kT0 + 3 * kDt, b), ImageVerdict::kAccepted);
  EXPECT_EQ(g.counts().frozen, 2);
  // A view into a larger image (rows with padding) hashes like its copy.
  const cv::Mat big = texture(9, kW + 40, kH + 10);
  const cv::Mat roi = big(cv::Rect(7, 3, kW, kH));
  EXPECT_EQ(imageHash(roi), imageHash(roi.clone()));
  EXPECT_NE(imageHash(roi), imageHash(big(cv::Rect(8, 3, kW, kH)).clone()));
}

TEST(ImageGuard, HashSeesEveryByte) {
  // The hash runs four chains over 32-byte steps, then 8-byte steps, then the row's tail: one
  // bit flipped anywhere (each chain, each step kind, the first and last byte) changes it, and
  // so does the size at equal bytes.
  for (const cv::Size size : {cv::Size(752, 480), cv::Size(45, 7), cv::Size(3, 2)}) {
    const cv::Mat a = texture(4, size.width, size.height);
    const std::uint64_t h = imageHash(a);
    const int last = size.width * size.height - 1;
    for (int k : {0, 1, 8, 16, 24, 31, 32, 40, 41, 44, last / 2, last}) {
      if (k > last) continue;
      cv::Mat b = a.clone();
      b.data[k] ^= 0x10;
      EXPECT_NE(imageHash(b), h) << size << " byte " << k;
    }
  }
  const cv::Mat zeros12 = cv::Mat::zeros(3, 4, CV_8UC1);
  EXPECT_NE(imageHash(zeros12), imageHash(cv::Mat::zeros(4, 3, CV_8UC1)));
  EXPECT_NE(imageHash(zeros12), imageHash(cv::Mat::zeros(2, 6, CV_8UC1)));
}

TEST(ImageGuard, MessagesAreRateLimitedByDataTime) {
  ImageGuardOptions o = options();
  o.log_period_s = 1.0;
  ImageGuard g(o);
  int lines = 0;
  // 3 s at 20 Hz, every image black: a line at 0, 1 and 2 s, each with the count.
  for (int i = 0; i < 60; ++i) {
    std::string msg;
    EXPECT_EQ(g.check(kT0 + i * kDt, cv::Mat(kH, kW, CV_8UC1, cv::Scalar(0)), &msg),
              ImageVerdict::kUniform);
    if (!msg.empty()) {
      ++lines;
      EXPECT_NE(msg.find(std::to_string(i + 1) + " so far"), std::string::npos) << msg;
    }
  }
  EXPECT_EQ(lines, 3);
}

TEST(ImageGuard, AClockThatGoesBackForGoodRestartsTheTracker) {
  ImageGuard g(options());
  camera_models::PinholeParams p;
  p.image_width = kW;
  p.image_height = kH;
  p.fx = p.fy = 100.0;
  p.cx = kW / 2.0;
  p.cy = kH / 2.0;
  const auto camera = std::make_shared<camera_models::PinholeCamera>(p);
  TrackerParams params;
  params.freq_hz = 0;
  FeatureTracker tracker(params, camera);
  for (int i = 0; i < 5; ++i) {
    const cv::Mat img = texture(i);
    ASSERT_EQ(g.check(kT0 + i * kDt, img), ImageVerdict::kAccepted);
    EXPECT_FALSE(tracker.processImage(kT0 + i * kDt, img).restart);
  }
  // The bag plays again from 100 s earlier: the first two are dropped, the third is accepted
  // and the tracker restarts on it.
  const int64_t t_new = kT0 - 100'000'000'000;
  EXPECT_EQ(g.check(t_new, texture(10)), ImageVerdict::kOutOfOrder);
  EXPECT_EQ(g.check(t_new + kDt, texture(11)), ImageVerdict::kOutOfOrder);
  std::string msg;
  const cv::Mat img = texture(12);
  EXPECT_EQ(g.check(t_new + 2 * kDt, img, &msg), ImageVerdict::kAcceptedClockReset);
  EXPECT_NE(msg.find("clock went back"), std::string::npos) << msg;
  EXPECT_TRUE(tracker.processImage(t_new + 2 * kDt, img).restart);
  EXPECT_EQ(g.counts().clock_resets, 1);
  EXPECT_EQ(g.check(t_new + 3 * kDt, texture(13)), ImageVerdict::kAccepted);
}

TEST(ImageGuard, ALoopingBagLogsEachJumpBack) {
  // rosbag play --loop: the first image dropped at each jump back says so, on every loop.
  ImageGuard g(options());
  for (int loop = 0; loop < 3; ++loop) {
    for (int i = loop == 0 ? 0 : 3; i < 20; ++i) g.check(kT0 + i * kDt, texture(i));
    std::string msg;
    EXPECT_EQ(g.check(kT0, texture(30), &msg), ImageVerdict::kOutOfOrder) << loop;
    EXPECT_FALSE(msg.empty()) << "loop " << loop << ": the drop was not logged";
    EXPECT_EQ(g.check(kT0 + kDt, texture(31)), ImageVerdict::kOutOfOrder);
    EXPECT_EQ(g.check(kT0 + 2 * kDt, texture(32)), ImageVerdict::kAcceptedClockReset);
  }
  EXPECT_EQ(g.counts().clock_resets, 3);
}

TEST(ImageGuard, RejectsInvalidOptions) {
  ImageGuardOptions o = options();
  o.min_intensity_std = -1.0;
  EXPECT_THROW(ImageGuard{o}, std::invalid_argument);
  o = options();
  o.clock_reset_images = 1;
  EXPECT_THROW(ImageGuard{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vins::tracker
