#include "vins/feature_tracker/shi_tomasi.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "vins/common/avx2_dispatch.h"

namespace vins::tracker {

namespace {

/// Candidates sorted at the first look; later looks sort as many again as are sorted.
constexpr std::size_t kFirstSortedChunk = 256;

struct Candidate {
  float score;
  std::int32_t index;  ///< y * cols + x
};

/// Index @p i mirrored into [0, n) without repeating the edge (OpenCV's BORDER_REFLECT_101).
int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * (n - 1) - i;
  return i;
}

// The loops below are plain array loops the compiler vectorizes; each function with them is
// compiled for AVX2 (eight int32 or float lanes) and for the baseline (four), chosen at load time
// (VINS_CLONES_AVX2, avx2_dispatch.h); both give the same bits.

/// Sobel 3x3 gradients of the middle row of (r0, r1, r2) at columns 1 .. n, their products into
/// xx, xy, yy [0, n).
VINS_CLONES_AVX2 void sobelProducts(
    const unsigned char* __restrict r0, const unsigned char* __restrict r1,
    const unsigned char* __restrict r2, int n, std::int32_t* __restrict xx,
    std::int32_t* __restrict xy, std::int32_t* __restrict yy) {
  for (int i = 0; i < n; ++i) {
    const std::int32_t dx =
        (r0[i + 2] + 2 * r1[i + 2] + r2[i + 2]) - (r0[i] + 2 * r1[i] + r2[i]);
    const std::int32_t dy =
        (r2[i] + 2 * r2[i + 1] + r2[i + 2]) - (r0[i] + 2 * r0[i + 1] + r0[i + 2]);
    xx[i] = dx * dx;
    xy[i] = dx * dy;
    yy[i] = dy * dy;
  }
}

/// v = p0 + p1 + p2 over [0, n).
VINS_CLONES_AVX2 void sumThreeRows(
    const std::int32_t* __restrict p0, const std::int32_t* __restrict p1,
    const std::int32_t* __restrict p2, int n, std::int32_t* __restrict v) {
  for (int i = 0; i < n; ++i) v[i] = p0[i] + p1[i] + p2[i];
}

/// One row of scores from the column sums of the three gradient products (n + 2 entries each):
/// the 3x3 sums a, b, c and the smaller eigenvalue, see minEigenScore.
VINS_CLONES_AVX2 void scoreRow(
    const std::int32_t* __restrict vxx, const std::int32_t* __restrict vxy,
    const std::int32_t* __restrict vyy, int n, float* __restrict o) {
  for (int i = 0; i < n; ++i) {
    const float a = 0.5f * static_cast<float>(vxx[i] + vxx[i + 1] + vxx[i + 2]);
    const float b = static_cast<float>(vxy[i] + vxy[i + 1] + vxy[i + 2]);
    const float c = 0.5f * static_cast<float>(vyy[i] + vyy[i + 1] + vyy[i + 2]);
    o[i] = (a + c) - std::sqrt((a - c) * (a - c) + b * b);
  }
}

/// Min-eigenvalue score of the 3x3-summed gradient covariance (Sobel 3x3) at every pixel of
/// @p out_rect of @p mono8, into @p out (CV_32F, out_rect's size). Integer gradients and sums (a
/// sum of nine squared Sobel values, at most 9 * 1020^2, is exact in int32 and in float), then
/// l = (a + c) - sqrt((a - c)^2 + b^2) with a = Sxx / 2, b = Sxy, c = Syy / 2: OpenCV's
/// cornerMinEigenVal up to its constant factor (1 / (4 * 3 * 255))^2 and rounding. At the image's
/// edges as OpenCV: the Sobel reads the image mirrored (BORDER_REFLECT_101), the 3x3 sum reads
/// the gradient products mirrored. One pass over the rows with three rows of products kept, each
/// loop a plain array loop the compiler vectorizes.
void minEigenScore(const cv::Mat& mono8, const cv::Rect& out_rect, cv::Mat* out,
                   std::vector<std::int32_t>* scratch) {
  const int cols = mono8.cols;
  const int rows = mono8.rows;
  const int w = out_rect.width;
  const int h = out_rect.height;
  // Gradient region: the real pixels among out_rect grown by 1; the Sobel reads 1 px more,
  // mirrored at the image's edges (copyMakeBorder of an ROI reads the parent's pixels where
  // there are some).
  const cv::Rect grad = cv::Rect(out_rect.x - 1, out_rect.y - 1, w + 2, h + 2) &
                        cv::Rect(0, 0, cols, rows);
  cv::Mat padded;
  cv::copyMakeBorder(mono8(grad), padded, 1, 1, 1, 1, cv::BORDER_REFLECT_101);
  const int gw = w + 2;  // virtual gradient columns out_rect.x - 1 .. out_rect.x + w
  const int n = grad.width;
  // The gradient region is out_rect grown by one column on each side, less what leaves the
  // image: 1 column mirrored at the left when `offset` is 1, at the right when offset + n < gw.
  // Those are copies of the real column two to the inside (BORDER_REFLECT_101), so the real
  // columns go straight into their place and the mirrored ones are copied after. Only a region
  // of one real column (a one-column image) does not hold that column: it takes the general
  // path, column by column.
  const int offset = grad.x - (out_rect.x - 1);
  const bool mirror_right = offset + n < gw;
  const bool remap_cols = n < 2;
  scratch->resize(static_cast<std::size_t>(gw) * 12 + static_cast<std::size_t>(n) * 3);
  std::int32_t* base = scratch->data();
  std::int32_t* ring[3][3];  // [slot][xx, xy, yy], gw entries each
  for (int k = 0; k < 3; ++k) {
    for (int q = 0; q < 3; ++q) ring[k][q] = base + static_cast<std::size_t>(gw) * (3 * k + q);
  }
  std::int32_t* vsum[3];  // the three rows summed, per product
  for (int q = 0; q < 3; ++q) vsum[q] = base + static_cast<std::size_t>(gw) * (9 + q);
  std::int32_t* tmp[3];  // products of one real row of the gradient region
  for (int q = 0; q < 3; ++q) {
    tmp[q] = base + static_cast<std::size_t>(gw) * 12 + static_cast<std::size_t>(n) * q;
  }

  // Products of virtual gradient row g (image row out_rect.y - 1 + g, mirrored) into slot g % 3.
  auto gradientRow = [&](int g) {
    const int r = reflect101(out_rect.y - 1 + g, rows) - grad.y;  // row in the gradient region
    const unsigned char* r0 = padded.ptr<unsigned char>(r);
    const unsigned char* r1 = padded.ptr<unsigned char>(r + 1);
    const unsigned char* r2 = padded.ptr<unsigned char>(r + 2);
    std::int32_t** slot = ring[g % 3];
    if (!remap_cols) {
      sobelProducts(r0, r1, r2, n, slot[0] + offset, slot[1] + offset, slot[2] + offset);
      for (int q = 0; q < 3; ++q) {
        if (offset == 1) slot[q][0] = slot[q][2];
        if (mirror_right) slot[q][gw - 1] = slot[q][gw - 3];
      }
      return;
    }
    sobelProducts(r0, r1, r2, n, tmp[0], tmp[1], tmp[2]);
    for (int j = 0; j < gw; ++j) {
      const int c = reflect101(out_rect.x - 1 + j, cols) - grad.x;
      for (int q = 0; q < 3; ++q) slot[q][j] = tmp[q][c];
    }
  };

  out->create(h, w, CV_32F);
  gradientRow(0);
  gradientRow(1);
  for (int y = 0; y < h; ++y) {
    gradientRow(y + 2);
    for (int q = 0; q < 3; ++q) {
      sumThreeRows(ring[y % 3][q], ring[(y + 1) % 3][q], ring[(y + 2) % 3][q], gw, vsum[q]);
    }
    scoreRow(vsum[0], vsum[1], vsum[2], w, out->ptr<float>(y));
  }
}

/// True when a pixel of @p mask (CV_8UC1) in @p r is non-zero (stops at the first one).
bool anyNonZero(const cv::Mat& mask, const cv::Rect& r) {
  for (int y = r.y; y < r.y + r.height; ++y) {
    const unsigned char* row = mask.ptr<unsigned char>(y) + r.x;
    unsigned char any = 0;
    for (int x = 0; x < r.width; ++x) any |= row[x];
    if (any != 0) return true;
  }
  return false;
}

/// The largest score of @p score (CV_32F) in @p r at pixels where @p mask (CV_8UC1, or empty:
/// everywhere) is non-zero; -inf when there is none. Eight running maxima, so that the compiler
/// vectorizes the loop (a single one is a serial chain it must keep in order).
VINS_CLONES_AVX2 double maxWhereUsable(const cv::Mat& score, const cv::Mat& mask,
                                        const cv::Rect& r) {
  constexpr int kLanes = 8;
  constexpr float kNone = -std::numeric_limits<float>::infinity();
  float lanes[kLanes];
  for (float& l : lanes) l = kNone;
  for (int y = r.y; y < r.y + r.height; ++y) {
    const float* s = score.ptr<float>(y) + r.x;
    const unsigned char* m = mask.empty() ? nullptr : mask.ptr<unsigned char>(y) + r.x;
    int x = 0;
    for (; x + kLanes <= r.width; x += kLanes) {
      for (int l = 0; l < kLanes; ++l) {
        const float v = (m == nullptr || m[x + l] != 0) ? s[x + l] : kNone;
        lanes[l] = v > lanes[l] ? v : lanes[l];
      }
    }
    for (; x < r.width; ++x) {
      const float v = (m == nullptr || m[x] != 0) ? s[x] : kNone;
      lanes[0] = v > lanes[0] ? v : lanes[0];
    }
  }
  float best = kNone;
  for (const float l : lanes) best = l > best ? l : best;
  return best;
}

/// peak[i] = 1 where mid[i] is above @p threshold, not 0, not below any of its 8 neighbours
/// (rows up, mid, down, readable at [-1, n]) and usable in @p mask (nullptr: everywhere).
/// Branch-free, so that the compiler vectorizes it; the rare peaks are collected after.
VINS_CLONES_AVX2 void markPeaks(
    const float* up, const float* mid, const float* down, const unsigned char* mask, int n,
    float threshold, unsigned char* __restrict peak) {
  for (int i = 0; i < n; ++i) {
    const float v = mid[i];
    peak[i] = static_cast<unsigned char>(
        (v > threshold) & (v != 0.0f) & (v >= up[i - 1]) & (v >= up[i]) & (v >= up[i + 1]) &
        (v >= mid[i - 1]) & (v >= mid[i + 1]) & (v >= down[i - 1]) & (v >= down[i]) &
        (v >= down[i + 1]));
  }
  if (mask == nullptr) return;
  for (int i = 0; i < n; ++i) peak[i] &= static_cast<unsigned char>(mask[i] != 0);
}

cv::Rect grown(const cv::Rect& r, int by, const cv::Size& size) {
  const int x0 = std::max(0, r.x - by);
  const int y0 = std::max(0, r.y - by);
  const int x1 = std::min(size.width, r.x + r.width + by);
  const int y1 = std::min(size.height, r.y + r.height + by);
  return cv::Rect(x0, y0, x1 - x0, y1 - y0);
}

}  // namespace

cv::Mat shiTomasiScore(const cv::Mat& mono8, const cv::Rect& rect) {
  if (mono8.empty() || mono8.type() != CV_8UC1) {
    throw std::invalid_argument("shiTomasiScore: the image must be CV_8UC1");
  }
  if ((rect & cv::Rect(0, 0, mono8.cols, mono8.rows)) != rect || rect.empty()) {
    throw std::invalid_argument("shiTomasiScore: the rectangle must lie inside the image");
  }
  cv::Mat out;
  std::vector<std::int32_t> scratch;
  minEigenScore(mono8, rect, &out, &scratch);
  return out;
}

std::vector<cv::Point2f> ShiTomasiDetector::detect(const cv::Mat& mono8, const cv::Mat& mask,
                                                   int max_corners, double min_dist_px) {
  if (mono8.empty() || mono8.type() != CV_8UC1) {
    throw std::invalid_argument("ShiTomasiDetector: the image must be CV_8UC1");
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != mono8.size())) {
    throw std::invalid_argument("ShiTomasiDetector: the mask must be CV_8UC1 of the image's size");
  }
  const cv::Size size = mono8.size();
  const int cols = size.width;
  const int rows = size.height;
  const int tile = std::max(8, options_.tile_px);
  const int tiles_x = (cols + tile - 1) / tile;
  const int tiles_y = (rows + tile - 1) / tile;

  tile_usable_.assign(static_cast<std::size_t>(tiles_x) * tiles_y, 0);
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const cv::Rect r(tx * tile, ty * tile, std::min(tile, cols - tx * tile),
                       std::min(tile, rows - ty * tile));
      tile_usable_[static_cast<std::size_t>(ty) * tiles_x + tx] =
          (mask.empty() || anyNonZero(mask, r)) ? 1 : 0;
    }
  }

  // 1. The runs to score: consecutive usable tiles of one tile row, or the whole image when
  // every tile is usable.
  std::vector<cv::Rect> runs;
  if (std::all_of(tile_usable_.begin(), tile_usable_.end(), [](unsigned char u) { return u; })) {
    runs.emplace_back(0, 0, cols, rows);
  } else {
    for (int ty = 0; ty < tiles_y; ++ty) {
      int tx = 0;
      while (tx < tiles_x) {
        if (tile_usable_[static_cast<std::size_t>(ty) * tiles_x + tx] == 0) {
          ++tx;
          continue;
        }
        const int first = tx;
        while (tx < tiles_x && tile_usable_[static_cast<std::size_t>(ty) * tiles_x + tx] != 0) {
          ++tx;
        }
        runs.emplace_back(first * tile, ty * tile, std::min(tx * tile, cols) - first * tile,
                          std::min(tile, rows - ty * tile));
      }
    }
  }

  // 2. Score them, and the best score over their usable pixels.
  score_.create(size, CV_32F);
  double best = -std::numeric_limits<double>::infinity();
  std::int64_t scored_px = 0;
  for (const cv::Rect& inner : runs) {
    const cv::Rect needed = grown(inner, 1, size);  // the 3x3 maximum test reads 1 px around
    cv::Mat view = score_(needed);  // of the size and type minEigenScore creates: written in place
    minEigenScore(mono8, needed, &view, &scratch_);
    scored_px += needed.area();
    best = std::max(best, maxWhereUsable(score_, mask, inner));
  }
  scored_fraction_ = static_cast<double>(scored_px) / (static_cast<double>(cols) * rows);
  std::vector<cv::Point2f> corners;
  if (runs.empty()) return corners;

  // 3. Candidates: usable local maxima above the threshold (OpenCV's threshold-to-zero, 3x3
  // dilation and equality test, in one pass: for a score above the threshold they amount to
  // "not below any neighbour").
  const float threshold = static_cast<float>(best * options_.quality);
  std::vector<Candidate> candidates;
  for (const cv::Rect& r : runs) {
    const int y0 = std::max(1, r.y);
    const int y1 = std::min(rows - 2, r.y + r.height - 1);
    const int x0 = std::max(1, r.x);
    const int x1 = std::min(cols - 2, r.x + r.width - 1);
    if (x1 < x0) continue;
    const int n = x1 - x0 + 1;
    peak_row_.resize(static_cast<std::size_t>(n));
    for (int y = y0; y <= y1; ++y) {
      const float* up = score_.ptr<float>(y - 1) + x0;
      const float* mid = score_.ptr<float>(y) + x0;
      const float* down = score_.ptr<float>(y + 1) + x0;
      unsigned char* peak = peak_row_.data();
      markPeaks(up, mid, down, mask.empty() ? nullptr : mask.ptr<unsigned char>(y) + x0, n,
                threshold, peak);
      // Eight flags at a time: most words hold no peak.
      int i = 0;
      for (; i + 8 <= n; i += 8) {
        std::uint64_t word;
        std::memcpy(&word, peak + i, sizeof(word));
        if (word == 0) continue;
        for (int k = i; k < i + 8; ++k) {
          if (peak[k] != 0) candidates.push_back({mid[k], y * cols + x0 + k});
        }
      }
      for (; i < n; ++i) {
        if (peak[i] != 0) candidates.push_back({mid[i], y * cols + x0 + i});
      }
    }
  }
  // Strongest first (ties: the later pixel first), sorted only as far as visited: usually a few
  // dozen of several thousand candidates are looked at. Chunks are taken from what is left with
  // std::partial_sort, so the visiting order is the full sort's.
  const auto stronger = [](const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.index > b.index;
  };
  std::size_t sorted_end = 0;
  const auto candidate = [&](std::size_t i) -> const Candidate& {
    if (i >= sorted_end) {
      const std::size_t chunk = std::max<std::size_t>(kFirstSortedChunk, sorted_end);
      const std::size_t end = std::min(candidates.size(), sorted_end + chunk);
      std::partial_sort(candidates.begin() + static_cast<std::ptrdiff_t>(sorted_end),
                        candidates.begin() + static_cast<std::ptrdiff_t>(end), candidates.end(),
                        stronger);
      sorted_end = end;
    }
    return candidates[i];
  };

  // 4. Strongest first, at least min_dist from every corner taken (checked in the 3x3 cells of
  // a grid of min_dist cells around the candidate, as OpenCV does).
  const std::size_t limit =
      max_corners > 0 ? static_cast<std::size_t>(max_corners) : candidates.size();
  if (min_dist_px < 1.0) {
    for (std::size_t i = 0; i < candidates.size() && corners.size() < limit; ++i) {
      const Candidate& c = candidate(i);
      corners.emplace_back(static_cast<float>(c.index % cols), static_cast<float>(c.index / cols));
    }
    return corners;
  }
  const int cell = cvRound(min_dist_px);
  const int grid_w = (cols + cell - 1) / cell;
  const int grid_h = (rows + cell - 1) / cell;
  std::vector<std::vector<cv::Point2f>> grid(static_cast<std::size_t>(grid_w) * grid_h);
  const double min_dist_sq = min_dist_px * min_dist_px;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const Candidate& c = candidate(i);
    const int x = c.index % cols;
    const int y = c.index / cols;
    const int cx = x / cell;
    const int cy = y / cell;
    bool free = true;
    for (int gy = std::max(0, cy - 1); free && gy <= std::min(grid_h - 1, cy + 1); ++gy) {
      for (int gx = std::max(0, cx - 1); free && gx <= std::min(grid_w - 1, cx + 1); ++gx) {
        for (const cv::Point2f& p : grid[static_cast<std::size_t>(gy) * grid_w + gx]) {
          const float dx = static_cast<float>(x) - p.x;
          const float dy = static_cast<float>(y) - p.y;
          if (dx * dx + dy * dy < min_dist_sq) {
            free = false;
            break;
          }
        }
      }
    }
    if (!free) continue;
    const cv::Point2f p(static_cast<float>(x), static_cast<float>(y));
    grid[static_cast<std::size_t>(cy) * grid_w + cx].push_back(p);
    corners.push_back(p);
    if (corners.size() == limit) break;
  }
  return corners;
}

}  // namespace vins::tracker
