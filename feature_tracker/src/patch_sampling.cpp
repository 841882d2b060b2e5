#include "vins/feature_tracker/patch_sampling.h"

#include <cstring>

namespace vins::tracker {
namespace {

using Lanes = float __attribute__((vector_size(kPatchLanes * sizeof(float))));
using IntLanes = std::int32_t __attribute__((vector_size(kPatchLanes * sizeof(std::int32_t))));

using Half = float __attribute__((vector_size(kPatchLanes / 2 * sizeof(float))));
using Wide = double __attribute__((vector_size(kPatchLanes / 2 * sizeof(double))));

/// A row's float lanes added into double lanes: lanes [0, n/2) into lo, [n/2, n) into hi.
inline void addToWide(const Lanes& v, Wide* lo, Wide* hi) {
  Half a;
  Half b;
  std::memcpy(&a, &v, sizeof(a));
  std::memcpy(&b, reinterpret_cast<const char*>(&v) + sizeof(a), sizeof(b));
  *lo += __builtin_convertvector(a, Wide);
  *hi += __builtin_convertvector(b, Wide);
}

/// The sum of the lanes of lo and hi, lane by lane from lane 0.
inline double wideSum(const Wide& lo, const Wide& hi) {
  double s = 0.0;
  for (int l = 0; l < kPatchLanes / 2; ++l) s += lo[l];
  for (int l = 0; l < kPatchLanes / 2; ++l) s += hi[l];
  return s;
}

/// The 2x2 neighbourhoods at (x0, y0) per lane: the 16 bits at row y0, column x0 (the upper
/// pair, the left pixel as the low byte) into *upper, the same one row down into *lower.
inline void readPairs(const std::uint8_t* image, std::size_t step, const IntLanes& x0,
                      const IntLanes& y0, IntLanes* upper, IntLanes* lower) {
  const IntLanes top = y0 * static_cast<std::int32_t>(step) + x0;
  alignas(32) std::int32_t up[kPatchLanes];
  alignas(32) std::int32_t down[kPatchLanes];
  for (int l = 0; l < kPatchLanes; ++l) {
    const std::uint8_t* p = image + static_cast<std::size_t>(top[l]);
    std::uint16_t a;
    std::uint16_t b;
    std::memcpy(&a, p, 2);
    std::memcpy(&b, p + step, 2);
    up[l] = a;
    down[l] = b;
  }
  std::memcpy(upper, up, sizeof(up));
  std::memcpy(lower, down, sizeof(down));
}

/// Patch rows whose float sums are gathered before they are moved to double.
constexpr int kRowsPerFlush = 3;

}  // namespace


/// Lane-wise in float: the positions along a patch row, their bilinear weights and the products;
/// each lane's sums are moved to double lanes every kRowsPerFlush rows (9 terms per lane for the
/// default 21x21 patch), so a sum's rounding stays near 1e-6 of its terms' magnitude. A position
/// is exact to 6e-5 px at 750 px. The padding lanes of a row sample its last pixel and are
/// weighted 0.
void samplePatch(const PatchSampleInput& in, PatchSampleSums* out) {
  const int half = in.half_px;
  const int side = 2 * half + 1;
  const int stride = in.row_stride;
  const int blocks = stride / kPatchLanes;
  const std::size_t plane = static_cast<std::size_t>(side) * stride;
  constexpr int kMaxBlocks = (2 * kMaxPatchHalf + 1 + kPatchLanes - 1) / kPatchLanes;
  Lanes off_x[kMaxBlocks];
  Lanes off_y[kMaxBlocks];
  Lanes used[kMaxBlocks];
  for (int b = 0; b < blocks; ++b) {
    for (int l = 0; l < kPatchLanes; ++l) {
      const int lane = b * kPatchLanes + l;
      const int j = lane < side ? lane : side - 1;
      off_x[b][l] = static_cast<float>(in.a[0] * j);
      off_y[b][l] = static_cast<float>(in.a[2] * j);
      used[b][l] = lane < side ? 1.0f : 0.0f;
    }
  }
  // The sums in double lanes ([0] lanes 0-3, [1] lanes 4-7): i, ii, it, then the six SD^T I.
  Wide wide[9][2] = {};
  Lanes acc_i = {};
  Lanes acc_ii = {};
  Lanes acc_it = {};
  Lanes acc_sd[6] = {};
  for (int dy = -half; dy <= half; ++dy) {
    const float row_x = static_cast<float>(in.a[0] * -half + in.a[1] * dy + in.t_px[0]);
    const float row_y = static_cast<float>(in.a[2] * -half + in.a[3] * dy + in.t_px[1]);
    const std::size_t row0 = static_cast<std::size_t>(dy + half) * stride;
    for (int b = 0; b < blocks; ++b) {
      const Lanes x = row_x + off_x[b];
      const Lanes y = row_y + off_y[b];
      const IntLanes x0 = __builtin_convertvector(x, IntLanes);  // >= 0: truncation is floor
      const IntLanes y0 = __builtin_convertvector(y, IntLanes);
      const Lanes ax = x - __builtin_convertvector(x0, Lanes);
      const Lanes ay = y - __builtin_convertvector(y0, Lanes);
      IntLanes upper;
      IntLanes lower;
      readPairs(in.image, in.step, x0, y0, &upper, &lower);
      const Lanes u0 = __builtin_convertvector(upper & 0xff, Lanes);
      const Lanes u1 = __builtin_convertvector(upper >> 8, Lanes);
      const Lanes d0 = __builtin_convertvector(lower & 0xff, Lanes);
      const Lanes d1 = __builtin_convertvector(lower >> 8, Lanes);
      const Lanes top = u0 + ax * (u1 - u0);
      const Lanes bottom = d0 + ax * (d1 - d0);
      const Lanes g = (top + ay * (bottom - top)) * used[b];
      const std::size_t k = row0 + static_cast<std::size_t>(b) * kPatchLanes;
      Lanes t;
      std::memcpy(&t, in.grey + k, sizeof(t));
      acc_i += g;
      acc_ii += g * g;
      acc_it += g * t;
      for (int j = 0; j < 6; ++j) {
        Lanes sd;
        std::memcpy(&sd, in.steepest + j * plane + k, sizeof(sd));
        acc_sd[j] += g * sd;
      }
    }
    if ((dy + half) % kRowsPerFlush != kRowsPerFlush - 1 && dy != half) continue;
    addToWide(acc_i, &wide[0][0], &wide[0][1]);
    addToWide(acc_ii, &wide[1][0], &wide[1][1]);
    addToWide(acc_it, &wide[2][0], &wide[2][1]);
    for (int j = 0; j < 6; ++j) addToWide(acc_sd[j], &wide[3 + j][0], &wide[3 + j][1]);
    acc_i = Lanes{};
    acc_ii = Lanes{};
    acc_it = Lanes{};
    for (Lanes& a : acc_sd) a = Lanes{};
  }
  PatchSampleSums s;
  s.sum_i = wideSum(wide[0][0], wide[0][1]);
  s.sum_ii = wideSum(wide[1][0], wide[1][1]);
  s.sum_it = wideSum(wide[2][0], wide[2][1]);
  for (int j = 0; j < 6; ++j) s.sd_i[j] = wideSum(wide[3 + j][0], wide[3 + j][1]);
  *out = s;
}

}  // namespace vins::tracker
