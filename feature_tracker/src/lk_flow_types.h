#pragma once
// Plain types shared by lk_flow.cpp and the two compilations of lk_flow_kernel.h (built-in types
// only: see lk_flow_kernel.h).

#include <cstddef>
#include <cstdint>

namespace vins::tracker {

constexpr int kLkMaxWindow = 31;
/// OpenCV's scale of G and b (FLT_SCALE, 2^-20): the minimum-eigenvalue threshold is in it.
constexpr float kLkScharrScale = 1.0f / 1048576.0f;
/// Scharr units per grey level per px ([3 10 3] smoothing times the central difference).
constexpr float kLkScharrGain = 32.0f;
constexpr float kLkMinDeterminant = 1.1920929e-07f;  ///< FLT_EPSILON, as OpenCV
constexpr float kLkOscillationPx = 0.01f;

/// One pyramid level of both images: the level's pixels (row 0, column 0), its size and the
/// border of valid pixels the pyramid keeps around it on every side.
struct LkLevelView {
  const std::uint8_t* prev = nullptr;
  const std::uint8_t* next = nullptr;
  std::ptrdiff_t prev_step = 0;
  std::ptrdiff_t next_step = 0;
  int cols = 0;
  int rows = 0;
  int border = 0;
};

struct LkKernelParams {
  int window = 21;
  int max_level = 3;
  int max_iterations = 30;
  float epsilon_sq = 1e-4f;
  float min_eigenvalue = 1e-4f;
};

/// The per-point routine, one per instruction set (lk_flow.cpp, lk_flow_avx2.cpp).
bool lkTrackPointPortable(const LkLevelView* levels, const LkKernelParams& p, float prev_x,
                          float prev_y, float* out_x, float* out_y);
bool lkTrackPointAvx2(const LkLevelView* levels, const LkKernelParams& p, float prev_x,
                      float prev_y, float* out_x, float* out_y);

}  // namespace vins::tracker
