#include "vins/pose_graph/gaussian_smoothing.h"

#include <cstdint>
#include <cstring>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <utility>

#include "vins/common/avx2_dispatch.h"

namespace vins::pose_graph {
namespace {

/// cv::BORDER_REFLECT_101 for |i - clamp| < n (one reflection is enough: n > the kernel radius).
inline int reflect101(int i, int n) {
  if (i < 0) return -i;
  if (i >= n) return 2 * n - 2 - i;
  return i;
}

/// Eight float lanes (GCC / Clang vector extensions; one AVX2 register, two SSE2 ones).
typedef float F8 __attribute__((vector_size(32)));
typedef std::int32_t I8 __attribute__((vector_size(32)));

/// Adds t * p[0..8) to *acc (by pointer: a vector argument or result of a function not built
/// for AVX would change the ABI).
inline void addScaled(float t, const float* p, F8* acc) {
  F8 v;
  std::memcpy(&v, p, sizeof(v));
  *acc += t * v;
}

/// Adds t * (p[0..8) + q[0..8)) to *acc: two taps of a symmetric kernel with one product.
inline void addScaledPair(float t, const float* p, const float* q, F8* acc) {
  F8 u;
  F8 v;
  std::memcpy(&u, p, sizeof(u));
  std::memcpy(&v, q, sizeof(v));
  *acc += t * (u + v);
}

/// Eight-lane vectors per step of the passes: independent sums, so that the additions of one
/// wait for the previous ones of its own vector only.
constexpr int kVectors = 4;

/// The sums of columns [x, x + 8 V) of a pass: acc[v] = sum_i taps[i] at(i) + x + 8 v, with
/// at(i) the i-th source (a column offset or a row) and the kernel symmetric.
template <int V, typename Source>
inline void sumBlock(const float* taps, int k, int x, const Source& at, F8 (&acc)[V]) {
  const int r = k / 2;
  for (int v = 0; v < V; ++v) {
    acc[v] = F8{};
    addScaled(taps[r], at(r) + x + 8 * v, &acc[v]);
  }
  for (int i = 0; i < r; ++i) {
    const float* p = at(i) + x;
    const float* q = at(k - 1 - i) + x;
    for (int v = 0; v < V; ++v) addScaledPair(taps[i], p + 8 * v, q + 8 * v, &acc[v]);
  }
}

/// dst[x] = sum_j taps[j] row(x + j - k / 2), x in [0, n): the row pass, through @p padded
/// (n + k - 1 floats: the row in float, reflected at both ends). Exact in float (integers below
/// 2^24). Compiled for AVX2 and for the baseline, chosen at load time.
VINS_CLONES_AVX2 void filterRow(const std::uint8_t* row, const float* taps, int k, int n,
                                float* __restrict padded, float* __restrict dst) {
  const int radius = k / 2;
  for (int x = 0; x < n; ++x) padded[radius + x] = row[x];
  for (int i = 1; i <= radius; ++i) {
    padded[radius - i] = row[reflect101(-i, n)];
    padded[radius + n - 1 + i] = row[reflect101(n - 1 + i, n)];
  }
  const float* src = padded;
  const auto at = [src](int j) { return src + j; };
  int x = 0;
  for (; x + 8 * kVectors <= n; x += 8 * kVectors) {
    F8 acc[kVectors];
    sumBlock<kVectors>(taps, k, x, at, acc);
    std::memcpy(dst + x, acc, sizeof(acc));
  }
  for (; x + 8 <= n; x += 8) {
    F8 acc[1];
    sumBlock<1>(taps, k, x, at, acc);
    std::memcpy(dst + x, acc, sizeof(acc));
  }
  for (; x < n; ++x) {
    float acc = taps[0] * src[x];
    for (int j = 1; j < k; ++j) acc += taps[j] * src[x + j];
    dst[x] = acc;
  }
}

/// out[x] = (sum_i taps[i] rows[i][x] + 2^15) >> 16: the column pass and OpenCV's rounding of
/// its 16-fraction-bit sum to 8 bits (through @p sums, whose narrowing loop the compiler
/// vectorizes: narrowing a vector variable lane by lane it does not).
VINS_CLONES_AVX2 void filterColumns(const float* const* rows, const float* taps, int k, int n,
                                    std::int32_t* __restrict sums, std::uint8_t* __restrict out) {
  const auto at = [rows](int i) { return rows[i]; };
  const auto round = [](const F8& acc, std::int32_t* dst) {
    const I8 v = __builtin_convertvector(acc + 32768.0f, I8) >> 16;
    std::memcpy(dst, &v, sizeof(v));
  };
  int x = 0;
  for (; x + 8 * kVectors <= n; x += 8 * kVectors) {
    F8 acc[kVectors];
    sumBlock<kVectors>(taps, k, x, at, acc);
    for (int v = 0; v < kVectors; ++v) round(acc[v], sums + x + 8 * v);
  }
  for (; x + 8 <= n; x += 8) {
    F8 acc[1];
    sumBlock<1>(taps, k, x, at, acc);
    round(acc[0], sums + x);
  }
  for (; x < n; ++x) {
    float acc = taps[0] * rows[0][x];
    for (int i = 1; i < k; ++i) acc += taps[i] * rows[i][x];
    sums[x] = static_cast<std::int32_t>(acc + 32768.0f) >> 16;
  }
  for (x = 0; x < n; ++x) out[x] = static_cast<std::uint8_t>(sums[x]);
}

}  // namespace

GaussianSmoother::GaussianSmoother(int kernel_px, double sigma_px)
    : kernel_px_(kernel_px), sigma_px_(sigma_px) {
  if (kernel_px <= 0 || kernel_px % 2 == 0 || !(sigma_px > 0.0)) {
    throw std::invalid_argument("GaussianSmoother: the kernel must be odd and > 0, sigma > 0");
  }
  // Reading and checking the kernel takes about 0.1 ms, and extractKeyframeFeatures builds a
  // BriefExtractor, so a smoother, per keyframe: the outcome is kept per (kernel, sigma).
  static std::mutex mutex;
  static std::map<std::pair<int, double>, std::vector<float>> known;
  const std::lock_guard<std::mutex> lock(mutex);
  const auto key = std::make_pair(kernel_px, sigma_px);
  const auto it = known.find(key);
  if (it != known.end()) {
    taps_ = it->second;
    return;
  }
  readAndCheckTaps();
  known.emplace(key, taps_);
}

void GaussianSmoother::readAndCheckTaps() {
  const int kernel_px = kernel_px_;
  // An impulse row of 255 in a black image: down any column of the result, row
  // side / 2 - radius + i reads round(255 k_i / 256), which is k_i for k_i < 127 (one sigma
  // for both axes: the same kernel along the rows).
  const int radius = kernel_px / 2;
  const int side = 2 * kernel_px + 1;
  cv::Mat impulse = cv::Mat::zeros(side, side, CV_8UC1);
  impulse.row(side / 2).setTo(255);
  const cv::Mat response = applyOpenCV(impulse);
  std::vector<float> taps;
  int sum = 0;
  for (int i = 0; i < kernel_px; ++i) {
    const int tap = response.at<std::uint8_t>(side / 2 - radius + i, side / 2);
    if (tap >= 127) return;  // might have been rounded: OpenCV it is
    taps.push_back(static_cast<float>(tap));
    sum += tap;
  }
  if (sum != 256) return;
  // The passes add the taps' pairs first: symmetric, as a Gaussian's. Below 127 a tap times a
  // pair of row sums (at most 2 * 255 * 256) stays below 2^24, exact in float.
  for (int i = 0; i < radius; ++i) {
    if (taps[static_cast<std::size_t>(i)] != taps[static_cast<std::size_t>(kernel_px - 1 - i)]) {
      return;
    }
  }
  // The whole filter against OpenCV's on noise (every tap and the rounding in play) and on a
  // white image (the largest sums), sizes with borders on every side.
  taps_ = taps;
  std::mt19937 rng(3);
  for (const cv::Size size : {cv::Size(67, 41), cv::Size(kernel_px, kernel_px)}) {
    cv::Mat noise(size, CV_8UC1);
    for (int y = 0; y < noise.rows; ++y) {
      for (int x = 0; x < noise.cols; ++x) {
        noise.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(rng() & 0xff);
      }
    }
    const cv::Mat white(size, CV_8UC1, cv::Scalar(255));
    for (const cv::Mat& m : {noise, white}) {
      if (cv::norm(applyOwn(m), applyOpenCV(m), cv::NORM_INF) != 0.0) {
        taps_.clear();
        return;
      }
    }
  }
}

cv::Mat GaussianSmoother::apply(const cv::Mat& mono8) const {
  if (mono8.empty() || mono8.type() != CV_8UC1) {
    throw std::invalid_argument("GaussianSmoother::apply: expected a non-empty CV_8UC1 image");
  }
  if (taps_.empty() || mono8.rows < kernel_px_ || mono8.cols < kernel_px_) {
    return applyOpenCV(mono8);
  }
  return applyOwn(mono8);
}

cv::Mat GaussianSmoother::applyOpenCV(const cv::Mat& mono8) const {
  cv::Mat out;
  cv::GaussianBlur(mono8, out, cv::Size(kernel_px_, kernel_px_), sigma_px_, sigma_px_,
                   cv::BORDER_REFLECT_101);
  return out;
}

cv::Mat GaussianSmoother::applyOwn(const cv::Mat& mono8) const {
  const int k = kernel_px_;
  const int radius = k / 2;
  const int w = mono8.cols;
  const int h = mono8.rows;
  cv::Mat out(h, w, CV_8UC1);
  std::vector<float> padded(static_cast<std::size_t>(w + 2 * radius));
  // The row sums of source rows y - radius .. y + radius, row s in slot s % k.
  std::vector<float> ring(static_cast<std::size_t>(k) * w);
  std::vector<const float*> rows(static_cast<std::size_t>(k));
  std::vector<std::int32_t> sums(static_cast<std::size_t>(w));
  int next_row = 0;  // the first source row whose sums are not in the ring yet
  for (int y = 0; y < h; ++y) {
    for (; next_row <= std::min(y + radius, h - 1); ++next_row) {
      filterRow(mono8.ptr<std::uint8_t>(next_row), taps_.data(), k, w, padded.data(),
                ring.data() + static_cast<std::size_t>(next_row % k) * w);
    }
    for (int i = 0; i < k; ++i) {
      const int src = reflect101(y + i - radius, h);
      rows[static_cast<std::size_t>(i)] = ring.data() + static_cast<std::size_t>(src % k) * w;
    }
    filterColumns(rows.data(), taps_.data(), k, w, sums.data(), out.ptr<std::uint8_t>(y));
  }
  return out;
}

}  // namespace vins::pose_graph
