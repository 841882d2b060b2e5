// Clahe's row blend compiled for AVX2 (this file only, with -mavx2 -ffp-contract=off).
#include <immintrin.h>

#include "clahe_blend.h"

namespace vins::tracker {

namespace {

/// Eight pixels from column x: cv::CLAHE's expression in its order, one rounding per operation.
inline __m256i blend8(const ClaheBlendRow& r, int x, __m256 ya, __m256 ya1) {
  const std::uint32_t* p = r.packed;
  const std::int32_t* b = r.base + x;
  const std::uint8_t* g = r.src + x;
  const __m256i w = _mm256_setr_epi32(
      static_cast<int>(p[b[0] + g[0]]), static_cast<int>(p[b[1] + g[1]]),
      static_cast<int>(p[b[2] + g[2]]), static_cast<int>(p[b[3] + g[3]]),
      static_cast<int>(p[b[4] + g[4]]), static_cast<int>(p[b[5] + g[5]]),
      static_cast<int>(p[b[6] + g[6]]), static_cast<int>(p[b[7] + g[7]]));
  const __m256i byte = _mm256_set1_epi32(255);
  const __m256 ul = _mm256_cvtepi32_ps(_mm256_and_si256(w, byte));
  const __m256 ur = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(w, 8), byte));
  const __m256 ll = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(w, 16), byte));
  const __m256 lr = _mm256_cvtepi32_ps(_mm256_srli_epi32(w, 24));
  const __m256 xa = _mm256_loadu_ps(r.xa + x);
  const __m256 xa1 = _mm256_loadu_ps(r.xa1 + x);
  const __m256 upper = _mm256_add_ps(_mm256_mul_ps(ul, xa1), _mm256_mul_ps(ur, xa));
  const __m256 lower = _mm256_add_ps(_mm256_mul_ps(ll, xa1), _mm256_mul_ps(lr, xa));
  const __m256 res = _mm256_add_ps(_mm256_mul_ps(upper, ya1), _mm256_mul_ps(lower, ya));
  const __m256 magic = _mm256_set1_ps(kClaheRoundMagic);
  return _mm256_cvttps_epi32(_mm256_sub_ps(_mm256_add_ps(res, magic), magic));
}

}  // namespace

int claheBlendRowAvx2(const ClaheBlendRow& r) {
  const __m256 ya = _mm256_set1_ps(r.ya);
  const __m256 ya1 = _mm256_set1_ps(r.ya1);
  int x = 0;
  for (; x + 16 <= r.cols; x += 16) {
    // 16 values in [0, 255] to bytes: packs gives [a0-3 b0-3 | a4-7 b4-7], the permute orders it.
    const __m256i words = _mm256_permute4x64_epi64(
        _mm256_packs_epi32(blend8(r, x, ya, ya1), blend8(r, x + 8, ya, ya1)), 0xd8);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(r.dst + x),
                     _mm_packus_epi16(_mm256_castsi256_si128(words),
                                      _mm256_extracti128_si256(words, 1)));
  }
  return x;
}

}  // namespace vins::tracker
