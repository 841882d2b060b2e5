#include "vins/estimator/initialization/extrinsic_rotation.h"

#include <Eigen/SVD>
#include <cmath>

namespace vins::estimator {
namespace {

/// Consecutive frames have small baselines: count every point in front of both cameras.
constexpr double kCheiralityMaxDepthBaselines = 1e9;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

/// [q]_L with [q]_L p = q ⊗ p, on Eigen's coefficient order (x, y, z, w).
Eigen::Matrix4d leftMatrix(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d L;
  L.topLeftCorner<3, 3>() = q.w() * Eigen::Matrix3d::Identity() + skew(q.vec());
  L.topRightCorner<3, 1>() = q.vec();
  L.bottomLeftCorner<1, 3>() = -q.vec().transpose();
  L(3, 3) = q.w();
  return L;
}

/// [p]_R with [p]_R q = q ⊗ p, on Eigen's coefficient order (x, y, z, w).
Eigen::Matrix4d rightMatrix(const Eigen::Quaterniond& p) {
  Eigen::Matrix4d R;
  R.topLeftCorner<3, 3>() = p.w() * Eigen::Matrix3d::Identity() - skew(p.vec());
  R.topRightCorner<3, 1>() = p.vec();
  R.bottomLeftCorner<1, 3>() = -p.vec().transpose();
  R(3, 3) = p.w();
  return R;
}

Eigen::Quaterniond canonical(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

}  // namespace

ExtrinsicRotationCalibrator::ExtrinsicRotationCalibrator(const ExtrinsicRotationParams& params)
    : params_(params) {}

void ExtrinsicRotationCalibrator::reset() {
  q_b_.clear();
  q_c_.clear();
  R_b_c_.setIdentity();
  sigma2_ = 0.0;
  sigma1_ = 0.0;
  calibrated_ = false;
  skipped_ = 0;
}

bool ExtrinsicRotationCalibrator::addMeasurement(const Correspondences& corres_k_k1,
                                                 const Eigen::Quaterniond& q_bk_bk1,
                                                 Eigen::Matrix3d* R_b_c) {
  Eigen::Matrix3d R_ck_ck1;
  Eigen::Vector3d t_ck_ck1;
  if (!solveRelativePose(corres_k_k1, &R_ck_ck1, &t_ck_ck1, nullptr,
                         kCheiralityMaxDepthBaselines)) {
    ++skipped_;
    if (calibrated_ && R_b_c != nullptr) *R_b_c = R_b_c_;
    return calibrated_;
  }
  return addRotationPair(q_bk_bk1, Eigen::Quaterniond(R_ck_ck1), R_b_c);
}

bool ExtrinsicRotationCalibrator::addRotationPair(const Eigen::Quaterniond& q_bk_bk1,
                                                  const Eigen::Quaterniond& q_ck_ck1,
                                                  Eigen::Matrix3d* R_b_c) {
  q_b_.push_back(canonical(q_bk_bk1));
  q_c_.push_back(canonical(q_ck_ck1));
  solve();
  if (calibrated_ && R_b_c != nullptr) *R_b_c = R_b_c_;
  return calibrated_;
}

void ExtrinsicRotationCalibrator::solve() {
  const int n = static_cast<int>(q_b_.size());
  const Eigen::Quaterniond q_bc(R_b_c_);
  Eigen::MatrixXd A(4 * n, 4);
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond predicted = q_bc.conjugate() * q_b_[i] * q_bc;
    const double r_deg = predicted.angularDistance(q_c_[i]) * 180.0 / M_PI;
    const double w =
        r_deg > params_.huber_threshold_deg ? params_.huber_threshold_deg / r_deg : 1.0;
    A.block<4, 4>(4 * i, 0) = w * (leftMatrix(q_b_[i]) - rightMatrix(q_c_[i]));
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  R_b_c_ = Eigen::Quaterniond(x(3), x(0), x(1), x(2)).normalized().toRotationMatrix();
  sigma2_ = svd.singularValues()(2);
  sigma1_ = svd.singularValues()(3);
  calibrated_ = n >= params_.window_size && sigma2_ > params_.min_second_singular_value &&
                sigma2_ > params_.min_singular_value_ratio * sigma1_;
}

}  // namespace vins::estimator
