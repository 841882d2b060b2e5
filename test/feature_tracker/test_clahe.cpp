// vins::tracker::Clahe against cv::CLAHE: the same bytes on analytic, rendered, noise and (when
// present) real EuRoC images, for the tracker's settings and for other clip limits, grids and
// image sizes (grids that do not divide the image, tiles of one pixel, image views).
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "render_test_helpers.h"
#include "tracker_test_helpers.h"
#include "vins/feature_tracker/clahe.h"
#include "vins/feature_tracker/tracker_steps.h"
#include "vins/render/renderer.h"

namespace vt = vins::tracker;

namespace {

cv::Mat opencvClahe(const cv::Mat& img, double clip, int tiles_x, int tiles_y) {
  cv::Mat out;
  cv::createCLAHE(clip, cv::Size(tiles_x, tiles_y))->apply(img, out);
  return out;
}

cv::Mat ours(const cv::Mat& img, double clip, int tiles_x, int tiles_y) {
  vt::Clahe clahe(clip, tiles_x, tiles_y);
  cv::Mat out;
  clahe.apply(img, &out);
  return out;
}

/// Number of pixels where the two differ (0 when equal; -1 when size or type differ).
int differing(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return -1;
  cv::Mat ne;
  cv::compare(a, b, ne, cv::CMP_NE);
  return cv::countNonZero(ne);
}

cv::Mat noiseImage(cv::Size size, std::uint32_t seed, int lo, int hi) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(lo, hi);
  cv::Mat m(size, CV_8UC1);
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(u(rng));
  }
  return m;
}

std::vector<cv::Mat> testImages() {
  std::vector<cv::Mat> images;
  images.push_back(vins_tracker_test::blobImage(vins_tracker_test::randomBlobs()));
  cv::Mat dull;
  images.back().convertTo(dull, CV_8UC1, 0.2, 100.0);  // low contrast: every bin clipped
  images.push_back(dull);
  vins::render::SceneParams scene_params;
  scene_params.seed = 2;
  auto scene = std::make_shared<vins::render::Scene>(scene_params);
  const vins::render::Renderer renderer(scene, vins_render_test::eurocCam0());
  const Eigen::Vector3d centre = 0.5 * (scene_params.free_min_w + scene_params.free_max_w);
  vins::render::FrameOptions opt;
  opt.noise_sigma = 1.0;
  images.push_back(renderer.render(vins_render_test::lookPose(centre, 0.7, -0.2), opt, nullptr));
  images.push_back(noiseImage(cv::Size(752, 480), 1, 0, 255));
  images.push_back(noiseImage(cv::Size(752, 480), 2, 120, 124));  // five grey levels
  images.push_back(cv::Mat(480, 752, CV_8UC1, cv::Scalar(77)));   // flat: one bin per tile
  const std::string euroc = std::string(VINS_SHARED_DATA_DIR) + "/euroc_micro_v1_01/mav0/cam0/data";
  if (std::filesystem::exists(euroc)) {
    int n = 0;
    for (const auto& entry : std::filesystem::directory_iterator(euroc)) {
      if (n++ == 12) break;
      images.push_back(cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE));
    }
  }
  return images;
}

}  // namespace

TEST(Clahe, TrackerSettingsGiveOpenCVsBytes) {
  const std::vector<cv::Mat> images = testImages();
  ASSERT_GE(images.size(), 6u);
  for (std::size_t i = 0; i < images.size(); ++i) {
    const cv::Mat ref = opencvClahe(images[i], 3.0, 8, 8);
    EXPECT_EQ(differing(ours(images[i], 3.0, 8, 8), ref), 0) << "image " << i;
    EXPECT_EQ(differing(vt::equalizeClahe(images[i]), ref), 0) << "image " << i;
  }
}

TEST(Clahe, OtherClipLimitsAndGridsGiveOpenCVsBytes) {
  const std::vector<cv::Mat> images = testImages();
  struct Setting {
    double clip;
    int tx, ty;
  };
  // No clipping, a clip below one pixel per bin (raised to 1), OpenCV's default 40, grids that
  // leave a remainder, one tile, a tall grid.
  for (const Setting s : {Setting{0.0, 8, 8}, Setting{0.001, 8, 8}, Setting{40.0, 8, 8},
                          Setting{2.0, 5, 7}, Setting{3.0, 1, 1}, Setting{3.0, 3, 16}}) {
    for (std::size_t i = 0; i < 4; ++i) {
      EXPECT_EQ(differing(ours(images[i], s.clip, s.tx, s.ty), opencvClahe(images[i], s.clip, s.tx, s.ty)),
                0)
          << "image " << i << " clip " << s.clip << " grid " << s.tx << "x" << s.ty;
    }
  }
}

TEST(Clahe, AwkwardSizesAndViewsGiveOpenCVsBytes) {
  cv::Mat big;
  cv::resize(vins_tracker_test::blobImage(vins_tracker_test::randomBlobs()), big,
             cv::Size(800, 520));
  // Sizes the grid does not divide (one side or both), narrower than four pixels per row, and
  // smaller than the grid itself (one-pixel tiles after reflection).
  for (const cv::Size size : {cv::Size(753, 481), cv::Size(752, 481), cv::Size(101, 37),
                              cv::Size(3, 9), cv::Size(5, 3), cv::Size(1, 1), cv::Size(640, 480)}) {
    const cv::Mat img = big(cv::Rect(17, 11, size.width, size.height)).clone();
    EXPECT_EQ(differing(ours(img, 3.0, 8, 8), opencvClahe(img, 3.0, 8, 8)), 0)
        << size.width << "x" << size.height;
  }
  // A view into a larger image (row stride larger than the width).
  const cv::Mat view = big(cv::Rect(40, 30, 400, 320));
  ASSERT_FALSE(view.isContinuous());
  EXPECT_EQ(differing(ours(view, 3.0, 8, 8), opencvClahe(view, 3.0, 8, 8)), 0);
}

TEST(Clahe, ReusesItsOutputAndRejectsBadInput) {
  const cv::Mat a = vins_tracker_test::blobImage(vins_tracker_test::randomBlobs());
  const cv::Mat b = noiseImage(a.size(), 3, 0, 255);
  vt::Clahe clahe(3.0, 8, 8);
  cv::Mat out;
  clahe.apply(a, &out);
  const std::uint8_t* data = out.data;
  clahe.apply(b, &out);  // same size: written in place, and nothing of the first image remains
  EXPECT_EQ(out.data, data);
  EXPECT_EQ(differing(out, opencvClahe(b, 3.0, 8, 8)), 0);
  cv::Mat small = a(cv::Rect(0, 0, 99, 51)).clone();
  clahe.apply(small, &out);  // another size after a first one
  EXPECT_EQ(differing(out, opencvClahe(small, 3.0, 8, 8)), 0);

  cv::Mat colour(10, 10, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_THROW(clahe.apply(colour, &out), std::invalid_argument);
  EXPECT_THROW(clahe.apply(cv::Mat(), &out), std::invalid_argument);
  cv::Mat same = a.clone();
  EXPECT_THROW(clahe.apply(same, &same), std::invalid_argument);
  EXPECT_THROW(vt::Clahe(3.0, 0, 8), std::invalid_argument);
}
