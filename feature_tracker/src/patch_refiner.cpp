#include "vins/feature_tracker/patch_refiner.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace vins::tracker {

namespace {

/// Relative size of the Hessian's smallest eigenvalue below which a patch is untrackable.
constexpr double kMinHessianRatio = 1e-9;

/// Bilinear grey level of @p im at (@p x, @p y); false when the 2x2 neighbourhood is not inside.
inline bool sampleBilinear(const cv::Mat& im, double x, double y, double* out) {
  if (!(x >= 0.0 && y >= 0.0 && x < static_cast<double>(im.cols - 1) &&
        y < static_cast<double>(im.rows - 1))) {
    return false;
  }
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const double ax = x - x0;
  const double ay = y - y0;
  const std::uint8_t* r0 = im.ptr<std::uint8_t>(y0) + x0;
  const std::uint8_t* r1 = im.ptr<std::uint8_t>(y0 + 1) + x0;
  *out = (1.0 - ay) * ((1.0 - ax) * r0[0] + ax * r0[1]) + ay * ((1.0 - ax) * r1[0] + ax * r1[1]);
  return true;
}

/// What one pass over the warped patch gathers: grey-level moments and the steepest-descent
/// projection of the warped grey levels.
struct PatchSums {
  double sum_i = 0.0;   ///< sum I(W(x))
  double sum_ii = 0.0;  ///< sum I(W(x))^2
  double sum_it = 0.0;  ///< sum I(W(x)) T(x)
  Eigen::Matrix<double, 6, 1> sd_i = Eigen::Matrix<double, 6, 1>::Zero();  ///< sum SD(x) I(W(x))
};

/// True when the whole warped patch samples inside the image (the warp is affine, so checking
/// the corners is enough).
bool warpedPatchInside(const cv::Mat& im, const AffineWarp& w, int half) {
  for (const int sx : {-1, 1}) {
    for (const int sy : {-1, 1}) {
      const Eigen::Vector2d c = w.A * Eigen::Vector2d(sx * half, sy * half) + w.t_px;
      if (!(c.x() >= 0.0 && c.y() >= 0.0 && c.x() < static_cast<double>(im.cols - 1) &&
            c.y() < static_cast<double>(im.rows - 1))) {
        return false;
      }
    }
  }
  return true;
}

/// One pass over the patch warped by @p w (patch_sampling.h); false when it leaves the image.
bool accumulate(const cv::Mat& im, const PatchTemplate& tpl, const AffineWarp& w, PatchSums* out) {
  if (!warpedPatchInside(im, w, tpl.half_px)) return false;
  PatchSampleSums sums;
  samplePatch(patchSampleInput(im, tpl, w), &sums);
  out->sum_i = sums.sum_i;
  out->sum_ii = sums.sum_ii;
  out->sum_it = sums.sum_it;
  for (int j = 0; j < 6; ++j) out->sd_i(j) = sums.sd_i[j];
  return true;
}

}  // namespace

PatchSampleInput patchSampleInput(const cv::Mat& mono8, const PatchTemplate& tpl,
                                  const AffineWarp& w) {
  PatchSampleInput in;
  in.image = mono8.data;
  in.step = mono8.step[0];
  in.half_px = tpl.half_px;
  in.row_stride = tpl.row_stride;
  in.grey = tpl.grey.data();
  in.steepest = tpl.steepest.data();
  in.a[0] = w.A(0, 0);
  in.a[1] = w.A(0, 1);
  in.a[2] = w.A(1, 0);
  in.a[3] = w.A(1, 1);
  in.t_px[0] = w.t_px.x();
  in.t_px[1] = w.t_px.y();
  return in;
}

std::optional<PatchTemplate> makePatchTemplate(const cv::Mat& mono8, const cv::Point2f& centre_px,
                                               int half_px) {
  if (mono8.empty() || mono8.type() != CV_8UC1 || half_px < 1 || half_px > kMaxPatchHalf) {
    return std::nullopt;
  }
  const int ring = half_px + 1;
  const int side = 2 * ring + 1;
  std::vector<double> big(static_cast<std::size_t>(side) * side);
  for (int dy = -ring; dy <= ring; ++dy) {
    for (int dx = -ring; dx <= ring; ++dx) {
      double g = 0.0;
      if (!sampleBilinear(mono8, centre_px.x + dx, centre_px.y + dy, &g)) return std::nullopt;
      big[static_cast<std::size_t>((dy + ring) * side + dx + ring)] = g;
    }
  }
  const int patch_side = 2 * half_px + 1;
  const std::size_t n = static_cast<std::size_t>(patch_side) * patch_side;
  std::vector<float> grey;
  std::vector<Eigen::Matrix<double, 6, 1>> steepest;
  grey.reserve(n);
  steepest.reserve(n);
  Eigen::Matrix<double, 6, 6> hessian = Eigen::Matrix<double, 6, 6>::Zero();
  auto at = [&](int dx, int dy) {
    return big[static_cast<std::size_t>((dy + ring) * side + dx + ring)];
  };
  for (int dy = -half_px; dy <= half_px; ++dy) {
    for (int dx = -half_px; dx <= half_px; ++dx) {
      const double gx = 0.5 * (at(dx + 1, dy) - at(dx - 1, dy));
      const double gy = 0.5 * (at(dx, dy + 1) - at(dx, dy - 1));
      Eigen::Matrix<double, 6, 1> sd;
      sd << gx * dx, gx * dy, gy * dx, gy * dy, gx, gy;
      grey.push_back(static_cast<float>(at(dx, dy)));
      steepest.push_back(sd);
    }
  }
  // Project the brightness model out of the steepest-descent images (Baker and Matthews, part 3,
  // "project out"): the error refinePatch() forms, after fitting gain and offset, is orthogonal to
  // the constant image and to T; without the projection the Hessian over-counts those directions
  // and Gauss-Newton converges only linearly (about 0.8 per iteration on a 6 % scale change).
  double mean_t = 0.0;
  for (const float g : grey) mean_t += g;
  mean_t /= static_cast<double>(n);
  double var_t = 0.0;
  Eigen::Matrix<double, 6, 1> sum_sd = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> sum_sd_t = Eigen::Matrix<double, 6, 1>::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const double dt = grey[k] - mean_t;
    var_t += dt * dt;
    sum_sd += steepest[k];
    sum_sd_t += steepest[k] * dt;
  }
  if (!(var_t > 0.0)) return std::nullopt;
  for (std::size_t k = 0; k < n; ++k) {
    const double dt = grey[k] - mean_t;
    steepest[k] -= sum_sd / static_cast<double>(n) + sum_sd_t * (dt / var_t);
    hessian.noalias() += steepest[k] * steepest[k].transpose();
  }
  // Only the eigenvalues: the same iterations without accumulating the eigenvectors.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(hessian,
                                                                       Eigen::EigenvaluesOnly);
  const double max_ev = eig.eigenvalues().maxCoeff();
  if (!(max_ev > 0.0) || eig.eigenvalues().minCoeff() < kMinHessianRatio * max_ev) {
    return std::nullopt;
  }
  PatchTemplate tpl;
  tpl.half_px = half_px;
  tpl.pixels = static_cast<int>(n);
  tpl.mean_t = mean_t;
  tpl.var_t = var_t;
  tpl.hessian_inv = hessian.inverse();
  // The sampling loop's layout: rows padded to whole vector blocks, parameters as planes.
  tpl.row_stride = (patch_side + kPatchLanes - 1) / kPatchLanes * kPatchLanes;
  const std::size_t plane = static_cast<std::size_t>(patch_side) * tpl.row_stride;
  tpl.grey.assign(plane, 0.0f);
  tpl.steepest.assign(6 * plane, 0.0f);
  for (int r = 0; r < patch_side; ++r) {
    for (int c = 0; c < patch_side; ++c) {
      const std::size_t k = static_cast<std::size_t>(r) * patch_side + c;
      const std::size_t padded = static_cast<std::size_t>(r) * tpl.row_stride + c;
      tpl.grey[padded] = grey[k];
      for (int j = 0; j < 6; ++j) {
        tpl.steepest[j * plane + padded] = static_cast<float>(steepest[k](j));
      }
    }
  }
  return tpl;
}

PatchRefineResult refinePatch(const cv::Mat& mono8, const PatchTemplate& tpl,
                              const AffineWarp& start, const PatchRefineOptions& options) {
  PatchRefineResult result;
  result.warp = start;
  AffineWarp w = start;
  const double n = static_cast<double>(tpl.pixels);
  PatchSums sums;
  bool converged = false;
  for (int it = 0; it < options.max_iterations && !converged; ++it) {
    result.iterations = it + 1;
    if (!accumulate(mono8, tpl, w, &sums)) {
      result.status = RefineStatus::kOutside;
      return result;
    }
    // Brightness: I(W(x)) ~ gain T(x) + offset, fitted in closed form. The error
    // e = (I(W(x)) - offset) / gain - T(x) then has no component along 1 or T, and neither have
    // the projected steepest-descent images, so SD^T e reduces to SD^T I / gain.
    const double cov = sums.sum_it - sums.sum_i * tpl.mean_t;
    if (!(cov > 0.0)) {
      result.status = RefineStatus::kDissimilar;
      return result;
    }
    const double gain = cov / tpl.var_t;
    const Eigen::Matrix<double, 6, 1> dp = tpl.hessian_inv * (sums.sd_i / gain);
    // Inverse composition: W <- W o W(dp)^-1, W(dp)(x) = (I + D) x + d.
    Eigen::Matrix2d M;
    M << 1.0 + dp(0), dp(1), dp(2), 1.0 + dp(3);
    if (!(std::abs(M.determinant()) > 1e-6)) {
      result.status = RefineStatus::kNotConverged;
      return result;
    }
    const Eigen::Matrix2d A_new = w.A * M.inverse();
    const Eigen::Vector2d t_new = w.t_px - A_new * dp.tail<2>();
    // Converged when no pixel of the patch moves more than converged_px (the corners move most).
    double moved_px = 0.0;
    for (const double sx : {-1.0, 1.0}) {
      for (const double sy : {-1.0, 1.0}) {
        const Eigen::Vector2d corner(sx * tpl.half_px, sy * tpl.half_px);
        moved_px = std::max(moved_px, ((A_new - w.A) * corner + (t_new - w.t_px)).norm());
      }
    }
    converged = moved_px < options.converged_px;
    w.A = A_new;
    w.t_px = t_new;
    if (!w.A.allFinite() || !w.t_px.allFinite() ||
        (w.t_px - start.t_px).norm() > options.max_shift_px) {
      result.status = RefineStatus::kShifted;
      return result;
    }
  }
  if (!converged) {
    result.status = RefineStatus::kNotConverged;
    return result;
  }
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(w.A);
  if (svd.singularValues()(1) < options.min_singular ||
      svd.singularValues()(0) > options.max_singular) {
    result.status = RefineStatus::kDeformed;
    return result;
  }
  if (!accumulate(mono8, tpl, w, &sums)) {
    result.status = RefineStatus::kOutside;
    return result;
  }
  const double var_i = sums.sum_ii - sums.sum_i * sums.sum_i / n;
  const double cov = sums.sum_it - sums.sum_i * tpl.mean_t;
  result.ncc = (var_i > 0.0) ? cov / std::sqrt(var_i * tpl.var_t) : 0.0;
  if (!(result.ncc >= options.min_ncc)) {
    result.status = RefineStatus::kDissimilar;
    return result;
  }
  result.status = RefineStatus::kOk;
  result.warp = w;
  return result;
}

}  // namespace vins::tracker
