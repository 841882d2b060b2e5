#pragma once
// The blend of one row of Clahe::apply (clahe.cpp), and its AVX2 variant in clahe_avx2.cpp.

#include <cstdint>

namespace vins::tracker {

/// One row: out[x] = round((ul xa1 + ur xa) ya1 + (ll xa1 + lr xa) ya), the four table entries
/// packed in the word packed[base[x] + src[x]] (upper-left in the low byte).
struct ClaheBlendRow {
  const std::uint32_t* packed;
  const std::int32_t* base;
  const float* xa;   ///< per column: weight of the right tile
  const float* xa1;  ///< per column: weight of the left tile
  float ya;          ///< weight of the lower tile row
  float ya1;         ///< weight of the upper tile row
  const std::uint8_t* src;
  std::uint8_t* dst;
  int cols;
};

/// Round to nearest, ties to even (what cvRound does in the default rounding mode) for
/// 0 <= v < 2^22: adding 1.5 * 2^23 leaves no fraction bits, so the sum is rounded by the FPU.
constexpr float kClaheRoundMagic = 12582912.0f;

/// Blends the row's first cols / 16 * 16 pixels with AVX2 (eight lanes; the words read one by
/// one, faster than a hardware gather on Zen 2), the same bytes as the portable loop; returns how
/// many it blended. Only in builds for
/// x86-64 (clahe_avx2.cpp) and only to be called when the processor has AVX2.
int claheBlendRowAvx2(const ClaheBlendRow& row);

}  // namespace vins::tracker
