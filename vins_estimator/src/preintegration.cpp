#include "vins/estimator/preintegration.h"

#include <cmath>

#include "vins/estimator/estimator_params.h"

namespace vins::estimator {

ImuNoise ImuNoise::fromParams(const EstimatorParams& params) {
  ImuNoise n;
  n.acc_n = params.acc_n;
  n.gyr_n = params.gyr_n;
  n.acc_w = params.acc_w;
  n.gyr_w = params.gyr_w;
  return n;
}

Eigen::Matrix3d skewSymmetric(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Eigen::Quaterniond expQuaternion(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const double half = 0.5 * theta;
  // sin(theta/2)/theta, by its series below 1e-4 rad (error < 1e-18).
  const double k = theta < 1e-4 ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  return Eigen::Quaterniond(std::cos(half), k * phi.x(), k * phi.y(), k * phi.z());
}

Eigen::Matrix3d rightJacobianSO3(const Eigen::Vector3d& phi) {
  // J_r = I - (1 - cos t)/t^2 [phi]x + (t - sin t)/t^3 [phi]x^2, by series for small t.
  const double t2 = phi.squaredNorm();
  const double t = std::sqrt(t2);
  double c1, c2;
  if (t < 1e-4) {
    c1 = 0.5 - t2 / 24.0;
    c2 = 1.0 / 6.0 - t2 / 120.0;
  } else {
    c1 = (1.0 - std::cos(t)) / t2;
    c2 = (t - std::sin(t)) / (t2 * t);
  }
  const Eigen::Matrix3d S = skewSymmetric(phi);
  return Eigen::Matrix3d::Identity() - c1 * S + c2 * S * S;
}

void midpointStep(const PreintegratedDelta& in, double dt, const Eigen::Vector3d& acc0,
                  const Eigen::Vector3d& gyr0, const Eigen::Vector3d& acc1,
                  const Eigen::Vector3d& gyr1, const Eigen::Vector3d& ba,
                  const Eigen::Vector3d& bg, PreintegratedDelta* out, Matrix15d* F,
                  Matrix15x18d* V) {
  // Yibin Wu's derivation, eq. 7 (midpoint): rotation with the mean rate, then the mean of the two
  // rotated specific forces.
  const Eigen::Vector3d w = 0.5 * (gyr0 + gyr1) - bg;
  const Eigen::Vector3d phi = w * dt;
  const Eigen::Quaterniond dq = expQuaternion(phi);
  const Eigen::Matrix3d R0 = in.gamma.toRotationMatrix();
  Eigen::Quaterniond gamma1 = (in.gamma * dq).normalized();
  const Eigen::Matrix3d R1 = gamma1.toRotationMatrix();
  const Eigen::Vector3d a0 = acc0 - ba;
  const Eigen::Vector3d a1 = acc1 - ba;
  const Eigen::Vector3d f = 0.5 * (R0 * a0 + R1 * a1);

  PreintegratedDelta result;
  result.alpha = in.alpha + in.beta * dt + 0.5 * f * dt * dt;
  result.beta = in.beta + f * dt;
  result.gamma = gamma1;

  if (F != nullptr || V != nullptr) {
    // Eqs 22-27 with the exact A = Exp(phi)^T and B = J_r(phi) dt (see the header).
    const Eigen::Matrix3d A = dq.toRotationMatrix().transpose();
    const Eigen::Matrix3d B = rightJacobianSO3(phi) * dt;
    const Eigen::Matrix3d R0a0x = R0 * skewSymmetric(a0);
    const Eigen::Matrix3d R1a1x = R1 * skewSymmetric(a1);
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    if (F != nullptr) {
      // d(beta increment) / d(error state): beta' = beta + dt * f.
      const Eigen::Matrix3d df_dtheta = -0.5 * (R0a0x + R1a1x * A);
      const Eigen::Matrix3d df_dba = -0.5 * (R0 + R1);
      const Eigen::Matrix3d df_dbg = 0.5 * R1a1x * B;
      F->setIdentity();
      F->block<3, 3>(kIdxP, kIdxR) = 0.5 * dt * dt * df_dtheta;
      F->block<3, 3>(kIdxP, kIdxV) = I * dt;
      F->block<3, 3>(kIdxP, kIdxBa) = 0.5 * dt * dt * df_dba;
      F->block<3, 3>(kIdxP, kIdxBg) = 0.5 * dt * dt * df_dbg;
      F->block<3, 3>(kIdxR, kIdxR) = A;
      F->block<3, 3>(kIdxR, kIdxBg) = -B;
      F->block<3, 3>(kIdxV, kIdxR) = dt * df_dtheta;
      F->block<3, 3>(kIdxV, kIdxBa) = dt * df_dba;
      F->block<3, 3>(kIdxV, kIdxBg) = dt * df_dbg;
    }
    if (V != nullptr) {
      // Noise columns: n_a0 (0), n_g0 (3), n_a1 (6), n_g1 (9), n_ba (12), n_bg (15).
      const Eigen::Matrix3d df_dna0 = 0.5 * R0;
      const Eigen::Matrix3d df_dna1 = 0.5 * R1;
      const Eigen::Matrix3d df_dng = -0.25 * R1a1x * B;  // each of n_g0, n_g1
      V->setZero();
      V->block<3, 3>(kIdxP, 0) = 0.5 * dt * dt * df_dna0;
      V->block<3, 3>(kIdxP, 3) = 0.5 * dt * dt * df_dng;
      V->block<3, 3>(kIdxP, 6) = 0.5 * dt * dt * df_dna1;
      V->block<3, 3>(kIdxP, 9) = 0.5 * dt * dt * df_dng;
      V->block<3, 3>(kIdxR, 3) = 0.5 * B;
      V->block<3, 3>(kIdxR, 9) = 0.5 * B;
      V->block<3, 3>(kIdxV, 0) = dt * df_dna0;
      V->block<3, 3>(kIdxV, 3) = dt * df_dng;
      V->block<3, 3>(kIdxV, 6) = dt * df_dna1;
      V->block<3, 3>(kIdxV, 9) = dt * df_dng;
      V->block<3, 3>(kIdxBa, 12) = I * dt;
      V->block<3, 3>(kIdxBg, 15) = I * dt;
    }
  }
  *out = result;
}

Matrix18d noiseCovariance(const ImuNoise& noise) {
  Matrix18d Q = Matrix18d::Zero();
  const double var[6] = {noise.acc_n * noise.acc_n, noise.gyr_n * noise.gyr_n,
                         noise.acc_n * noise.acc_n, noise.gyr_n * noise.gyr_n,
                         noise.acc_w * noise.acc_w, noise.gyr_w * noise.gyr_w};
  for (int b = 0; b < 6; ++b) Q.block<3, 3>(3 * b, 3 * b) = var[b] * Eigen::Matrix3d::Identity();
  return Q;
}

Preintegration::Preintegration(const Eigen::Vector3d& acc0, const Eigen::Vector3d& gyr0,
                               const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                               const ImuNoise& noise)
    : noise_(noise),
      noise_cov_(noiseCovariance(noise)),
      linearized_ba_(ba),
      linearized_bg_(bg),
      acc0_(acc0),
      gyr0_(gyr0) {
  reset();
  dt_buf_.push_back(0.0);
  acc_buf_.push_back(acc0);
  gyr_buf_.push_back(gyr0);
}

void Preintegration::reset() {
  sum_dt_ = 0.0;
  delta_ = PreintegratedDelta();
  jacobian_.setIdentity();
  covariance_.setZero();
}

void Preintegration::integrate(double dt, const Eigen::Vector3d& acc1,
                               const Eigen::Vector3d& gyr1) {
  if (dt > 0.0) {
    Matrix15d F;
    Matrix15x18d V;
    midpointStep(delta_, dt, acc0_, gyr0_, acc1, gyr1, linearized_ba_, linearized_bg_, &delta_,
                 &F, &V);
    jacobian_ = F * jacobian_;
    covariance_ = F * covariance_ * F.transpose() + V * noise_cov_ * V.transpose();
    covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
    sum_dt_ += dt;
  }
  acc0_ = acc1;
  gyr0_ = gyr1;
}

void Preintegration::push(double dt_s, const Eigen::Vector3d& acc, const Eigen::Vector3d& gyr) {
  dt_buf_.push_back(dt_s);
  acc_buf_.push_back(acc);
  gyr_buf_.push_back(gyr);
  integrate(dt_s, acc, gyr);
}

void Preintegration::repropagate(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) {
  linearized_ba_ = ba;
  linearized_bg_ = bg;
  reset();
  acc0_ = acc_buf_.front();
  gyr0_ = gyr_buf_.front();
  for (size_t k = 1; k < acc_buf_.size(); ++k) integrate(dt_buf_[k], acc_buf_[k], gyr_buf_[k]);
}

void Preintegration::append(const Preintegration& next) {
  // next's first sample is the boundary sample this one already ends with.
  for (size_t k = 1; k < next.acc_buf_.size(); ++k) {
    push(next.dt_buf_[k], next.acc_buf_[k], next.gyr_buf_[k]);
  }
}

bool Preintegration::needsRepropagation(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                                        double ba_threshold, double bg_threshold) const {
  return (ba - linearized_ba_).norm() > ba_threshold || (bg - linearized_bg_).norm() > bg_threshold;
}

PreintegratedDelta Preintegration::corrected(const Eigen::Vector3d& ba,
                                             const Eigen::Vector3d& bg) const {
  const Eigen::Vector3d dba = ba - linearized_ba_;
  const Eigen::Vector3d dbg = bg - linearized_bg_;
  PreintegratedDelta c;
  c.alpha = delta_.alpha + jacobian_.block<3, 3>(kIdxP, kIdxBa) * dba +
            jacobian_.block<3, 3>(kIdxP, kIdxBg) * dbg;
  c.beta = delta_.beta + jacobian_.block<3, 3>(kIdxV, kIdxBa) * dba +
           jacobian_.block<3, 3>(kIdxV, kIdxBg) * dbg;
  c.gamma = (delta_.gamma * expQuaternion(jacobian_.block<3, 3>(kIdxR, kIdxBg) * dbg)).normalized();
  return c;
}

Vector15d Preintegration::evaluate(const Eigen::Vector3d& p_i, const Eigen::Quaterniond& q_i,
                                   const Eigen::Vector3d& v_i, const Eigen::Vector3d& ba_i,
                                   const Eigen::Vector3d& bg_i, const Eigen::Vector3d& p_j,
                                   const Eigen::Quaterniond& q_j, const Eigen::Vector3d& v_j,
                                   const Eigen::Vector3d& ba_j, const Eigen::Vector3d& bg_j,
                                   const Eigen::Vector3d& g_w) const {
  const PreintegratedDelta c = corrected(ba_i, bg_i);
  const double T = sum_dt_;
  const Eigen::Quaterniond q_i_inv = q_i.conjugate();
  Vector15d r;
  r.segment<3>(kIdxP) = q_i_inv * (p_j - p_i - v_i * T - 0.5 * g_w * T * T) - c.alpha;
  r.segment<3>(kIdxR) = 2.0 * (c.gamma.conjugate() * (q_i_inv * q_j)).vec();
  r.segment<3>(kIdxV) = q_i_inv * (v_j - v_i - g_w * T) - c.beta;
  r.segment<3>(kIdxBa) = ba_j - ba_i;
  r.segment<3>(kIdxBg) = bg_j - bg_i;
  return r;
}

}  // namespace vins::estimator
