#pragma once
/// @file
/// @brief The sampling pass of track_refinement: one affine-warped patch of an 8-bit image,
/// bilinearly sampled, reduced to the sums the Gauss-Newton step and the NCC need: float lanes
/// of GCC vector extensions (SSE2 on x86-64, NEON on arm64), the 2x2 neighbourhoods read with
/// scalar loads.

#include <cstddef>
#include <cstdint>

namespace vins::tracker {

/// Float lanes of the sampling loop; template rows are padded to a multiple of it.
constexpr int kPatchLanes = 8;
/// Largest template half side the sampling loop takes (its per-row tables are on the stack).
constexpr int kMaxPatchHalf = 63;

struct PatchSampleInput {
  const std::uint8_t* image = nullptr;  ///< row-major 8-bit image
  std::size_t step = 0;                 ///< bytes per image row
  int half_px = 0;                      ///< the patch is (2 half + 1)^2 pixels
  int row_stride = 0;                   ///< padded template row length (multiple of kPatchLanes)
  const float* grey = nullptr;          ///< T(x), (2 half + 1) rows of row_stride, padding 0
  const float* steepest = nullptr;      ///< 6 planes like grey (parameter j at j * plane)
  double a[4] = {1.0, 0.0, 0.0, 1.0};   ///< the warp's A, row-major
  double t_px[2] = {0.0, 0.0};          ///< the warp's t
};

struct PatchSampleSums {
  double sum_i = 0.0;   ///< sum I(W(x))
  double sum_ii = 0.0;  ///< sum I(W(x))^2
  double sum_it = 0.0;  ///< sum I(W(x)) T(x)
  double sd_i[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  ///< sum SD(x) I(W(x))
};

/// @brief Samples the patch; every 2x2 neighbourhood the warp reaches must lie inside the image
/// (the caller checks the warped corners).
void samplePatch(const PatchSampleInput& in, PatchSampleSums* out);

}  // namespace vins::tracker
