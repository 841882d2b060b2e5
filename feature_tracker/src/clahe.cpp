#include "vins/feature_tracker/clahe.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core/saturate.hpp>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace vins::tracker {

namespace {

constexpr int kBins = 256;

/// Round to nearest, ties to even (what cvRound does in the default rounding mode) for
/// 0 <= v < 2^22: adding 1.5 * 2^23 leaves no fraction bits, so the sum is rounded by the FPU.
constexpr float kClaheRoundMagic = 12582912.0f;

// Four lanes of float / int32 (GCC and Clang vector extensions: SSE2 on x86-64, NEON on ARM).
typedef float F4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));

inline F4 loadF4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

}  // namespace

Clahe::Clahe(double clip_limit, int tiles_x, int tiles_y)
    : clip_limit_(clip_limit), tiles_x_(tiles_x), tiles_y_(tiles_y) {
  if (tiles_x < 1 || tiles_y < 1) throw std::invalid_argument("Clahe: the tile grid must be >= 1x1");
}

void Clahe::computeTileLuts(const cv::Mat& src, cv::Size tile) {
  const int tile_area = tile.area();
  // cv::CLAHE: the bin limit in pixels (at least 1) and the scale from counts to grey levels.
  int clip = 0;
  if (clip_limit_ > 0.0) clip = std::max(static_cast<int>(clip_limit_ * tile_area / kBins), 1);
  const float lut_scale = static_cast<float>(kBins - 1) / tile_area;

  lut_.resize(static_cast<std::size_t>(tiles_x_) * tiles_y_ * kBins);
  // Four partial histograms per tile (pixel x % 4): neighbouring pixels often share a value, and
  // one histogram would make each increment wait for the previous one's store.
  hist_.resize(static_cast<std::size_t>(tiles_x_) * 4 * kBins);
  for (int ty = 0; ty < tiles_y_; ++ty) {
    std::fill(hist_.begin(), hist_.end(), 0u);
    for (int y = ty * tile.height; y < (ty + 1) * tile.height; ++y) {
      const std::uint8_t* row = src.ptr<std::uint8_t>(y);
      for (int tx = 0; tx < tiles_x_; ++tx) {
        std::uint32_t* h = hist_.data() + static_cast<std::size_t>(tx) * 4 * kBins;
        const std::uint8_t* p = row + tx * tile.width;
        int x = 0;
        for (; x + 4 <= tile.width; x += 4) {
          ++h[p[x]];
          ++h[kBins + p[x + 1]];
          ++h[2 * kBins + p[x + 2]];
          ++h[3 * kBins + p[x + 3]];
        }
        for (; x < tile.width; ++x) ++h[p[x]];
      }
    }
    for (int tx = 0; tx < tiles_x_; ++tx) {
      const std::uint32_t* h = hist_.data() + static_cast<std::size_t>(tx) * 4 * kBins;
      int bins[kBins];
      for (int i = 0; i < kBins; ++i) {
        bins[i] = static_cast<int>(h[i] + h[kBins + i] + h[2 * kBins + i] + h[3 * kBins + i]);
      }
      if (clip > 0) {
        // Clip, then hand the clipped pixels back: evenly, and the remainder one per bin at a
        // regular step from bin 0.
        int clipped = 0;
        for (int& b : bins) {
          if (b > clip) {
            clipped += b - clip;
            b = clip;
          }
        }
        const int batch = clipped / kBins;
        int residual = clipped - batch * kBins;
        for (int& b : bins) b += batch;
        if (residual != 0) {
          const int step = std::max(kBins / residual, 1);
          for (int i = 0; i < kBins && residual > 0; i += step, --residual) ++bins[i];
        }
      }
      std::uint8_t* lut = lut_.data() + (static_cast<std::size_t>(ty) * tiles_x_ + tx) * kBins;
      int sum = 0;
      for (int i = 0; i < kBins; ++i) {
        sum += bins[i];
        lut[i] = cv::saturate_cast<std::uint8_t>(static_cast<float>(sum) * lut_scale);
      }
    }
  }
}

void Clahe::packRowBand(int ty1, int ty2) {
  // Word for tile pair c (columns between the centres of tiles c - 1 and c, clamped at the
  // edges) and grey level v: upper-left | upper-right << 8 | lower-left << 16 | lower-right << 24.
  packed_.resize(static_cast<std::size_t>(tiles_x_ + 1) * kBins);
  const std::uint8_t* upper = lut_.data() + static_cast<std::size_t>(ty1) * tiles_x_ * kBins;
  const std::uint8_t* lower = lut_.data() + static_cast<std::size_t>(ty2) * tiles_x_ * kBins;
  for (int c = 0; c <= tiles_x_; ++c) {
    const int left = std::max(c - 1, 0) * kBins;
    const int right = std::min(c, tiles_x_ - 1) * kBins;
    std::uint32_t* out = packed_.data() + static_cast<std::size_t>(c) * kBins;
    for (int v = 0; v < kBins; ++v) {
      out[v] = static_cast<std::uint32_t>(upper[left + v]) |
               (static_cast<std::uint32_t>(upper[right + v]) << 8) |
               (static_cast<std::uint32_t>(lower[left + v]) << 16) |
               (static_cast<std::uint32_t>(lower[right + v]) << 24);
    }
  }
}

void Clahe::apply(const cv::Mat& mono8, cv::Mat* out) {
  if (mono8.empty() || mono8.type() != CV_8UC1) {
    throw std::invalid_argument("Clahe: the image must be a non-empty CV_8UC1");
  }
  if (out->data == mono8.data) throw std::invalid_argument("Clahe: out must not alias the input");
  // The tables come from the image itself when the grid divides it, else (as cv::CLAHE) from the
  // image reflected (BORDER_REFLECT_101) by tiles - size % tiles on the right and at the bottom.
  const cv::Mat* src_for_lut = &mono8;
  if (mono8.cols % tiles_x_ != 0 || mono8.rows % tiles_y_ != 0) {
    cv::copyMakeBorder(mono8, padded_, 0, tiles_y_ - mono8.rows % tiles_y_, 0,
                       tiles_x_ - mono8.cols % tiles_x_, cv::BORDER_REFLECT_101);
    src_for_lut = &padded_;
  }
  const cv::Size tile(src_for_lut->cols / tiles_x_, src_for_lut->rows / tiles_y_);
  computeTileLuts(*src_for_lut, tile);

  // Per column: the tile pair and the weights, in cv::CLAHE's float arithmetic.
  const int cols = mono8.cols;
  col_base_.resize(static_cast<std::size_t>(cols));
  xa_.resize(static_cast<std::size_t>(cols));
  xa1_.resize(static_cast<std::size_t>(cols));
  const float inv_tw = 1.0f / static_cast<float>(tile.width);
  for (int x = 0; x < cols; ++x) {
    const float txf = static_cast<float>(x) * inv_tw - 0.5f;
    const int tx1 = cvFloor(txf);
    xa_[x] = txf - static_cast<float>(tx1);
    xa1_[x] = 1.0f - xa_[x];
    col_base_[x] = (tx1 + 1) * kBins;
  }

  out->create(mono8.size(), CV_8UC1);
  const float inv_th = 1.0f / static_cast<float>(tile.height);
  int band = -1;
  for (int y = 0; y < mono8.rows; ++y) {
    const float tyf = static_cast<float>(y) * inv_th - 0.5f;
    const int ty1 = cvFloor(tyf);
    const float ya = tyf - static_cast<float>(ty1);
    const float ya1 = 1.0f - ya;
    if (ty1 + 1 != band) {
      band = ty1 + 1;
      packRowBand(std::max(ty1, 0), std::min(ty1 + 1, tiles_y_ - 1));
    }
    const std::uint8_t* src = mono8.ptr<std::uint8_t>(y);
    std::uint8_t* dst = out->ptr<std::uint8_t>(y);
    const std::uint32_t* packed = packed_.data();
    const std::int32_t* base = col_base_.data();
    // res = (ul * xa1 + ur * xa) * ya1 + (ll * xa1 + lr * xa) * ya, cv::CLAHE's expression,
    // rounded to nearest (ties to even) as its saturate_cast. The result cannot leave [0, 255]:
    // it is a weighted mean of table entries with weights in [0, 1] summing to 1 within 2^-23.
    const auto blend4 = [&](int x0) {
      const I4 w = {static_cast<std::int32_t>(packed[base[x0] + src[x0]]),
                    static_cast<std::int32_t>(packed[base[x0 + 1] + src[x0 + 1]]),
                    static_cast<std::int32_t>(packed[base[x0 + 2] + src[x0 + 2]]),
                    static_cast<std::int32_t>(packed[base[x0 + 3] + src[x0 + 3]])};
      const F4 ul = __builtin_convertvector(w & 255, F4);
      const F4 ur = __builtin_convertvector((w >> 8) & 255, F4);
      const F4 ll = __builtin_convertvector((w >> 16) & 255, F4);
      const F4 lr = __builtin_convertvector((w >> 24) & 255, F4);
      const F4 xa = loadF4(xa_.data() + x0);
      const F4 xa1 = loadF4(xa1_.data() + x0);
      const F4 res = (ul * xa1 + ur * xa) * ya1 + (ll * xa1 + lr * xa) * ya;
      return __builtin_convertvector((res + kClaheRoundMagic) - kClaheRoundMagic, I4);
    };
    int x = 0;
#if defined(__SSE2__)
    for (; x + 16 <= cols; x += 16) {
      const __m128i lo = _mm_packs_epi32(reinterpret_cast<__m128i>(blend4(x)),
                                         reinterpret_cast<__m128i>(blend4(x + 4)));
      const __m128i hi = _mm_packs_epi32(reinterpret_cast<__m128i>(blend4(x + 8)),
                                         reinterpret_cast<__m128i>(blend4(x + 12)));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + x), _mm_packus_epi16(lo, hi));
    }
#endif
    for (; x + 4 <= cols; x += 4) {
      const I4 r = blend4(x);
      for (int i = 0; i < 4; ++i) dst[x + i] = static_cast<std::uint8_t>(r[i]);
    }
    for (; x < cols; ++x) {
      const std::uint32_t w = packed[base[x] + src[x]];
      const float res = (static_cast<float>(w & 255u) * xa1_[x] +
                         static_cast<float>((w >> 8) & 255u) * xa_[x]) * ya1 +
                        (static_cast<float>((w >> 16) & 255u) * xa1_[x] +
                         static_cast<float>(w >> 24) * xa_[x]) * ya;
      dst[x] = cv::saturate_cast<std::uint8_t>(res);
    }
  }
}

}  // namespace vins::tracker
