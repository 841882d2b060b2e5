#include "vins/runner/png_unfilter.h"

#include <array>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

namespace vins::runner {

namespace {

// ---------------------------------------------------------------------------------------------
// Row by row.

/// The PNG predictor of the Paeth filter (PNG specification, section 9.4): a when
/// |b - c| <= |a - c| and |b - c| <= |a + b - 2c|, else b when |a - c| <= |a + b - 2c|, else c.
/// The choice follows the image content, which a branch predictor cannot, so it is made with
/// masks (a compiler turns ternaries here into a branch in one of the two interleaved rows).
inline int paeth(int a, int b, int c) {
  const int pa = std::abs(b - c);
  const int pb = std::abs(a - c);
  const int pc = std::abs(a + b - 2 * c);
  const int not_a = -static_cast<int>((pa > pb) | (pa > pc));  // all ones: a is not taken
  const int use_c = -static_cast<int>(pb > pc);
  const int b_or_c = b ^ ((b ^ c) & use_c);
  return a ^ ((a ^ b_or_c) & not_a);
}

/// The predictor of row filter F (0 None, 1 Sub, 2 Up, 3 Average, 4 Paeth) from the pixel to
/// the left (a), the one above (b) and the one above-left (c).
template <int F>
inline int predict(int a, int b, int c) {
  if constexpr (F == 0) {
    return 0;
  } else if constexpr (F == 1) {
    return a;
  } else if constexpr (F == 2) {
    return b;
  } else if constexpr (F == 3) {
    return (a + b) >> 1;
  } else {
    return paeth(a, b, c);
  }
}

/// Undoes the filters of two consecutive rows in one pass (@p above is the row before the
/// first, zeros for the image's first row). Sub, Average and Paeth make each pixel wait for the
/// one to its left; with the second row in the same loop the processor works on two such chains
/// at once (the second only needs the first row's pixel above, which is ready a step earlier).
template <int F0, int F1>
void unfilterRowPair(const std::uint8_t* __restrict in0, const std::uint8_t* __restrict in1,
                     const std::uint8_t* __restrict above, int n, std::uint8_t* __restrict out0,
                     std::uint8_t* __restrict out1) {
  int a0 = 0, c0 = 0, a1 = 0, c1 = 0;
  for (int i = 0; i < n; ++i) {
    const int b0 = above[i];
    a0 = static_cast<std::uint8_t>(in0[i] + predict<F0>(a0, b0, c0));
    out0[i] = static_cast<std::uint8_t>(a0);
    c0 = b0;
    a1 = static_cast<std::uint8_t>(in1[i] + predict<F1>(a1, a0, c1));
    out1[i] = static_cast<std::uint8_t>(a1);
    c1 = a0;
  }
}

/// The same for a single row (the last one of an odd number of rows).
template <int F>
void unfilterRow(const std::uint8_t* __restrict in, const std::uint8_t* __restrict above, int n,
                 std::uint8_t* __restrict out) {
  int a = 0, c = 0;
  for (int i = 0; i < n; ++i) {
    const int b = above[i];
    a = static_cast<std::uint8_t>(in[i] + predict<F>(a, b, c));
    out[i] = static_cast<std::uint8_t>(a);
    c = b;
  }
}

using RowPairFn = void (*)(const std::uint8_t*, const std::uint8_t*, const std::uint8_t*, int,
                           std::uint8_t*, std::uint8_t*);
using RowFn = void (*)(const std::uint8_t*, const std::uint8_t*, int, std::uint8_t*);

template <int F0, int... F1>
constexpr std::array<RowPairFn, 5> pairsStartingWith(std::integer_sequence<int, F1...>) {
  return {&unfilterRowPair<F0, F1>...};
}

template <int... F0>
constexpr std::array<std::array<RowPairFn, 5>, 5> allPairs(std::integer_sequence<int, F0...> s) {
  return {pairsStartingWith<F0>(s)...};
}

constexpr std::array<std::array<RowPairFn, 5>, 5> kRowPairs =
    allPairs(std::make_integer_sequence<int, 5>{});
constexpr std::array<RowFn, 5> kRows = {&unfilterRow<0>, &unfilterRow<1>, &unfilterRow<2>,
                                        &unfilterRow<3>, &unfilterRow<4>};

/// Rows [0, rows) of @p raw below the image row @p above (nullptr: none, the image's first row).
void unfilterRowsScalar(const std::uint8_t* raw, int cols, int rows, const std::uint8_t* above,
                        std::uint8_t* out, std::size_t out_step) {
  const std::size_t stride = static_cast<std::size_t>(cols) + 1;
  std::vector<std::uint8_t> zeros;
  if (above == nullptr) {
    zeros.assign(static_cast<std::size_t>(cols), 0);
    above = zeros.data();
  }
  for (int y = 0; y < rows; y += 2) {
    const std::uint8_t* row = raw + stride * static_cast<std::size_t>(y);
    std::uint8_t* dst = out + out_step * static_cast<std::size_t>(y);
    if (y + 1 < rows) {
      const std::uint8_t* next = row + stride;
      kRowPairs[row[0]][next[0]](row + 1, next + 1, above, cols, dst, dst + out_step);
      above = dst + out_step;
    } else {
      kRows[row[0]](row + 1, above, cols, dst);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 16 rows at once, one per vector lane, on a wavefront.
//
// Pixel (r, x) needs (r, x - 1), (r - 1, x) and (r - 1, x - 1). At step t lane r undoes pixel
// x = t - r: its left neighbour is the lane's own result of step t - 1, the pixel above is lane
// r - 1's result of step t - 1 and the one above-left lane r - 1's result of step t - 2. So one
// step is a vector add of the filtered bytes and the predictor, the results shifted up a lane
// are the next step's "above", and the previous "above" is the next "above-left". The filtered
// bytes in that skewed order are a transpose of the rows read r bytes early; the results are
// transposed back. Each lane keeps its own row's filter through masks.

using Bytes = std::uint8_t __attribute__((vector_size(16)));
using ByteMask = std::int8_t __attribute__((vector_size(16)));  // what comparing Bytes gives
constexpr int kBlockRows = 16;

inline Bytes load16(const std::uint8_t* p) {
  Bytes v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

/// Lane i of the result is lane idx[i] of the 32 lanes of (x, y): __builtin_shufflevector in
/// Clang and GCC 12, __builtin_shuffle in older GCC (Ubuntu 20.04's GCC 9).
#if defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12)
#define VINS_SHUFFLE_BYTES(x, y, ...) __builtin_shufflevector(x, y, __VA_ARGS__)
#else
#define VINS_SHUFFLE_BYTES(x, y, ...) __builtin_shuffle(x, y, Bytes{__VA_ARGS__})
#endif

inline Bytes bits(ByteMask m) { return reinterpret_cast<Bytes&>(m); }
inline Bytes minLanes(Bytes x, Bytes y) { return x < y ? x : y; }
inline Bytes maxLanes(Bytes x, Bytes y) { return x < y ? y : x; }

/// One round of the transpose: rows k and k + 8 interleaved into rows 2k and 2k + 1. Element
/// (row r, column c) moves to the place named by the 8 bits of (r, c) rotated left by one, so
/// four rounds swap r and c.
inline void interleaveRound(Bytes (&m)[16]) {
  Bytes t[16];
  for (int k = 0; k < 8; ++k) {
    t[2 * k] = VINS_SHUFFLE_BYTES(m[k], m[k + 8], 0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6,
                                  22, 7, 23);
    t[2 * k + 1] = VINS_SHUFFLE_BYTES(m[k], m[k + 8], 8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13,
                                      29, 14, 30, 15, 31);
  }
  for (int k = 0; k < 16; ++k) m[k] = t[k];
}

inline void transpose16(Bytes (&m)[16]) {
  for (int round = 0; round < 4; ++round) interleaveRound(m);
}

/// Per lane all ones where that lane's row has the filter.
struct FilterMasks {
  Bytes sub = {};
  Bytes up = {};
  Bytes average = {};
  Bytes paeth = {};
};

/// The predictors of all five filters per lane, each lane taking its own row's.
inline Bytes predictLanes(Bytes a, Bytes b, Bytes c, const FilterMasks& m) {
  const Bytes average = (a & b) + ((a ^ b) >> 1);  // (a + b) >> 1 without leaving 8 bits
  // Paeth in 8 bits: |b - c| and |a - c| fit; |a + b - 2c| = |(a - c) + (b - c)| is their sum
  // when the two differences have one sign, else the difference of their magnitudes. A sum
  // above 255 is held at 255, which leaves every comparison with pa and pb (at most 255) as it
  // was.
  const Bytes pa = maxLanes(b, c) - minLanes(b, c);
  const Bytes pb = maxLanes(a, c) - minLanes(a, c);
  const Bytes sum = pa + pb;
  const Bytes sum_held = sum | bits(sum < pa);
  const Bytes differ = maxLanes(pa, pb) - minLanes(pa, pb);
  const Bytes same_sign = bits((a >= c) == (b >= c));
  const Bytes pc = (sum_held & same_sign) | (differ & ~same_sign);
  const Bytes take_a = bits(pa <= pb) & bits(pa <= pc);
  const Bytes take_b = bits(pb <= pc);
  const Bytes b_or_c = (b & take_b) | (c & ~take_b);
  const Bytes paeth = (a & take_a) | (b_or_c & ~take_a);
  return (a & m.sub) | (b & m.up) | (average & m.average) | (paeth & m.paeth);
}

/// Rows [0, 16) of @p raw; @p above_padded is the image row above them (zeros for the first),
/// readable and zero from column cols to cols + kUnfilterSlack.
void unfilterBlock(const std::uint8_t* raw, int cols, const std::uint8_t* above_padded,
                   std::uint8_t* out, std::size_t out_step) {
  const std::size_t stride = static_cast<std::size_t>(cols) + 1;
  FilterMasks masks;
  const std::uint8_t* skewed[kBlockRows];  // skewed[r][t] is row r's filtered byte t - r
  for (int r = 0; r < kBlockRows; ++r) {
    const std::uint8_t* row = raw + stride * static_cast<std::size_t>(r);
    masks.sub[r] = row[0] == 1 ? 0xff : 0;
    masks.up[r] = row[0] == 2 ? 0xff : 0;
    masks.average[r] = row[0] == 3 ? 0xff : 0;
    masks.paeth[r] = row[0] == 4 ? 0xff : 0;
    skewed[r] = row + 1 - r;  // >= raw + 1: the rows before it are at least r bytes long
  }
  // Before its first pixel a lane's results must be 0: they are its "left" and the next lane's
  // "above-left" at column 0.
  Bytes started[kBlockRows];
  for (int j = 0; j < kBlockRows; ++j) {
    for (int r = 0; r < kBlockRows; ++r) started[j][r] = r <= j ? 0xff : 0;
  }
  const Bytes zero = {};
  Bytes left = {};        // the previous step's results
  Bytes above_left = {};  // the previous step's "above"
  const int steps = cols + kBlockRows - 1;
  for (int t0 = 0; t0 < steps; t0 += kBlockRows) {
    Bytes tile[kBlockRows];
    for (int r = 0; r < kBlockRows; ++r) tile[r] = load16(skewed[r] + t0);
    transpose16(tile);  // tile[j][r]: row r's filtered byte t0 + j - r
    for (int j = 0; j < kBlockRows; ++j) {
      Bytes above =
          VINS_SHUFFLE_BYTES(left, zero, 16, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14);
      above |= Bytes{above_padded[t0 + j]};
      Bytes v = tile[j] + predictLanes(left, above, above_left, masks);
      if (t0 == 0) v &= started[j];
      tile[j] = v;
      left = v;
      above_left = above;
    }
    transpose16(tile);  // tile[r][j]: row r's pixel t0 + j - r
    for (int r = 0; r < kBlockRows; ++r) {
      std::uint8_t* dst = out + out_step * static_cast<std::size_t>(r);
      const int x0 = t0 - r;
      if (x0 >= 0 && x0 + kBlockRows <= cols) {
        std::memcpy(dst + x0, &tile[r], sizeof(Bytes));
      } else {
        for (int j = 0; j < kBlockRows; ++j) {
          const int x = x0 + j;
          if (x >= 0 && x < cols) dst[x] = tile[r][j];
        }
      }
    }
  }
}

}  // namespace

void unfilterPngByRows(const std::uint8_t* raw, int cols, int rows, std::uint8_t* out,
                       std::size_t out_step) {
  unfilterRowsScalar(raw, cols, rows, nullptr, out, out_step);
}

void unfilterPng(const std::uint8_t* raw, int cols, int rows, std::uint8_t* out,
                 std::size_t out_step) {
  const std::size_t stride = static_cast<std::size_t>(cols) + 1;
  std::vector<std::uint8_t> above(static_cast<std::size_t>(cols) + kUnfilterSlack, 0);
  int y = 0;
  for (; y + kBlockRows <= rows; y += kBlockRows) {
    std::uint8_t* dst = out + out_step * static_cast<std::size_t>(y);
    unfilterBlock(raw + stride * static_cast<std::size_t>(y), cols, above.data(), dst, out_step);
    std::memcpy(above.data(), dst + out_step * (kBlockRows - 1), static_cast<std::size_t>(cols));
  }
  if (y < rows) {
    unfilterRowsScalar(raw + stride * static_cast<std::size_t>(y), cols, rows - y,
                       y == 0 ? nullptr : out + out_step * static_cast<std::size_t>(y - 1),
                       out + out_step * static_cast<std::size_t>(y), out_step);
  }
}

}  // namespace vins::runner
