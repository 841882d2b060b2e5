#pragma once
/// @file
/// @brief BRIEF binary descriptors (Calonder et al., "BRIEF: Binary Robust Independent Elementary
/// Features", ECCV 2010) and the FAST corners the pose graph describes.
///
/// A descriptor is 256 intensity tests on a smoothed image: bit i is 1 when
/// I_s(p + a_i) < I_s(p + b_i), with the offset pairs (a_i, b_i) drawn once, deterministically,
/// from the isotropic Gaussian of the BRIEF paper's sampling strategy G II: every coordinate
/// ~ N(0, S^2 / 25) for a patch of side S = 48 px (sigma = 9.6 px), re-drawn when it falls outside
/// the patch (|offset| > 23 px) or when the two points of a pair coincide. The Gaussian comes from
/// std::mt19937 (whose output the C++ standard fixes) through our own Box-Muller transform (the
/// standard library's distributions differ between implementations), so the table is identical on
/// every platform; its checksum is briefPatternChecksum().
///
/// Smoothing: a 9 x 9 Gaussian kernel with sigma 2 px (as the BRIEF paper recommends), border
/// reflected (cv::BORDER_REFLECT_101), by cv::GaussianBlur. A keypoint
/// is described at its nearest pixel; points closer than kBriefMaxOffsetPx = 23 px to the image
/// border (so that some test would leave the image) are dropped: describe() returns false for
/// them.

#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace vins::pose_graph {

/// @brief 256 test bits, bit i in word i / 64 at position i % 64.
using BriefDescriptor = std::array<uint64_t, 4>;

constexpr int kBriefBits = 256;
constexpr int kBriefPatchSizePx = 48;  ///< S: side of the patch the tests are drawn in
constexpr int kBriefMaxOffsetPx = 23;  ///< largest |offset| of a test point (S / 2 - 1)

/// @brief Number of differing bits (popcount of the XOR).
///
/// Without a popcount instruction in the target (x86-64 before -mpopcnt, the Debian baseline)
/// __builtin_popcountll is a call into libgcc per word; the bit-parallel count here is about twice
/// as fast there: per word, the bit counts of each byte (at most 8), summed over the four words
/// (at most 32 per byte, no overflow), then one multiply adds the eight bytes into the top one.
inline int hammingDistance(const BriefDescriptor& a, const BriefDescriptor& b) {
#if defined(__POPCNT__)
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
#else
  auto byteCounts = [](uint64_t x) {
    x -= (x >> 1) & 0x5555555555555555ULL;
    x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
    return (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
  };
  const uint64_t bytes = byteCounts(a[0] ^ b[0]) + byteCounts(a[1] ^ b[1]) +
                         byteCounts(a[2] ^ b[2]) + byteCounts(a[3] ^ b[3]);
  return static_cast<int>((bytes * 0x0101010101010101ULL) >> 56);
#endif
}

/// @brief One intensity test: compares the pixels at offsets (ax, ay) and (bx, by).
struct BriefTest {
  int8_t ax, ay, bx, by;
};

/// @brief The fixed test pattern (generated on first use, see the file comment).
const std::array<BriefTest, kBriefBits>& briefPattern();
/// @brief FNV-1a (64 bit) of the pattern bytes ax, ay, bx, by of test 0, 1, ... 255.
uint64_t briefPatternChecksum();
/// @brief The same checksum of any table of tests.
uint64_t briefPatternChecksum(const std::array<BriefTest, kBriefBits>& tests);

/// @brief A pattern file that cannot be read or does not hold 256 valid tests.
class BriefPatternError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief A table of tests other than the built-in one, with the way the original samples it.
///
/// The original computes its descriptors with the test pairs of its `brief_pattern.yml` (an
/// OpenCV FileStorage YAML file with four integer sequences `x1`, `y1`, `x2`, `y2` of 256 values:
/// test i compares the smoothed grey at (x1[i], y1[i]) with the one at (x2[i], y2[i]) around the
/// keypoint, bit i set when the first is darker, the convention of BriefTest), and takes the test
/// pixel as the integer part of keypoint + offset: for a keypoint in the image and an integer
/// offset that is the pixel floor(keypoint) + offset (ours: the nearest pixel). A vocabulary's
/// words only mean something for descriptors made with the pattern it was trained with.
struct BriefPattern {
  std::array<BriefTest, kBriefBits> tests{};
  /// True: the keypoint's pixel is floor(x), floor(y) (the original's sampling); false: nearest.
  bool floor_keypoint = false;
  std::string source;  ///< the file read, or "built-in"

  /// @brief Largest |offset| of any test [px]: points closer than this to the border are dropped.
  int maxOffsetPx() const;
  uint64_t checksum() const { return briefPatternChecksum(tests); }
  /// @brief The built-in pattern (briefPattern()), nearest-pixel sampling.
  static BriefPattern builtIn();
};

/// @brief Reads the original's `brief_pattern.yml` (see BriefPattern). Throws BriefPatternError
/// naming the file and the problem: missing or unreadable, not YAML, a key missing or not a
/// sequence of 256 integers, an offset beyond +-127 px, a test comparing a pixel with itself.
BriefPattern loadBriefPattern(const std::string& path);
/// @brief Writes @p pattern in that format (x1, y1, x2, y2 as integer sequences); throws
/// BriefPatternError when the file cannot be written.
void saveBriefPattern(const BriefPattern& pattern, const std::string& path);

/// @brief Smoothing applied before the tests, and the tests.
struct BriefParams {
  double smoothing_sigma_px = 2.0;  ///< Gaussian sigma [px]
  int smoothing_kernel_px = 9;      ///< odd kernel side [px]
  /// The tests (null: the built-in pattern). LoopClosure sets it to its vocabulary's pattern.
  std::shared_ptr<const BriefPattern> pattern;
};

/// @brief Computes BRIEF descriptors on a smoothed mono8 image.
class BriefExtractor {
 public:
  /// @brief Throws std::invalid_argument on a non-positive sigma or an even or non-positive kernel.
  explicit BriefExtractor(const BriefParams& params = {});

  /// @brief The smoothed copy of @p image (CV_8UC1, non-empty; throws std::invalid_argument else).
  cv::Mat smooth(const cv::Mat& image) const;
  /// @brief True when every test of the built-in pattern around the nearest pixel of @p px lies
  /// in a @p width x @p height image.
  static bool inBounds(const cv::Point2f& px, int width, int height);
  /// @brief The same for this extractor's pattern and sampling.
  bool fits(const cv::Point2f& px, int width, int height) const;
  /// @brief Smallest distance of a kept point's pixel from the border [px] (the pattern's largest
  /// offset).
  int borderPx() const { return border_px_; }
  /// @brief Checksum of the tests in use (briefPatternChecksum() of the built-in ones by default).
  uint64_t patternChecksum() const;
  /// @brief Describes @p px on the smoothed image; false (and @p out untouched) when the point is
  /// out of bounds (see fits()).
  bool describe(const cv::Mat& smoothed, const cv::Point2f& px, BriefDescriptor* out) const;
  /// @brief describe() for every point of @p px: (*out)[i] is its descriptor when
  /// (*described)[i] is 1 (0: out of bounds, descriptor all zero). Returns how many were
  /// described. The pattern's offsets are computed once for all of them.
  std::size_t describeAll(const cv::Mat& smoothed, const std::vector<cv::Point2f>& px,
                          std::vector<BriefDescriptor>* out, std::vector<uint8_t>* described) const;

  const BriefParams& params() const { return params_; }

 private:
  BriefParams params_;
  int border_px_ = kBriefMaxOffsetPx;
};

/// @brief FAST corner detection (cv::FAST, non-maximum suppression) as the pose graph uses it.
struct FastParams {
  int threshold = 20;     ///< FAST intensity threshold (the original's fast_th)
  int max_corners = 500;  ///< keep the strongest this many (0: keep all)
};

/// @brief Where the last detection's weakest kept corner was: a search hint that changes only the
/// time a detection takes, never its corners.
///
/// A corner's FAST response does not depend on the threshold it was found at, and cv::FAST at
/// threshold t returns exactly the corners of a lower threshold whose response is >= t, with
/// the same non-maximum suppression among them (a weaker neighbour cannot suppress them). So
/// when the strongest max_corners of a run at the configured threshold all have a response of
/// at least t, a run at t finds the same ones. The hint starts the search at a threshold below
/// the last image's weakest kept response; with fewer than max_corners found there it runs again
/// at the configured threshold. cv::FAST alone on the generated sequences (6700 corners per image
/// at 20, the 500th at 88-98): 2.0 ms at 20, 0.64 at 60, 0.35 at 80; on EuRoC V1_01 (885, the
/// 500th at 42-46): 0.41 ms at 20, 0.26 at 40.
struct FastThresholdHint {
  int weakest_kept_response = 0;  ///< 0: no hint (run at the configured threshold)
  int runs = 0;                   ///< detections made with this hint
  int reruns = 0;                 ///< of those, the ones that had to run again at the threshold
};

/// @brief FAST corners of @p image (CV_8UC1) at least @p border_px (default kBriefMaxOffsetPx,
/// the built-in pattern's reach; BriefExtractor::borderPx() for another) from the border, the
/// strongest @p params.max_corners of them; order: response descending, then row, then column
/// (deterministic). @p hint (optional, updated) makes consecutive calls faster and leaves the
/// result unchanged (see FastThresholdHint).
std::vector<cv::Point2f> detectFastCorners(const cv::Mat& image, const FastParams& params = {},
                                           FastThresholdHint* hint = nullptr,
                                           int border_px = kBriefMaxOffsetPx);

}  // namespace vins::pose_graph
