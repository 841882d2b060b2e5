#pragma once
/// @file
/// @brief Shared fixtures of the feature-tracker tests: analytic blob images whose shifts are
/// exact, simple cameras and default parameters.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "vins/camera_models/kannala_brandt_camera.h"
#include "vins/camera_models/pinhole_camera.h"
#include "vins/feature_tracker/tracker_params.h"

namespace vins_tracker_test {

constexpr int kCols = 752;
constexpr int kRows = 480;

/// @brief One Gaussian blob of an analytic test image.
struct Blob {
  double u = 0.0, v = 0.0, sigma = 3.0, amplitude = 50.0;
};

/// @brief A field of random blobs covering the image and a margin around it (fixed seed).
inline std::vector<Blob> randomBlobs(std::uint32_t seed = 7, int count = 1400,
                                     double margin = 80.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-margin, kCols + margin);
  std::uniform_real_distribution<double> v(-margin, kRows + margin);
  std::uniform_real_distribution<double> s(2.0, 5.0);
  std::uniform_real_distribution<double> a(35.0, 90.0);
  std::bernoulli_distribution sign(0.5);
  std::vector<Blob> blobs;
  blobs.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    Blob b;
    b.u = u(rng);
    b.v = v(rng);
    b.sigma = s(rng);
    b.amplitude = sign(rng) ? a(rng) : -a(rng);
    blobs.push_back(b);
  }
  return blobs;
}

/// @brief Renders the blobs moved by (du, dv) at the pixel centres: I(p) = 128 + sum a exp(-|p -
/// c - d|^2 / 2 s^2), rounded and saturated. The shift is exact (no resampling).
inline cv::Mat blobImage(const std::vector<Blob>& blobs, double du = 0.0, double dv = 0.0) {
  cv::Mat acc(kRows, kCols, CV_64FC1, cv::Scalar(128.0));
  for (const Blob& b : blobs) {
    const double cu = b.u + du, cv_ = b.v + dv, r = 4.0 * b.sigma;
    const int u0 = std::max(0, static_cast<int>(std::floor(cu - r)));
    const int u1 = std::min(kCols - 1, static_cast<int>(std::ceil(cu + r)));
    const int v0 = std::max(0, static_cast<int>(std::floor(cv_ - r)));
    const int v1 = std::min(kRows - 1, static_cast<int>(std::ceil(cv_ + r)));
    const double inv = 1.0 / (2.0 * b.sigma * b.sigma);
    for (int y = v0; y <= v1; ++y) {
      double* row = acc.ptr<double>(y);
      for (int x = u0; x <= u1; ++x) {
        const double d2 = (x - cu) * (x - cu) + (y - cv_) * (y - cv_);
        row[x] += b.amplitude * std::exp(-d2 * inv);
      }
    }
  }
  cv::Mat out;
  acc.convertTo(out, CV_8UC1);  // rounds and saturates
  return out;
}

/// @brief Distortion-free pinhole, f = 460 px, centred.
inline std::shared_ptr<const vins::camera_models::Camera> idealPinhole() {
  vins::camera_models::PinholeParams p;
  p.camera_name = "ideal";
  p.image_width = kCols;
  p.image_height = kRows;
  p.fx = 460.0;
  p.fy = 460.0;
  p.cx = 375.5;
  p.cy = 239.5;
  return std::make_shared<vins::camera_models::PinholeCamera>(p);
}

/// @brief EuRoC MAV cam0 (pinhole radial-tangential), from the dataset's sensor.yaml.
inline std::shared_ptr<const vins::camera_models::Camera> eurocCam0() {
  vins::camera_models::PinholeParams p = vins::camera_models::eurocCam0Params();
  return std::make_shared<vins::camera_models::PinholeCamera>(p);
}

/// @brief A Kannala-Brandt fisheye on the same sensor.
inline std::shared_ptr<const vins::camera_models::Camera> fisheyeKb() {
  vins::camera_models::KannalaBrandtParams p;
  p.camera_name = "fisheye";
  p.image_width = kCols;
  p.image_height = kRows;
  p.k2 = -0.02;
  p.k3 = 0.003;
  p.k4 = -0.0004;
  p.k5 = 0.00002;
  p.mu = 340.0;
  p.mv = 339.2;
  p.u0 = 378.4;
  p.v0 = 236.9;
  return std::make_shared<vins::camera_models::KannalaBrandtCamera>(p);
}

/// @brief The EuRoC config's tracker parameters (the struct defaults), publishing every image.
inline vins::tracker::TrackerParams everyImageParams() {
  vins::tracker::TrackerParams p;
  p.freq_hz = 0.0;
  return p;
}

}  // namespace vins_tracker_test
