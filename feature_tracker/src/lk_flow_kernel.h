#pragma once
// The per-point routine of lk_flow.h, included by lk_flow.cpp (portable) and lk_flow_avx2.cpp
// (-mavx2). Everything here is in an unnamed namespace and uses only built-in types, so each
// translation unit keeps its own copy compiled for its own instruction set (no inline function
// is shared, and so none can be merged across them by the linker).
//
// Floats only, no FMA (neither variant enables it), so both compute the same values.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "lk_flow_types.h"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

// 32-byte vectors passed by value between the inline helpers below: GCC warns that their ABI
// differs with and without AVX. Nothing of them crosses a translation unit (all internal), so
// the warning does not apply.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace vins::tracker {
namespace {

constexpr int kLanes = 8;
using Lanes = float __attribute__((vector_size(kLanes * sizeof(float))));
using ByteLanes = std::uint8_t __attribute__((vector_size(kLanes)));
/// Floats per stored row: the widest block read (34 columns, rounded up to 40) plus the 16
/// zeros after it that the shifted reads of the Scharr and bilinear sums reach.
constexpr int kRow = 56;
constexpr int kMaxRows = kLkMaxWindow + 3;
static_assert((kLkMaxWindow + 3 + kLanes - 1) / kLanes * kLanes + 2 * kLanes <= kRow,
              "a row holds the widest block and its zeros");

inline Lanes load(const float* p) {
  Lanes v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
inline void store(float* p, const Lanes& v) { std::memcpy(p, &v, sizeof(v)); }
inline Lanes splat(float x) { return Lanes{x, x, x, x, x, x, x, x}; }
inline float laneSum(const Lanes& v) {
  float s = 0.0f;
  for (int l = 0; l < kLanes; ++l) s += v[l];
  return s;
}

/// Bilinear weights of the fraction (fx, fy): the 2x2 neighbours' in reading order.
struct Bilinear {
  Lanes w00, w01, w10, w11;
  Bilinear(float fx, float fy)
      : w00(splat((1.0f - fx) * (1.0f - fy))),
        w01(splat(fx * (1.0f - fy))),
        w10(splat((1.0f - fx) * fy)),
        w11(splat(fx * fy)) {}
  /// Lanes i..i+7 of the row between grid rows r0 and r1 = r0 + one row.
  Lanes at(const float* r0, const float* r1, int i) const {
    return w00 * load(r0 + i) + w01 * load(r0 + i + 1) + w10 * load(r1 + i) +
           w11 * load(r1 + i + 1);
  }
};

/// Eight bytes as eight floats (exact: every variant gives the same values).
inline Lanes bytesToLanes(const std::uint8_t* p) {
  Lanes v;
#if defined(__AVX2__)
  const __m256 f =
      _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
  std::memcpy(&v, &f, sizeof(v));
#elif defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  const __m128i words =
      _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)), zero);
  const __m128 lo = _mm_cvtepi32_ps(_mm_unpacklo_epi16(words, zero));
  const __m128 hi = _mm_cvtepi32_ps(_mm_unpackhi_epi16(words, zero));
  std::memcpy(&v, &lo, sizeof(lo));
  std::memcpy(reinterpret_cast<char*>(&v) + sizeof(lo), &hi, sizeof(hi));
#else
  for (int l = 0; l < kLanes; ++l) v[l] = static_cast<float>(p[l]);
#endif
  return v;
}

/// Rows y0..y0+h-1, columns x0..x0+w-1 of a level into float rows of kRow, each followed by at
/// least 16 zeros. Only pixels inside the level's allocated border are read; the others are zero.
inline void readBlock(const LkLevelView& v, bool next, int x0, int y0, int w, int h, float* out) {
  const std::uint8_t* data = next ? v.next : v.prev;
  const std::ptrdiff_t step = next ? v.next_step : v.prev_step;
  const int b = v.border;
  const int wv = (w + kLanes - 1) / kLanes * kLanes;  // whole lane groups read at once
  const int end = wv + 2 * kLanes;  // zeros up to here
  const bool rows_inside = y0 >= -b && y0 + h <= v.rows + b;
  const bool cols_inside = x0 >= -b && x0 + wv <= v.cols + b;
  for (int j = 0; j < h; ++j) {
    float* o = out + j * kRow;
    const int y = y0 + j;
    if (!rows_inside && (y < -b || y >= v.rows + b)) {
      for (int i = 0; i < end; i += kLanes) store(o + i, splat(0.0f));
      continue;
    }
    const std::uint8_t* r = data + static_cast<std::ptrdiff_t>(y) * step;
    if (cols_inside) {
      for (int i = 0; i < wv; i += kLanes) store(o + i, bytesToLanes(r + x0 + i));
    } else {
      for (int i = 0; i < w; ++i) {
        const int x = x0 + i;
        o[i] = (x >= -b && x < v.cols + b) ? static_cast<float>(r[x]) : 0.0f;
      }
    }
    for (int i = w; i < wv; ++i) o[i] = 0.0f;
    store(o + wv, splat(0.0f));
    store(o + wv + kLanes, splat(0.0f));
  }
}

/// OpenCV's bound on a window whose integer top-left corner is (x, y): lost when more than a
/// window outside the level, or past its last column or row.
inline bool windowOutside(const LkLevelView& v, int win, int x, int y) {
  return x < -win || x >= v.cols || y < -win || y >= v.rows;
}

/// One point through every level; see lk_flow.h. Returns the status.
inline bool trackPointImpl(const LkLevelView* levels, const LkKernelParams& p, float prev_x,
                           float prev_y, float* out_x, float* out_y) {
  const int win = p.window;
  const int groups = (win + kLanes - 1) / kLanes;  // lane groups per window row
  const float half = 0.5f * static_cast<float>(win - 1);
  Lanes lane_valid;  // 1 for the window's columns, 0 for the padding lanes of the last group
  for (int l = 0; l < kLanes; ++l) lane_valid[l] = l < win - (groups - 1) * kLanes ? 1.0f : 0.0f;
  alignas(32) float raw[kMaxRows * kRow];       // previous image around the window, +-1
  alignas(32) float gx[(kLkMaxWindow + 1) * kRow];  // Scharr x on the window's integer grid
  alignas(32) float gy[(kLkMaxWindow + 1) * kRow];
  alignas(32) float wi[kLkMaxWindow * kRow];  // the window: intensity, gradient x, gradient y
  alignas(32) float wx[kLkMaxWindow * kRow];
  alignas(32) float wy[kLkMaxWindow * kRow];
  alignas(32) float nb[(kLkMaxWindow + 1) * kRow];  // next image on the window's grid

  bool status = true;
  float next_x = 0.0f, next_y = 0.0f;  // the point in the current level (centre coordinates)
  for (int level = p.max_level; level >= 0; --level) {
    const LkLevelView& v = levels[level];
    const float scale = 1.0f / static_cast<float>(1 << level);
    if (level == p.max_level) {
      next_x = prev_x * scale;
      next_y = prev_y * scale;
    } else {
      next_x *= 2.0f;
      next_y *= 2.0f;
    }
    const float px = prev_x * scale - half, py = prev_y * scale - half;
    const int ix = static_cast<int>(std::floor(px)), iy = static_cast<int>(std::floor(py));
    if (windowOutside(v, win, ix, iy)) {
      if (level == 0) status = false;
      continue;
    }
    // Scharr on the (win + 1)^2 grid from (ix, iy), zero outside the level.
    readBlock(v, false, ix - 1, iy - 1, win + 3, win + 3, raw);
    for (int j = 0; j <= win; ++j) {
      const float* r0 = raw + j * kRow;
      const float* r1 = r0 + kRow;
      const float* r2 = r1 + kRow;
      for (int i = 0; i < (groups + 1) * kLanes; i += kLanes) {
        const Lanes dx = splat(3.0f) * ((load(r0 + i + 2) - load(r0 + i)) +
                                        (load(r2 + i + 2) - load(r2 + i))) +
                         splat(10.0f) * (load(r1 + i + 2) - load(r1 + i));
        const Lanes dy = splat(3.0f) * ((load(r2 + i) - load(r0 + i)) +
                                        (load(r2 + i + 2) - load(r0 + i + 2))) +
                         splat(10.0f) * (load(r2 + i + 1) - load(r0 + i + 1));
        store(gx + j * kRow + i, dx);
        store(gy + j * kRow + i, dy);
      }
    }
    if (ix < 0 || ix + win >= v.cols || iy < 0 || iy + win >= v.rows) {
      for (int j = 0; j <= win; ++j) {
        const bool row_in = iy + j >= 0 && iy + j < v.rows;
        for (int i = 0; i <= win; ++i) {
          if (row_in && ix + i >= 0 && ix + i < v.cols) continue;
          gx[j * kRow + i] = 0.0f;
          gy[j * kRow + i] = 0.0f;
        }
      }
    }

    // The window of the previous image and G.
    {
      const Bilinear w(px - static_cast<float>(ix), py - static_cast<float>(iy));
      Lanes a11 = splat(0.0f), a12 = splat(0.0f), a22 = splat(0.0f);
      for (int j = 0; j < win; ++j) {
        const float* i0 = raw + (j + 1) * kRow + 1;
        const float* i1 = i0 + kRow;
        const float* x0 = gx + j * kRow;
        const float* x1 = x0 + kRow;
        const float* y0 = gy + j * kRow;
        const float* y1 = y0 + kRow;
        for (int g = 0; g < groups; ++g) {
          const int i = g * kLanes;
          const Lanes iv = w.at(i0, i1, i);
          Lanes xv = w.at(x0, x1, i);
          Lanes yv = w.at(y0, y1, i);
          if (g == groups - 1) {
            xv *= lane_valid;
            yv *= lane_valid;
          }
          store(wi + j * kRow + i, iv);
          store(wx + j * kRow + i, xv);
          store(wy + j * kRow + i, yv);
          a11 += xv * xv;
          a12 += xv * yv;
          a22 += yv * yv;
        }
      }
      const float A11 = laneSum(a11) * kLkScharrScale, A12 = laneSum(a12) * kLkScharrScale,
                  A22 = laneSum(a22) * kLkScharrScale;
      const float det = A11 * A22 - A12 * A12;
      const float min_eig = (A22 + A11 - std::sqrt((A11 - A22) * (A11 - A22) + 4.0f * A12 * A12)) /
                            static_cast<float>(2 * win * win);
      if (!(min_eig >= p.min_eigenvalue) || !(det >= kLkMinDeterminant)) {
        if (level == 0) status = false;
        continue;
      }
      const float inv_det = 1.0f / det;

      // Gauss-Newton steps of the next image's window.
      float nx = next_x - half, ny = next_y - half;
      float prev_dx = 0.0f, prev_dy = 0.0f;
      int grid_x = 0, grid_y = 0;
      bool have_grid = false;
      for (int it = 0; it < p.max_iterations; ++it) {
        const int jx = static_cast<int>(std::floor(nx)), jy = static_cast<int>(std::floor(ny));
        if (windowOutside(v, win, jx, jy)) {
          if (level == 0) status = false;
          break;
        }
        if (!have_grid || jx != grid_x || jy != grid_y) {
          readBlock(v, true, jx, jy, groups * kLanes + 1, win + 1, nb);
          grid_x = jx;
          grid_y = jy;
          have_grid = true;
        }
        const Bilinear wn(nx - static_cast<float>(jx), ny - static_cast<float>(jy));
        Lanes b1 = splat(0.0f), b2 = splat(0.0f);
        for (int j = 0; j < win; ++j) {
          const float* n0 = nb + j * kRow;
          const float* n1 = n0 + kRow;
          for (int g = 0; g < groups; ++g) {
            const int i = g * kLanes;
            const Lanes diff = wn.at(n0, n1, i) - load(wi + j * kRow + i);
            b1 += diff * load(wx + j * kRow + i);
            b2 += diff * load(wy + j * kRow + i);
          }
        }
        const float B1 = laneSum(b1) * kLkScharrScale, B2 = laneSum(b2) * kLkScharrScale;
        // Intensities in grey levels, gradients in Scharr units (32 x grey per px): the step in
        // px is 32 G^-1 b.
        const float dx = kLkScharrGain * (A12 * B2 - A22 * B1) * inv_det;
        const float dy = kLkScharrGain * (A12 * B1 - A11 * B2) * inv_det;
        nx += dx;
        ny += dy;
        next_x = nx + half;
        next_y = ny + half;
        if (dx * dx + dy * dy <= p.epsilon_sq) break;
        if (it > 0 && std::abs(dx + prev_dx) < kLkOscillationPx &&
            std::abs(dy + prev_dy) < kLkOscillationPx) {
          next_x -= 0.5f * dx;
          next_y -= 0.5f * dy;
          break;
        }
        prev_dx = dx;
        prev_dy = dy;
      }
    }
  }
  *out_x = next_x;
  *out_y = next_y;
  return status;
}

}  // namespace
}  // namespace vins::tracker
