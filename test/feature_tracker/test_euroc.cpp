// The tracker on the real EuRoC V1_01 cam0 images (95 images, 20 Hz; the MAV is nearly still).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/feature_tracker/feature_tracker.h"

namespace vt = vins::tracker;

namespace {

const std::string kCamDir = std::string(VINS_SHARED_DATA_DIR) + "/euroc_micro_v1_01/mav0/cam0";
const std::string kConfig = std::string(VINS_SOURCE_DIR) + "/config/euroc/euroc_config.yaml";

struct Images {
  std::vector<std::int64_t> t_ns;
  std::vector<cv::Mat> mono;
};

Images loadImages() {
  Images out;
  std::ifstream in(kCamDir + "/data.csv");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t comma = line.find(',');
    std::string name = line.substr(comma + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    out.t_ns.push_back(std::stoll(line.substr(0, comma)));
    out.mono.push_back(cv::imread(kCamDir + "/data/" + name, cv::IMREAD_GRAYSCALE));
  }
  return out;
}

#define SKIP_WITHOUT_EUROC()                                                          \
  if (!std::filesystem::exists(kCamDir + "/data.csv")) {                              \
    GTEST_SKIP() << "real EuRoC images not found at " << kCamDir                      \
                 << " (VINS_SHARED_DATA_DIR); the test needs the shared data folder"; \
  }

std::vector<vt::FeatureFrame> run(const Images& imgs, const vt::TrackerParams& params,
                                  int* ransac_rejected = nullptr) {
  vt::FeatureTracker tracker(params, vins::camera_models::cameraFromYaml(kConfig));
  std::vector<vt::FeatureFrame> frames;
  int rejected = 0;
  for (std::size_t i = 0; i < imgs.mono.size(); ++i) {
    frames.push_back(tracker.processImage(imgs.t_ns[i], imgs.mono[i]));
    rejected += tracker.lastTimings().ransac_rejected;
  }
  if (ransac_rejected) *ransac_rejected = rejected;
  return frames;
}

}  // namespace

TEST(EurocImages, TracksSurviveCountStaysNearMaxAndIdsAreNeverReused) {
  SKIP_WITHOUT_EUROC();
  const Images imgs = loadImages();
  ASSERT_EQ(imgs.mono.size(), 95u);
  for (const cv::Mat& m : imgs.mono) ASSERT_FALSE(m.empty());
  const vt::TrackerParams params = vt::TrackerParams::fromYaml(kConfig);
  int rejected = 0;
  const std::vector<vt::FeatureFrame> frames = run(imgs, params, &rejected);

  // Publishing: never the first image; 94 more images at 20 Hz with freq 10, and VINS-Mono's rule
  // settles just under 10.5 Hz (see PublishGate).
  EXPECT_FALSE(frames.front().publish);
  int published = 0;
  for (const auto& f : frames) {
    published += f.publish ? 1 : 0;
    EXPECT_FALSE(f.restart);
  }
  EXPECT_GE(published, 47);
  EXPECT_LE(published, 50);

  // Counts on published images.
  double sum_all = 0.0, sum_pub = 0.0;
  int min_all = 1 << 30;
  for (const auto& f : frames) {
    if (!f.publish) continue;
    int pub = 0;
    for (const auto& p : f.points) pub += vt::isPublishable(p) ? 1 : 0;
    sum_all += static_cast<double>(f.points.size());
    sum_pub += pub;
    min_all = std::min(min_all, static_cast<int>(f.points.size()));
  }
  const double mean_all = sum_all / published, mean_pub = sum_pub / published;
  EXPECT_GE(mean_all, 0.95 * params.max_cnt);
  EXPECT_GE(min_all, static_cast<int>(0.9 * params.max_cnt));
  EXPECT_GE(mean_pub, 0.85 * params.max_cnt);

  // Survival of the first image's tracks; track lengths.
  std::set<std::int64_t> first_ids;
  for (const auto& p : frames.front().points) first_ids.insert(p.id);
  int survivors = 0;
  for (const auto& p : frames.back().points) survivors += first_ids.count(p.id) ? 1 : 0;
  const double survival = static_cast<double>(survivors) / static_cast<double>(first_ids.size());
  EXPECT_GE(survival, 0.5);
  std::map<std::int64_t, int> length;
  for (const auto& f : frames) {
    for (const auto& p : f.points) length[p.id] = p.track_count;
  }
  double mean_len = 0.0;
  for (const auto& [id, n] : length) mean_len += n;
  mean_len /= static_cast<double>(length.size());

  // Ids: a new id is larger than every earlier one; an id that disappears never comes back.
  std::set<std::int64_t> alive, dead;
  std::int64_t max_id = -1;
  for (const auto& f : frames) {
    std::set<std::int64_t> now;
    for (const auto& p : f.points) {
      now.insert(p.id);
      ASSERT_FALSE(dead.count(p.id)) << "id " << p.id << " reused";
      if (p.track_count == 1) {
        ASSERT_GT(p.id, max_id);
        max_id = p.id;
      } else {
        ASSERT_TRUE(alive.count(p.id));
      }
    }
    for (std::int64_t id : alive) {
      if (!now.count(id)) dead.insert(id);
    }
    alive = now;
  }
  std::printf(
      "[ metric ] EuRoC V1_01 cam0, 95 images: %d published; points per published image "
      "mean %.1f (min %d), with track count >= 2 mean %.1f; %d of %zu first-image tracks "
      "(%.0f %%) alive at image 95; %zu ids, mean track length %.1f images; %d RANSAC "
      "rejections\n",
      published, mean_all, min_all, mean_pub, survivors, first_ids.size(), 100.0 * survival,
      length.size(), mean_len, rejected);
}

TEST(EurocImages, SameImagesGiveTheSameFrames) {
  SKIP_WITHOUT_EUROC();
  Images imgs = loadImages();
  imgs.mono.resize(30);
  imgs.t_ns.resize(30);
  const vt::TrackerParams params = vt::TrackerParams::fromYaml(kConfig);
  const auto a = run(imgs, params);
  const auto b = run(imgs, params);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].points.size(), b[i].points.size()) << "image " << i;
    for (std::size_t k = 0; k < a[i].points.size(); ++k) {
      EXPECT_EQ(a[i].points[k].id, b[i].points[k].id);
      EXPECT_EQ(a[i].points[k].uv_px, b[i].points[k].uv_px);
      EXPECT_EQ(a[i].points[k].velocity_per_s, b[i].points[k].velocity_per_s);
    }
  }
}
