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

/// Samples the warped patch I(W(x)) of @p tpl's size into @p out; false when it leaves the image.
bool sampleWarped(const cv::Mat& im, const AffineWarp& w, int half, std::vector<double>* out) {
  out->clear();
  for (int dy = -half; dy <= half; ++dy) {
    for (int dx = -half; dx <= half; ++dx) {
      const double x = w.A(0, 0) * dx + w.A(0, 1) * dy + w.t_px.x();
      const double y = w.A(1, 0) * dx + w.A(1, 1) * dy + w.t_px.y();
      double g = 0.0;
      if (!sampleBilinear(im, x, y, &g)) return false;
      out->push_back(g);
    }
  }
  return true;
}

struct Moments {
  double mean_i = 0.0;
  double mean_t = 0.0;
  double var_i = 0.0;
  double var_t = 0.0;
  double cov = 0.0;
};

Moments moments(const std::vector<double>& warped, const std::vector<float>& grey) {
  Moments m;
  const double n = static_cast<double>(warped.size());
  for (std::size_t k = 0; k < warped.size(); ++k) {
    m.mean_i += warped[k];
    m.mean_t += grey[k];
  }
  m.mean_i /= n;
  m.mean_t /= n;
  for (std::size_t k = 0; k < warped.size(); ++k) {
    const double di = warped[k] - m.mean_i;
    const double dt = grey[k] - m.mean_t;
    m.var_i += di * di;
    m.var_t += dt * dt;
    m.cov += di * dt;
  }
  return m;
}

}  // namespace

std::optional<PatchTemplate> makePatchTemplate(const cv::Mat& mono8, const cv::Point2f& centre_px,
                                               int half_px) {
  if (mono8.empty() || mono8.type() != CV_8UC1 || half_px < 1) return std::nullopt;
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
  PatchTemplate tpl;
  tpl.half_px = half_px;
  const std::size_t n = static_cast<std::size_t>(2 * half_px + 1) * (2 * half_px + 1);
  tpl.grey.reserve(n);
  tpl.steepest.reserve(n);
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
      tpl.grey.push_back(static_cast<float>(at(dx, dy)));
      tpl.steepest.push_back(sd);
    }
  }
  // Project the brightness model out of the steepest-descent images (Baker and Matthews, part 3,
  // "project out"): the error refinePatch() forms, after fitting gain and offset, is orthogonal to
  // the constant image and to T; without the projection the Hessian over-counts those directions
  // and Gauss-Newton converges only linearly (about 0.8 per iteration on a 6 % scale change).
  double mean_t = 0.0;
  for (const float g : tpl.grey) mean_t += g;
  mean_t /= static_cast<double>(n);
  double var_t = 0.0;
  Eigen::Matrix<double, 6, 1> sum_sd = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> sum_sd_t = Eigen::Matrix<double, 6, 1>::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const double dt = tpl.grey[k] - mean_t;
    var_t += dt * dt;
    sum_sd += tpl.steepest[k];
    sum_sd_t += tpl.steepest[k] * dt;
  }
  if (!(var_t > 0.0)) return std::nullopt;
  for (std::size_t k = 0; k < n; ++k) {
    const double dt = tpl.grey[k] - mean_t;
    tpl.steepest[k] -= sum_sd / static_cast<double>(n) + sum_sd_t * (dt / var_t);
    hessian.noalias() += tpl.steepest[k] * tpl.steepest[k].transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(hessian);
  const double max_ev = eig.eigenvalues().maxCoeff();
  if (!(max_ev > 0.0) || eig.eigenvalues().minCoeff() < kMinHessianRatio * max_ev) {
    return std::nullopt;
  }
  tpl.hessian_inv = hessian.inverse();
  return tpl;
}

PatchRefineResult refinePatch(const cv::Mat& mono8, const PatchTemplate& tpl,
                              const AffineWarp& start, const PatchRefineOptions& options) {
  PatchRefineResult result;
  result.warp = start;
  AffineWarp w = start;
  std::vector<double> warped;
  warped.reserve(tpl.grey.size());
  bool converged = false;
  for (int it = 0; it < options.max_iterations && !converged; ++it) {
    result.iterations = it + 1;
    if (!sampleWarped(mono8, w, tpl.half_px, &warped)) {
      result.status = RefineStatus::kOutside;
      return result;
    }
    // Brightness: I(W(x)) ~ gain T(x) + offset, fitted in closed form each iteration.
    const Moments m = moments(warped, tpl.grey);
    if (!(m.var_t > 0.0) || !(m.cov > 0.0)) {
      result.status = RefineStatus::kDissimilar;
      return result;
    }
    const double gain = m.cov / m.var_t;
    const double offset = m.mean_i - gain * m.mean_t;
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t k = 0; k < warped.size(); ++k) {
      const double e = (warped[k] - offset) / gain - tpl.grey[k];
      b.noalias() += tpl.steepest[k] * e;
    }
    const Eigen::Matrix<double, 6, 1> dp = tpl.hessian_inv * b;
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
  if (!sampleWarped(mono8, w, tpl.half_px, &warped)) {
    result.status = RefineStatus::kOutside;
    return result;
  }
  const Moments m = moments(warped, tpl.grey);
  result.ncc = (m.var_i > 0.0 && m.var_t > 0.0) ? m.cov / std::sqrt(m.var_i * m.var_t) : 0.0;
  if (!(result.ncc >= options.min_ncc)) {
    result.status = RefineStatus::kDissimilar;
    return result;
  }
  result.status = RefineStatus::kOk;
  result.warp = w;
  return result;
}

}  // namespace vins::tracker
