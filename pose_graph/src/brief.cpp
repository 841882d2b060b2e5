#include "vins/pose_graph/brief.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <opencv2/core/persistence.hpp>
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

uint64_t briefPatternChecksum(const std::array<BriefTest, kBriefBits>& tests) {
  uint64_t h = 14695981039346656037ull;  // FNV-1a 64 offset basis
  auto mix = [&h](int8_t v) {
    h ^= static_cast<uint8_t>(v);
    h *= 1099511628211ull;  // FNV prime
  };
  for (const BriefTest& t : tests) {
    mix(t.ax);
    mix(t.ay);
    mix(t.bx);
    mix(t.by);
  }
  return h;
}

uint64_t briefPatternChecksum() {
  static const uint64_t checksum = briefPatternChecksum(briefPattern());
  return checksum;
}

int BriefPattern::maxOffsetPx() const {
  int m = 0;
  for (const BriefTest& t : tests) {
    m = std::max({m, std::abs(int{t.ax}), std::abs(int{t.ay}), std::abs(int{t.bx}),
                  std::abs(int{t.by})});
  }
  return m;
}

BriefPattern BriefPattern::builtIn() {
  BriefPattern p;
  p.tests = briefPattern();
  p.floor_keypoint = false;
  p.source = "built-in";
  return p;
}

namespace {

constexpr const char* kPatternKeys[4] = {"x1", "y1", "x2", "y2"};

}  // namespace

BriefPattern loadBriefPattern(const std::string& path) {
  const std::string where = "BRIEF pattern file " + path + ": ";
  if (!std::ifstream(path).good()) throw BriefPatternError(where + "cannot be opened");
  std::array<std::vector<int>, 4> values;
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) throw BriefPatternError(where + "not an OpenCV YAML/XML file");
    for (int k = 0; k < 4; ++k) {
      const cv::FileNode node = fs[kPatternKeys[k]];
      if (node.empty() || node.isNone()) {
        throw BriefPatternError(where + "no key '" + kPatternKeys[k] + "'");
      }
      if (!node.isSeq()) {
        throw BriefPatternError(where + "'" + kPatternKeys[k] + "' is not a sequence");
      }
      if (node.size() != static_cast<size_t>(kBriefBits)) {
        throw BriefPatternError(where + "'" + kPatternKeys[k] + "' has " +
                                std::to_string(node.size()) + " values, expected " +
                                std::to_string(kBriefBits));
      }
      for (size_t i = 0; i < node.size(); ++i) {
        const cv::FileNode v = node[static_cast<int>(i)];
        if (!v.isInt()) {
          throw BriefPatternError(where + "'" + kPatternKeys[k] + "'[" + std::to_string(i) +
                                  "] is not an integer");
        }
        values[static_cast<size_t>(k)].push_back(static_cast<int>(v));
      }
    }
  } catch (const cv::Exception& e) {
    throw BriefPatternError(where + "cannot be parsed (" + e.msg + ")");
  }
  BriefPattern p;
  p.floor_keypoint = true;
  p.source = path;
  for (size_t i = 0; i < static_cast<size_t>(kBriefBits); ++i) {
    int v[4];
    for (size_t k = 0; k < 4; ++k) {
      v[k] = values[k][i];
      if (v[k] < -127 || v[k] > 127) {
        throw BriefPatternError(where + "'" + kPatternKeys[k] + "'[" + std::to_string(i) +
                                "] = " + std::to_string(v[k]) + " is beyond +-127 px");
      }
    }
    if (v[0] == v[2] && v[1] == v[3]) {
      throw BriefPatternError(where + "test " + std::to_string(i) +
                              " compares a pixel with itself");
    }
    p.tests[i] = BriefTest{static_cast<int8_t>(v[0]), static_cast<int8_t>(v[1]),
                           static_cast<int8_t>(v[2]), static_cast<int8_t>(v[3])};
  }
  return p;
}

void saveBriefPattern(const BriefPattern& pattern, const std::string& path) {
  std::array<std::vector<int>, 4> values;
  for (const BriefTest& t : pattern.tests) {
    values[0].push_back(t.ax);
    values[1].push_back(t.ay);
    values[2].push_back(t.bx);
    values[3].push_back(t.by);
  }
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) {
      throw BriefPatternError("BRIEF pattern file " + path + ": cannot be written");
    }
    for (size_t k = 0; k < 4; ++k) fs << kPatternKeys[k] << values[k];
  } catch (const cv::Exception& e) {
    throw BriefPatternError("BRIEF pattern file " + path + ": cannot be written (" + e.msg + ")");
  }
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
    : params_(checked(params)),
      border_px_(params_.pattern ? std::max(1, params_.pattern->maxOffsetPx())
                                 : kBriefMaxOffsetPx) {}

uint64_t BriefExtractor::patternChecksum() const {
  return params_.pattern ? params_.pattern->checksum() : briefPatternChecksum();
}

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

/// The pixel a keypoint is described at: nearest, or the original's floor (see BriefPattern).
cv::Point keypointPixel(const cv::Point2f& px, bool floor_keypoint) {
  if (floor_keypoint) {
    return {static_cast<int>(std::floor(px.x)), static_cast<int>(std::floor(px.y))};
  }
  return {static_cast<int>(std::lround(px.x)), static_cast<int>(std::lround(px.y))};
}

}  // namespace

bool BriefExtractor::fits(const cv::Point2f& px, int width, int height) const {
  if (!std::isfinite(px.x) || !std::isfinite(px.y)) return false;
  if (std::abs(px.x) > 1e8f || std::abs(px.y) > 1e8f) return false;
  const bool floor_keypoint = params_.pattern && params_.pattern->floor_keypoint;
  const cv::Point p = keypointPixel(px, floor_keypoint);
  return p.x >= border_px_ && p.y >= border_px_ && p.x < width - border_px_ &&
         p.y < height - border_px_;
}

namespace {

/// The pattern's two pixels per test as offsets from the centre in a row step of @p step bytes.
struct PatternOffsets {
  std::array<std::ptrdiff_t, kBriefBits> a;
  std::array<std::ptrdiff_t, kBriefBits> b;
};

PatternOffsets patternOffsets(const std::array<BriefTest, kBriefBits>& pattern, std::size_t step) {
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

const uint8_t* centreOf(const cv::Mat& smoothed, const cv::Point2f& px, bool floor_keypoint) {
  const cv::Point p = keypointPixel(px, floor_keypoint);
  return smoothed.ptr<uint8_t>(p.y) + p.x;
}

}  // namespace

bool BriefExtractor::describe(const cv::Mat& smoothed, const cv::Point2f& px,
                              BriefDescriptor* out) const {
  if (!fits(px, smoothed.cols, smoothed.rows)) return false;
  const bool floor_keypoint = params_.pattern && params_.pattern->floor_keypoint;
  const auto& tests = params_.pattern ? params_.pattern->tests : briefPattern();
  *out =
      describeAt(centreOf(smoothed, px, floor_keypoint), patternOffsets(tests, smoothed.step[0]));
  return true;
}

std::size_t BriefExtractor::describeAll(const cv::Mat& smoothed, const std::vector<cv::Point2f>& px,
                                        std::vector<BriefDescriptor>* out,
                                        std::vector<uint8_t>* described) const {
  out->assign(px.size(), BriefDescriptor{0, 0, 0, 0});
  described->assign(px.size(), 0);
  const bool floor_keypoint = params_.pattern && params_.pattern->floor_keypoint;
  const PatternOffsets offsets =
      patternOffsets(params_.pattern ? params_.pattern->tests : briefPattern(), smoothed.step[0]);
  std::size_t n = 0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    if (!fits(px[i], smoothed.cols, smoothed.rows)) continue;
    (*out)[i] = describeAt(centreOf(smoothed, px[i], floor_keypoint), offsets);
    (*described)[i] = 1;
    ++n;
  }
  return n;
}

std::vector<cv::Point2f> detectFastCorners(const cv::Mat& image, const FastParams& params,
                                           FastThresholdHint* hint, int border_px) {
  if (image.empty() || image.type() != CV_8UC1) {
    throw std::invalid_argument("detectFastCorners: expected a non-empty CV_8UC1 image");
  }
  const auto detectInBounds = [&](int threshold) {
    std::vector<cv::KeyPoint> keypoints;
    cv::FAST(image, keypoints, threshold, /*nonmaxSuppression=*/true);
    keypoints.erase(std::remove_if(keypoints.begin(), keypoints.end(),
                                   [&](const cv::KeyPoint& k) {
                                     // FAST corners are whole pixels: nearest = floor
                                     const int x = static_cast<int>(std::lround(k.pt.x));
                                     const int y = static_cast<int>(std::lround(k.pt.y));
                                     return x < border_px || y < border_px ||
                                            x >= image.cols - border_px ||
                                            y >= image.rows - border_px;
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
