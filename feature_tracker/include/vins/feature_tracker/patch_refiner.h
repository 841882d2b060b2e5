#pragma once
/// @file
/// @brief Drift-free sub-pixel refinement of a tracked point against its first appearance.
///
/// Frame-to-frame pyramidal LK (the original's tracker) fits a pure translation of a 21x21
/// window between consecutive images. When the patch deforms (scale change when approaching a
/// surface, perspective, rotation), the translation that best explains the window is not the
/// motion of its centre, and that small bias adds up over every image of a track: on the rendered
/// `short` preset the error grows linearly from 0.05 px after one image to 0.8 px after 40.
///
/// Here the patch around the point in the image where it was detected is kept as a template, and
/// on every published image the point is re-aligned to it with an affine warp and an affine
/// brightness model (gain and offset, which absorbs CLAHE's changing local mapping), using the LK
/// position as the start. Because each alignment goes back to the same template, errors do not
/// accumulate. The solver is inverse-compositional Gauss-Newton (Baker and Matthews, "Lucas-Kanade
/// 20 Years On", IJCV 2004, section 3.2): the template's steepest-descent images and Hessian are
/// computed once at birth, and each iteration only samples the image.
///
/// The warp maps template coordinates x (pixels relative to the template centre) to image pixels:
///   W(x) = A x + t,
/// with the 6 parameters p = (A - I row-major, t).

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "vins/feature_tracker/patch_sampling.h"

namespace vins::tracker {

/// @brief A point's appearance where it was detected (or re-anchored).
///
/// The per-pixel arrays are laid out for the sampling loop (patch_sampling.h): row-major, each
/// patch row padded with zeros to row_stride (a multiple of kPatchLanes).
struct PatchTemplate {
  int half_px = 0;     ///< the patch is (2 half + 1)^2 pixels
  int row_stride = 0;  ///< padded row length
  std::vector<float> grey;               ///< T(x), (2 half + 1) rows of row_stride
  /// grad T(x) dW/dp at p = 0 per pixel, with the brightness directions (1 and T) projected out:
  /// parameter j of pixel k at steepest[j * rows * row_stride + k]
  std::vector<float> steepest;
  int pixels = 0;       ///< (2 half + 1)^2
  double mean_t = 0.0;  ///< mean of T
  double var_t = 0.0;   ///< sum of (T - mean_t)^2
  Eigen::Matrix<double, 6, 6> hessian_inv = Eigen::Matrix<double, 6, 6>::Zero();
};

/// @brief Template-to-image warp W(x) = A x + t [px].
struct AffineWarp {
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t_px = Eigen::Vector2d::Zero();
};

struct PatchRefineOptions {
  int half_px = 10;              ///< template half side: 21x21 as the LK window
  int max_iterations = 15;
  double converged_px = 0.01;    ///< stop when no patch pixel moves more than this in one step
  double max_shift_px = 2.0;     ///< give up when the result is this far from the start
  double min_ncc = 0.85;         ///< zero-mean normalized correlation required at the end
  double min_singular = 0.33;    ///< allowed range of A's singular values (scale change)
  double max_singular = 3.0;
};

/// @brief Why a refinement succeeded or not.
enum class RefineStatus {
  kOk,
  kOutside,      ///< the warped patch left the image
  kNotConverged, ///< no convergence within max_iterations
  kShifted,      ///< moved more than max_shift_px from the start
  kDeformed,     ///< A out of the allowed scale range
  kDissimilar,   ///< NCC below min_ncc, or no contrast
};

struct PatchRefineResult {
  RefineStatus status = RefineStatus::kOutside;
  AffineWarp warp;  ///< the refined warp (the start when status is not kOk)
  double ncc = 0.0;
  int iterations = 0;
};

/// @brief Builds the template of @p mono8 (CV_8UC1) centred at @p centre_px (bilinear, so a
/// sub-pixel centre is fine). nullopt when the patch (plus a 1-pixel ring for the gradient) is
/// not inside the image, when it has no texture (singular Hessian), or when @p half_px is not in
/// [1, kMaxPatchHalf].
std::optional<PatchTemplate> makePatchTemplate(const cv::Mat& mono8, const cv::Point2f& centre_px,
                                               int half_px);

/// @brief The sampling loop's input for @p tpl warped by @p w into @p mono8 (CV_8UC1); the
/// caller makes sure the warped patch is inside the image.
PatchSampleInput patchSampleInput(const cv::Mat& mono8, const PatchTemplate& tpl,
                                  const AffineWarp& w);

/// @brief Aligns @p tpl to @p mono8 starting from @p start (its t_px: the LK position).
PatchRefineResult refinePatch(const cv::Mat& mono8, const PatchTemplate& tpl,
                              const AffineWarp& start, const PatchRefineOptions& options);

}  // namespace vins::tracker
