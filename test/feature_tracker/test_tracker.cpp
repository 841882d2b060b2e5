// Tests of FeatureTracker as a whole on analytic blob images.
#include "vins_test/temp_dir.h"
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "tracker_test_helpers.h"
#include "vins/camera_models/camera.h"
#include "vins/common/config_reader.h"
#include "vins/feature_tracker/feature_tracker.h"

namespace vt = vins::tracker;
using vins_tracker_test::kCols;
using vins_tracker_test::kRows;

namespace {

constexpr std::int64_t kT0 = 1403715273262142976LL;
constexpr std::int64_t kDt = 50'000'000;  // 20 Hz

std::map<std::int64_t, vt::FeaturePoint> byId(const vt::FeatureFrame& f) {
  std::map<std::int64_t, vt::FeaturePoint> m;
  for (const auto& p : f.points) m[p.id] = p;
  return m;
}

/// Frames of the blob field sliding by (1.5 i, -0.8 i) px.
std::vector<cv::Mat> slidingImages(int n) {
  const auto blobs = vins_tracker_test::randomBlobs();
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) out.push_back(vins_tracker_test::blobImage(blobs, 1.5 * i, -0.8 * i));
  return out;
}

bool sameFrames(const vt::FeatureFrame& a, const vt::FeatureFrame& b) {
  if (a.t_ns != b.t_ns || a.publish != b.publish || a.restart != b.restart ||
      a.points.size() != b.points.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const auto& p = a.points[i];
    const auto& q = b.points[i];
    if (p.id != q.id || p.uv_px != q.uv_px || p.xyz != q.xyz ||
        p.velocity_per_s != q.velocity_per_s || p.track_count != q.track_count) {
      return false;
    }
  }
  return true;
}

}  // namespace

TEST(FeatureTracker, FirstImageSeedsTracksAndIsNotPublished) {
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                             vins_tracker_test::idealPinhole());
  const auto imgs = slidingImages(1);
  const vt::FeatureFrame f = tracker.processImage(kT0, imgs[0]);
  EXPECT_FALSE(f.publish);
  EXPECT_FALSE(f.restart);
  EXPECT_EQ(f.t_ns, kT0);
  EXPECT_GE(f.points.size(), 140u);
  EXPECT_LE(f.points.size(), 150u);
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    EXPECT_EQ(f.points[i].id, static_cast<std::int64_t>(i));
    EXPECT_EQ(f.points[i].track_count, 1);
    EXPECT_FALSE(vt::isPublishable(f.points[i]));
    EXPECT_EQ(f.points[i].velocity_per_s, Eigen::Vector2d::Zero());
    EXPECT_EQ(f.points[i].xyz.z(), 1.0);
  }
  EXPECT_EQ(tracker.nextId(), static_cast<std::int64_t>(f.points.size()));
}

TEST(FeatureTracker, VelocitiesEqualDisplacementOverTime) {
  // No CLAHE here: its tile histograms change as the content shifts, which biases the tracked
  // shift by a few hundredths of a pixel per pixel on these synthetic images.
  vt::TrackerParams params = vins_tracker_test::everyImageParams();
  params.equalize = false;
  vt::FeatureTracker tracker(params, vins_tracker_test::idealPinhole());
  const auto blobs = vins_tracker_test::randomBlobs();
  const double du = 3.0, dv = -2.0;
  const vt::FeatureFrame f0 = tracker.processImage(kT0, vins_tracker_test::blobImage(blobs));
  const vt::FeatureFrame f1 =
      tracker.processImage(kT0 + kDt, vins_tracker_test::blobImage(blobs, du, dv));
  EXPECT_TRUE(f1.publish);
  const auto prev = byId(f0);
  const double dt_s = kDt * 1e-9;
  int checked = 0;
  for (const auto& p : f1.points) {
    if (p.track_count == 1) {
      EXPECT_EQ(p.velocity_per_s, Eigen::Vector2d::Zero()) << "new point " << p.id;
      continue;
    }
    ASSERT_EQ(p.track_count, 2);
    ASSERT_TRUE(prev.count(p.id));
    const Eigen::Vector2d expected = (p.xyz.head<2>() - prev.at(p.id).xyz.head<2>()) / dt_s;
    EXPECT_NEAR((p.velocity_per_s - expected).norm(), 0.0, 1e-9);
    ++checked;
    // And, away from the border (where LK loses part of its window), the displacement is the
    // image shift over the focal length.
    if (!vt::inBorder(cv::Point2f(p.uv_px.x(), p.uv_px.y()), kCols, kRows, 15)) continue;
    EXPECT_NEAR(p.velocity_per_s.x(), du / 460.0 / dt_s, 0.1 / 460.0 / dt_s);
    EXPECT_NEAR(p.velocity_per_s.y(), dv / 460.0 / dt_s, 0.1 / 460.0 / dt_s);
  }
  EXPECT_GE(checked, 120);
}

TEST(FeatureTracker, VelocityUsesThePreviousProcessedImageWhenNotPublishing) {
  vt::TrackerParams params = vins_tracker_test::everyImageParams();
  params.freq_hz = 10.0;  // with 20 Hz images: publish pattern 1, 1, 0, 1, ...
  vt::FeatureTracker tracker(params, vins_tracker_test::idealPinhole());
  const auto imgs = slidingImages(5);
  std::vector<vt::FeatureFrame> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(tracker.processImage(kT0 + i * kDt, imgs[i]));
  EXPECT_EQ(frames[1].publish, true);
  EXPECT_EQ(frames[2].publish, true);
  EXPECT_EQ(frames[3].publish, false);
  EXPECT_EQ(frames[4].publish, true);
  // The velocity of the interval between the two previous processed images (frames 2 and 3,
  // whether published or not), or of the last interval for a point born in frame 3.
  const auto prev = byId(frames[3]);
  const auto prev2 = byId(frames[2]);
  int checked_previous_interval = 0;
  for (const auto& p : frames[4].points) {
    if (p.track_count == 1) continue;
    Eigen::Vector2d expected;
    if (prev2.count(p.id)) {
      expected = (prev.at(p.id).xyz.head<2>() - prev2.at(p.id).xyz.head<2>()) / (kDt * 1e-9);
      ++checked_previous_interval;
    } else {
      expected = (p.xyz.head<2>() - prev.at(p.id).xyz.head<2>()) / (kDt * 1e-9);
    }
    EXPECT_NEAR((p.velocity_per_s - expected).norm(), 0.0, 1e-9);
  }
  EXPECT_GT(checked_previous_interval, 10);
  // Tracking ran on the unpublished image: counts went up by one per image.
  const auto f2 = byId(frames[2]);
  for (const auto& p : frames[4].points) {
    if (f2.count(p.id)) {
      EXPECT_EQ(p.track_count, f2.at(p.id).track_count + 2);
    }
  }
  // No detection on the unpublished image.
  for (const auto& p : frames[3].points) EXPECT_GE(p.track_count, 2);
}

TEST(FeatureTracker, TrackCountsGrowAndPointsFollowTheShift) {
  vt::TrackerParams params = vins_tracker_test::everyImageParams();
  params.equalize = false;  // see VelocitiesEqualDisplacementOverTime
  vt::FeatureTracker tracker(params, vins_tracker_test::idealPinhole());
  const auto imgs = slidingImages(8);
  std::map<std::int64_t, Eigen::Vector2d> start;
  vt::FeatureFrame f;
  for (int i = 0; i < 8; ++i) {
    f = tracker.processImage(kT0 + i * kDt, imgs[i]);
    for (const auto& p : f.points) {
      if (p.track_count == 1) start[p.id] = p.uv_px - Eigen::Vector2d(1.5 * i, -0.8 * i);
    }
  }
  int old = 0;
  for (const auto& p : f.points) {
    EXPECT_LE(p.track_count, 8);
    const Eigen::Vector2d truth = start.at(p.id) + Eigen::Vector2d(1.5 * 7, -0.8 * 7);
    if (!vt::inBorder(cv::Point2f(p.uv_px.x(), p.uv_px.y()), kCols, kRows, 15)) continue;
    EXPECT_LT((p.uv_px - truth).norm(), 0.2) << "id " << p.id;
    if (p.track_count == 8) ++old;
  }
  EXPECT_GE(old, 100);
  // Output sorted by id.
  for (std::size_t i = 1; i < f.points.size(); ++i) EXPECT_LT(f.points[i - 1].id, f.points[i].id);
}

TEST(FeatureTracker, RestartsOnBackwardsStampWithFreshIds) {
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                             vins_tracker_test::idealPinhole());
  const auto imgs = slidingImages(4);
  tracker.processImage(kT0, imgs[0]);
  const vt::FeatureFrame f1 = tracker.processImage(kT0 + kDt, imgs[1]);
  EXPECT_FALSE(f1.restart);
  std::int64_t max_id = -1;
  for (const auto& p : f1.points) max_id = std::max(max_id, p.id);
  const vt::FeatureFrame back = tracker.processImage(kT0 + kDt / 2, imgs[2]);  // backwards
  EXPECT_TRUE(back.restart);
  EXPECT_FALSE(back.publish);
  ASSERT_FALSE(back.points.empty());
  for (const auto& p : back.points) {
    EXPECT_GT(p.id, max_id) << "id reused after a restart";
    EXPECT_EQ(p.track_count, 1);
    EXPECT_EQ(p.velocity_per_s, Eigen::Vector2d::Zero());
  }
  // Tracking resumes from the restart image.
  const vt::FeatureFrame next = tracker.processImage(kT0 + kDt / 2 + kDt, imgs[3]);
  EXPECT_FALSE(next.restart);
  EXPECT_TRUE(next.publish);
  int tracked = 0;
  for (const auto& p : next.points) tracked += p.track_count == 2 ? 1 : 0;
  EXPECT_GE(tracked, 120);
}

TEST(FeatureTracker, RestartsOnEqualStampAndOnGapsOverOneSecond) {
  const auto imgs = slidingImages(3);
  {
    vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                               vins_tracker_test::idealPinhole());
    tracker.processImage(kT0, imgs[0]);
    EXPECT_TRUE(tracker.processImage(kT0, imgs[1]).restart);
  }
  {
    vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                               vins_tracker_test::idealPinhole());
    tracker.processImage(kT0, imgs[0]);
    EXPECT_FALSE(tracker.processImage(kT0 + vt::kMaxImageGapNs, imgs[1]).restart);  // exactly 1 s
    EXPECT_TRUE(tracker.processImage(kT0 + 2 * vt::kMaxImageGapNs + 1, imgs[2]).restart);
  }
}

TEST(FeatureTracker, IdsAreNeverReused) {
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                             vins_tracker_test::idealPinhole());
  const auto blobs = vins_tracker_test::randomBlobs();
  std::set<std::int64_t> seen, alive;
  std::int64_t max_id = -1;
  std::int64_t t = kT0;
  for (int i = 0; i < 24; ++i) {
    // Fast slide (features leave the image), and a backwards jump at image 12.
    t = (i == 12) ? t - 3 * kDt : t + kDt;
    const vt::FeatureFrame f =
        tracker.processImage(t, vins_tracker_test::blobImage(blobs, 9.0 * i, 0.0));
    std::set<std::int64_t> now;
    for (const auto& p : f.points) {
      now.insert(p.id);
      if (p.track_count == 1) {
        EXPECT_FALSE(seen.count(p.id)) << "id " << p.id << " reused";
        EXPECT_GT(p.id, max_id);
        max_id = p.id;
      } else {
        EXPECT_TRUE(alive.count(p.id)) << "id " << p.id << " came back";
      }
      seen.insert(p.id);
    }
    alive = now;
  }
}

TEST(FeatureTracker, IsDeterministic) {
  const auto imgs = slidingImages(10);
  vt::TrackerParams params;  // the EuRoC defaults, freq 10
  vt::FeatureTracker a(params, vins_tracker_test::eurocCam0());
  vt::FeatureTracker b(params, vins_tracker_test::eurocCam0());
  for (int i = 0; i < 10; ++i) {
    const auto fa = a.processImage(kT0 + i * kDt, imgs[i]);
    const auto fb = b.processImage(kT0 + i * kDt, imgs[i]);
    EXPECT_TRUE(sameFrames(fa, fb)) << "image " << i;
  }
}

TEST(FeatureTracker, MaskKeepsPointsOutOfTheBlackArea) {
  cv::Mat mask(kRows, kCols, CV_8UC1, cv::Scalar(255));
  cv::circle(mask, cv::Point(kCols / 2, kRows / 2), 150, cv::Scalar(0), cv::FILLED);
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                             vins_tracker_test::idealPinhole(), mask);
  const auto imgs = slidingImages(6);
  for (int i = 0; i < 6; ++i) {
    const auto f = tracker.processImage(kT0 + i * kDt, imgs[i]);
    ASSERT_FALSE(f.points.empty());
    if (!f.publish && i > 0) continue;
    for (const auto& p : f.points) {
      EXPECT_GT((p.uv_px - Eigen::Vector2d(kCols / 2, kRows / 2)).norm(), 149.0) << "image " << i;
    }
  }
}

TEST(FeatureTracker, FisheyeMaskIsReadFromTheConfiguredFile) {
  namespace fs = std::filesystem;
  const fs::path dir = vins_test::uniqueTempPath("vins_ft_mask_test");
  fs::create_directories(dir);
  cv::Mat mask(kRows, kCols, CV_8UC1, cv::Scalar(0));
  cv::circle(mask, cv::Point(kCols / 2, kRows / 2), 200, cv::Scalar(255), cv::FILLED);
  const std::string path = (dir / "mask.png").string();
  ASSERT_TRUE(cv::imwrite(path, mask));
  vt::TrackerParams params = vins_tracker_test::everyImageParams();
  params.fisheye = true;
  params.fisheye_mask_path = path;
  vt::FeatureTracker tracker(params, vins_tracker_test::idealPinhole());
  const auto f = tracker.processImage(kT0, slidingImages(1)[0]);
  ASSERT_FALSE(f.points.empty());
  for (const auto& p : f.points) {
    EXPECT_LT((p.uv_px - Eigen::Vector2d(kCols / 2, kRows / 2)).norm(), 201.0);
  }
  params.fisheye_mask_path = (dir / "missing.png").string();
  try {
    vt::FeatureTracker bad(params, vins_tracker_test::idealPinhole());
    ADD_FAILURE() << "missing mask accepted";
  } catch (const vins::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fisheye_mask"), std::string::npos) << e.what();
  }
  cv::Mat small(100, 100, CV_8UC1, cv::Scalar(255));
  ASSERT_TRUE(cv::imwrite(path, small));
  params.fisheye_mask_path = path;
  EXPECT_THROW(vt::FeatureTracker(params, vins_tracker_test::idealPinhole()), vins::ConfigError);
  fs::remove_all(dir);
}

TEST(FeatureTracker, RejectsImagesOfTheWrongTypeOrSize) {
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                             vins_tracker_test::idealPinhole());
  const auto imgs = slidingImages(2);
  tracker.processImage(kT0, imgs[0]);
  cv::Mat bgr(kRows, kCols, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_THROW(tracker.processImage(kT0 + kDt, bgr), std::invalid_argument);
  EXPECT_THROW(tracker.processImage(kT0 + kDt, cv::Mat(100, 100, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(tracker.processImage(kT0 + kDt, cv::Mat()), std::invalid_argument);
  // The state is untouched: the next good image tracks normally.
  const auto f = tracker.processImage(kT0 + kDt, imgs[1]);
  EXPECT_FALSE(f.restart);
  int tracked = 0;
  for (const auto& p : f.points) tracked += p.track_count == 2 ? 1 : 0;
  EXPECT_GE(tracked, 120);
}

TEST(FeatureTracker, AnyCameraModelLiftsThroughTheModel) {
  const auto cam = vins_tracker_test::fisheyeKb();
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(), cam);
  const auto imgs = slidingImages(3);
  vt::FeatureFrame f;
  for (int i = 0; i < 3; ++i) f = tracker.processImage(kT0 + i * kDt, imgs[i]);
  ASSERT_GE(f.points.size(), 100u);
  for (const auto& p : f.points) {
    const Eigen::Vector3d expected = vt::normalizedFromRay(cam->liftProjective(p.uv_px));
    EXPECT_LT((p.xyz - expected).norm(), 1e-12);
    EXPECT_LT((cam->spaceToPlane(p.xyz) - p.uv_px).norm(), 1e-6);
  }
}

TEST(FeatureTracker, DrawTracksColoursByLength) {
  vt::FeatureTracker tracker(vins_tracker_test::everyImageParams(),
                             vins_tracker_test::idealPinhole());
  const auto imgs = slidingImages(1);
  const auto f = tracker.processImage(kT0, imgs[0]);
  const cv::Mat vis = vt::drawTracks(imgs[0], f);
  EXPECT_EQ(vis.type(), CV_8UC3);
  EXPECT_EQ(vis.size(), imgs[0].size());
  const auto& p = f.points.front();
  const cv::Vec3b c = vis.at<cv::Vec3b>(cvRound(p.uv_px.y()), cvRound(p.uv_px.x()) + 2);
  EXPECT_GT(c[0], 200);  // a new track is blue (B high, R low)
  EXPECT_LT(c[2], 50);
}

TEST(FeatureTracker, ShippedFisheyeConfigLoadsItsMask) {
  const std::string config =
      std::string(VINS_SOURCE_DIR) + "/config/fisheye_example/fisheye_config.yaml";
  const vt::TrackerParams params = vt::TrackerParams::fromYaml(config);
  ASSERT_TRUE(params.fisheye);
  const cv::Mat mask = cv::imread(params.fisheye_mask_path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(mask.empty()) << params.fisheye_mask_path;
  vt::FeatureTracker tracker(params, vins::camera_models::cameraFromYaml(config));
  const auto f = tracker.processImage(kT0, slidingImages(1)[0]);
  ASSERT_FALSE(f.points.empty());
  for (const auto& p : f.points) {
    EXPECT_GT(mask.at<uint8_t>(cvRound(p.uv_px.y()), cvRound(p.uv_px.x())), 127);
  }
}
