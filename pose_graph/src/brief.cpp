#include "vins/pose_graph/brief.h"

#include <algorithm>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

namespace vins::pose_graph {
namespace {

/// Seed of the test pattern. Changing it changes every descriptor and invalidates every trained
/// vocabulary: vocabulary files store briefPatternChecksum() and refuse to load under another.
constexpr uint32_t kPatternSeed = 0x5EED0B1Eu;

/// Uniform in (0, 1) from one 32-bit draw: (x + 0.5) / 2^32.
double uniformOpen(std::mt19937& rng) { return (static_cast<double>(rng()) + 0.5) / 4294967296.0; }

/// One N(0, sigma^2) coordinate rounded to a pixel offset, re-drawn until |offset| <= max.
/// Box-Muller (cosine branch only, so each value costs two draws: simple and reproducible).
int drawOffset(std::mt19937& rng, double sigma) {
  constexpr double kTwoPi = 6.283185307179586476925;
  for (;;) {
    const double u1 = uniformOpen(rng);
    const double u2 = uniformOpen(rng);
    const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
    const long v = std::lround(sigma * z);
    if (v >= -kBriefMaxOffsetPx && v <= kBriefMaxOffsetPx) return static_cast<int>(v);
  }
}

std::array<BriefTest, kBriefBits> makePattern() {
  std::mt19937 rng(kPatternSeed);
  const double sigma = kBriefPatchSizePx / 5.0;  // G II: variance S^2 / 25
  std::array<BriefTest, kBriefBits> pattern{};
  for (BriefTest& t : pattern) {
    for (;;) {
      const int ax = drawOffset(rng, sigma), ay = drawOffset(rng, sigma);
      const int bx = drawOffset(rng, sigma), by = drawOffset(rng, sigma);
      if (ax == bx && ay == by) continue;  // a pixel compared with itself carries no information
      t = BriefTest{static_cast<int8_t>(ax), static_cast<int8_t>(ay), static_cast<int8_t>(bx),
                    static_cast<int8_t>(by)};
      break;
    }
  }
  return pattern;
}

}  // namespace

const std::array<BriefTest, kBriefBits>& briefPattern() {
  static const std::array<BriefTest, kBriefBits> pattern = makePattern();
  return pattern;
}

uint64_t briefPatternChecksum() {
  uint64_t h = 14695981039346656037ull;  // FNV-1a 64 offset basis
  auto mix = [&h](int8_t v) {
    h ^= static_cast<uint8_t>(v);
    h *= 1099511628211ull;  // FNV prime
  };
  for (const BriefTest& t : briefPattern()) {
    mix(t.ax);
    mix(t.ay);
    mix(t.bx);
    mix(t.by);
  }
  return h;
}

namespace {

const BriefParams& checked(const BriefParams& params) {
  if (!(params.smoothing_sigma_px > 0.0)) {
    throw std::invalid_argument("BriefExtractor: smoothing_sigma_px must be > 0");
  }
  if (params.smoothing_kernel_px <= 0 || params.smoothing_kernel_px % 2 == 0) {
    throw std::invalid_argument("BriefExtractor: smoothing_kernel_px must be odd and > 0");
  }
  return params;
}

}  // namespace

BriefExtractor::BriefExtractor(const BriefParams& params)
    : params_(checked(params)) {}

cv::Mat BriefExtractor::smooth(const cv::Mat& image) const {
  if (image.empty() || image.type() != CV_8UC1) {
    throw std::invalid_argument("BriefExtractor::smooth: expected a non-empty CV_8UC1 image");
  }
  cv::Mat smoothed;
  const cv::Size kernel(params_.smoothing_kernel_px, params_.smoothing_kernel_px);
  cv::GaussianBlur(image, smoothed, kernel, params_.smoothing_sigma_px, params_.smoothing_sigma_px,
                   cv::BORDER_REFLECT_101);
  return smoothed;
}

bool BriefExtractor::inBounds(const cv::Point2f& px, int width, int height) {
  if (!std::isfinite(px.x) || !std::isfinite(px.y)) return false;
  const long x = std::lround(px.x), y = std::lround(px.y);
  return x >= kBriefMaxOffsetPx && y >= kBriefMaxOffsetPx && x < width - kBriefMaxOffsetPx &&
         y < height - kBriefMaxOffsetPx;
}

namespace {

/// The pattern's two pixels per test as offsets from the centre in a row step of @p step bytes.
struct PatternOffsets {
  std::array<std::ptrdiff_t, kBriefBits> a;
  std::array<std::ptrdiff_t, kBriefBits> b;
};

PatternOffsets patternOffsets(std::size_t step) {
  const auto& pattern = briefPattern();
  const auto row = static_cast<std::ptrdiff_t>(step);
  PatternOffsets o;
  for (int i = 0; i < kBriefBits; ++i) {
    o.a[static_cast<std::size_t>(i)] = pattern[static_cast<std::size_t>(i)].ay * row +
                                       pattern[static_cast<std::size_t>(i)].ax;
    o.b[static_cast<std::size_t>(i)] = pattern[static_cast<std::size_t>(i)].by * row +
                                       pattern[static_cast<std::size_t>(i)].bx;
  }
  return o;
}

/// Test i sets bit i % 64 of word i / 64 when the smoothed grey at its first pixel is below the
/// one at its second; branch-free, one word at a time.
BriefDescriptor describeAt(const uint8_t* centre, const PatternOffsets& o) {
  BriefDescriptor d{0, 0, 0, 0};
  for (int w = 0; w < 4; ++w) {
    uint64_t bits = 0;
    for (int k = 0; k < 64; ++k) {
      const std::size_t i = static_cast<std::size_t>(w * 64 + k);
      bits |= static_cast<uint64_t>(centre[o.a[i]] < centre[o.b[i]]) << k;
    }
    d[static_cast<std::size_t>(w)] = bits;
  }
  return d;
}

const uint8_t* centreOf(const cv::Mat& smoothed, const cv::Point2f& px) {
  const int x = static_cast<int>(std::lround(px.x));
  const int y = static_cast<int>(std::lround(px.y));
  return smoothed.ptr<uint8_t>(y) + x;
}

}  // namespace

bool BriefExtractor::describe(const cv::Mat& smoothed, const cv::Point2f& px,
                              BriefDescriptor* out) const {
  if (!inBounds(px, smoothed.cols, smoothed.rows)) return false;
  *out = describeAt(centreOf(smoothed, px), patternOffsets(smoothed.step[0]));
  return true;
}

std::size_t BriefExtractor::describeAll(const cv::Mat& smoothed, const std::vector<cv::Point2f>& px,
                                        std::vector<BriefDescriptor>* out,
                                        std::vector<uint8_t>* described) const {
  out->assign(px.size(), BriefDescriptor{0, 0, 0, 0});
  described->assign(px.size(), 0);
  const PatternOffsets offsets = patternOffsets(smoothed.step[0]);
  std::size_t n = 0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    if (!inBounds(px[i], smoothed.cols, smoothed.rows)) continue;
    (*out)[i] = describeAt(centreOf(smoothed, px[i]), offsets);
    (*described)[i] = 1;
    ++n;
  }
  return n;
}

std::vector<cv::Point2f> detectFastCorners(const cv::Mat& image, const FastParams& params,
                                           FastThresholdHint* hint) {
  if (image.empty() || image.type() != CV_8UC1) {
    throw std::invalid_argument("detectFastCorners: expected a non-empty CV_8UC1 image");
  }
  const auto detectInBounds = [&](int threshold) {
    std::vector<cv::KeyPoint> keypoints;
    cv::FAST(image, keypoints, threshold, /*nonmaxSuppression=*/true);
    keypoints.erase(std::remove_if(keypoints.begin(), keypoints.end(),
                                   [&](const cv::KeyPoint& k) {
                                     return !BriefExtractor::inBounds(k.pt, image.cols, image.rows);
                                   }),
                    keypoints.end());
    return keypoints;
  };
  std::vector<cv::KeyPoint> keypoints;
  const bool capped = params.max_corners > 0;
  bool found = false;
  if (hint != nullptr) ++hint->runs;
  if (hint != nullptr && capped && hint->weakest_kept_response > params.threshold) {
    // Three quarters of the way from the threshold to the last image's weakest kept corner:
    // images in a sequence change slowly, so this nearly always still finds max_corners.
    const int start = params.threshold + (hint->weakest_kept_response - params.threshold) * 3 / 4;
    keypoints = detectInBounds(start);
    found = static_cast<int>(keypoints.size()) >= params.max_corners;
    if (!found) ++hint->reruns;
  }
  if (!found) keypoints = detectInBounds(params.threshold);
  const auto stronger = [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    if (a.response != b.response) return a.response > b.response;
    if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
    return a.pt.x < b.pt.x;
  };
  // A total order (no two corners share a pixel), so sorting only the strongest max_corners gives
  // the same list as sorting them all.
  if (capped && static_cast<int>(keypoints.size()) > params.max_corners) {
    const auto keep = keypoints.begin() + params.max_corners;
    std::nth_element(keypoints.begin(), keep, keypoints.end(), stronger);
    keypoints.erase(keep, keypoints.end());
  }
  std::sort(keypoints.begin(), keypoints.end(), stronger);
  if (hint != nullptr) {
    hint->weakest_kept_response = capped && static_cast<int>(keypoints.size()) == params.max_corners
                                      ? static_cast<int>(keypoints.back().response)
                                      : 0;
  }
  std::vector<cv::Point2f> out;
  out.reserve(keypoints.size());
  for (const cv::KeyPoint& k : keypoints) out.push_back(k.pt);
  return out;
}

}  // namespace vins::pose_graph
