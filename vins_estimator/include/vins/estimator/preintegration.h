#pragma once
/// @file
/// @brief IMU preintegration between two frames (Yibin Wu's derivation, section II; paper
/// section IV-B): midpoint integration of alpha (position), beta (velocity) and gamma (rotation)
/// in the frame of the first body pose b_i, their 15x15 Jacobian with respect to the error state
/// at b_i and their 15x15 covariance, first-order bias correction and the 15-dimensional IMU
/// residual (eq. 44).
///
/// Error-state order (as VINS): [dalpha(0:3) dtheta(3:6) dbeta(6:9) dba(9:12) dbg(12:15)], with
/// the rotation error on the right: gamma_true = gamma ⊗ Exp(dtheta).
///
/// Gravity: g_w = [0, 0, -g] acting on bodies (see imu_types.h). Then
///   p_j = p_i + v_i T + 1/2 g_w T^2 + R_i alpha,  v_j = v_i + g_w T + R_i beta,  q_j = q_i ⊗ gamma.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "vins/estimator/imu_types.h"

namespace vins::estimator {

using Vector15d = Eigen::Matrix<double, 15, 1>;
using Matrix15d = Eigen::Matrix<double, 15, 15>;
using Matrix15x18d = Eigen::Matrix<double, 15, 18>;
using Matrix18d = Eigen::Matrix<double, 18, 18>;

/// @brief Offsets of the error-state blocks (and of the IMU residual's blocks).
enum ImuStateIndex : int { kIdxP = 0, kIdxR = 3, kIdxV = 6, kIdxBa = 9, kIdxBg = 12 };

/// @brief The original's bias-drift test for re-propagation (written in its IMUFactor::Evaluate
/// but compiled out there): re-propagate when |ba - ba_lin| exceeds this [m/s^2] ...
constexpr double kRepropagateAccBiasThreshold = 0.10;
/// @brief ... or |bg - bg_lin| exceeds this [rad/s].
constexpr double kRepropagateGyrBiasThreshold = 0.01;

/// @brief [v]x with [v]x w = v x w.
Eigen::Matrix3d skewSymmetric(const Eigen::Vector3d& v);
/// @brief SO(3) exponential as a unit quaternion: [cos(|phi|/2), sin(|phi|/2) phi/|phi|].
Eigen::Quaterniond expQuaternion(const Eigen::Vector3d& phi);
/// @brief Right Jacobian of SO(3): Exp(phi + d) ≈ Exp(phi) Exp(J_r(phi) d).
Eigen::Matrix3d rightJacobianSO3(const Eigen::Vector3d& phi);

/// @brief The preintegrated deltas alpha, beta, gamma (frame b_i).
struct PreintegratedDelta {
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();  ///< position delta [m]
  Eigen::Quaterniond gamma = Eigen::Quaterniond::Identity();  ///< rotation q_bi_bt
  Eigen::Vector3d beta = Eigen::Vector3d::Zero();   ///< velocity delta [m/s]
};

/// @brief One midpoint step (Yibin Wu's derivation, eq. 7) from the samples (acc0, gyr0) at t
/// and (acc1, gyr1) at t + dt, with the biases @p ba, @p bg held constant over the step:
///   w = (gyr0 + gyr1)/2 - bg,  gamma' = gamma ⊗ Exp(w dt),
///   f = (R(gamma)(acc0 - ba) + R(gamma')(acc1 - ba))/2,
///   alpha' = alpha + beta dt + f dt^2/2,  beta' = beta + f dt.
/// The rotation increment is the exact exponential; VINS writes [1, w dt/2] (its first-order
/// form, normalized later), which is off by (w dt)^3/12 rad per step.
///
/// If @p F / @p V are given, they receive the transition of the error state and its 15x18
/// noise input for the noise vector [n_a0 n_g0 n_a1 n_g1 n_ba n_bg] (eqs 22-27), the noises being
/// additive on the measured samples (acc = true + n_a) and the bias increments dt * n_b. With
/// A = Exp(w dt)^T and B = J_r(w dt) dt:
///   dtheta' = A dtheta - B dbg + B (n_g0 + n_g1)/2
///   dbeta'  = dbeta - dt/2 (R0 [a0]x + R1 [a1]x A) dtheta - dt/2 (R0 + R1) dba
///             + dt/2 R1 [a1]x B dbg + dt/2 (R0 n_a0 + R1 n_a1) - dt/4 R1 [a1]x B (n_g0 + n_g1)
///   dalpha' = dalpha + dt dbeta + dt/2 (the dbeta' increment)
/// with R0 = R(gamma), R1 = R(gamma'), a0 = acc0 - ba, a1 = acc1 - ba. This is the exact
/// linearization of the step above; eqs 23-27 are the same with A ≈ I - [w]x dt and B ≈ I dt
/// (they agree to first order in dt; the exact form makes the bias Jacobian the true derivative
/// of the discrete integration, so bias correction converges quadratically). Measured on the
/// `fast` preset at 200 Hz: with the seed's A and B the bias Jacobian is off by 0.24 % after
/// 0.15 s (I - [w]x dt is not a rotation, and the error compounds step after step) and the
/// correction error only falls linearly (1.3e-5 rad for a 0.06 rad/s gyro bias step over 0.1 s,
/// 2.8e-7 rad with the exact form); the covariance is the same to the Monte Carlo's resolution.
void midpointStep(const PreintegratedDelta& in, double dt, const Eigen::Vector3d& acc0,
                  const Eigen::Vector3d& gyr0, const Eigen::Vector3d& acc1,
                  const Eigen::Vector3d& gyr1, const Eigen::Vector3d& ba,
                  const Eigen::Vector3d& bg, PreintegratedDelta* out, Matrix15d* F = nullptr,
                  Matrix15x18d* V = nullptr);

/// @brief The 18x18 diagonal noise covariance Q of midpointStep's noise vector:
/// diag(acc_n^2 I, gyr_n^2 I, acc_n^2 I, gyr_n^2 I, acc_w^2 I, gyr_w^2 I) (Cui Huakun's notes,
/// eq. 18).
Matrix18d noiseCovariance(const ImuNoise& noise);

/// @brief Preintegrated IMU measurements between two frames, with their samples kept for
/// re-propagation and merging.
///
/// Covariance: P' = F P F^T + V Q V^T, P(0) = 0, Jacobian J' = F J, J(0) = I (Cui Huakun's
/// notes, eqs 16-17).
/// Discretization (as the original): the noise values are per-sample standard deviations, each
/// step's two samples drawing independent noise and each step's bias increment being dt * n_b.
/// Two consequences, measured by test_preintegration: (1) a real sample is shared by two
/// consecutive steps, so true per-sample noise of std s gives about twice the white-noise
/// variance this covariance predicts with acc_n = s (equivalently acc_n = sqrt(2) s is the
/// consistent choice); (2) the white-noise part of the covariance scales with dt (a continuous
/// density sigma_c corresponds to acc_n = sigma_c sqrt(2 / dt)), the bias-walk part with dt too
/// (acc_w = sigma_w,c / sqrt(dt)): the same config values mean different noise at another rate.
class Preintegration {
 public:
  /// @brief Starts at the sample (acc0, gyr0) with the linearization biases @p ba, @p bg.
  Preintegration(const Eigen::Vector3d& acc0, const Eigen::Vector3d& gyr0,
                 const Eigen::Vector3d& ba, const Eigen::Vector3d& bg, const ImuNoise& noise);

  /// @brief Integrates one more sample, @p dt_s after the previous one (dt_s > 0 expected; a
  /// non-positive dt only records the sample).
  void push(double dt_s, const Eigen::Vector3d& acc, const Eigen::Vector3d& gyr);
  /// @brief Re-integrates every stored sample with new linearization biases.
  void repropagate(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);
  /// @brief Extends this preintegration with the samples of @p next, which must start where this
  /// one ends (next's first sample is this one's last): used when the second newest frame is
  /// dropped (MARGIN_SECOND_NEW). Integrated with this preintegration's biases.
  void append(const Preintegration& next);

  /// @brief True if the biases moved farther than the thresholds from the linearization point,
  /// where first-order bias correction is no longer trusted.
  bool needsRepropagation(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                          double ba_threshold = kRepropagateAccBiasThreshold,
                          double bg_threshold = kRepropagateGyrBiasThreshold) const;

  /// @brief The deltas corrected to first order for the biases @p ba, @p bg (Yibin Wu's
  /// derivation, eq. 20): alpha + J_ba dba + J_bg dbg, beta likewise, gamma ⊗ Exp(J^gamma_bg dbg).
  PreintegratedDelta corrected(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const;

  /// @brief The IMU residual (eq. 44), unwhitened, for body states i and j:
  ///   r_p  = R_i^T (p_j - p_i - v_i T - 1/2 g_w T^2) - alpha_c
  ///   r_th = 2 vec(gamma_c^-1 ⊗ q_i^-1 ⊗ q_j)
  ///   r_v  = R_i^T (v_j - v_i - g_w T) - beta_c
  ///   r_ba = ba_j - ba_i,   r_bg = bg_j - bg_i
  /// with the deltas corrected for (ba_i, bg_i) and @p g_w = [0, 0, -g] (imu_types.h).
  Vector15d evaluate(const Eigen::Vector3d& p_i, const Eigen::Quaterniond& q_i,
                     const Eigen::Vector3d& v_i, const Eigen::Vector3d& ba_i,
                     const Eigen::Vector3d& bg_i, const Eigen::Vector3d& p_j,
                     const Eigen::Quaterniond& q_j, const Eigen::Vector3d& v_j,
                     const Eigen::Vector3d& ba_j, const Eigen::Vector3d& bg_j,
                     const Eigen::Vector3d& g_w) const;

  double sumDt() const { return sum_dt_; }
  const PreintegratedDelta& delta() const { return delta_; }
  const Eigen::Vector3d& alpha() const { return delta_.alpha; }
  const Eigen::Vector3d& beta() const { return delta_.beta; }
  const Eigen::Quaterniond& gamma() const { return delta_.gamma; }
  /// @brief d(alpha, theta, beta, ba, bg)_j / d(error state at i); its bias columns are J_ba, J_bg.
  const Matrix15d& jacobian() const { return jacobian_; }
  const Matrix15d& covariance() const { return covariance_; }
  const Eigen::Vector3d& linearizedBa() const { return linearized_ba_; }
  const Eigen::Vector3d& linearizedBg() const { return linearized_bg_; }
  const ImuNoise& noise() const { return noise_; }

  /// @brief Stored samples: the first one (dt 0) and every pushed one with its dt.
  size_t numSamples() const { return acc_buf_.size(); }
  const std::vector<double>& dtBuffer() const { return dt_buf_; }
  const std::vector<Eigen::Vector3d>& accBuffer() const { return acc_buf_; }
  const std::vector<Eigen::Vector3d>& gyrBuffer() const { return gyr_buf_; }

 private:
  void reset();
  void integrate(double dt, const Eigen::Vector3d& acc1, const Eigen::Vector3d& gyr1);

  ImuNoise noise_;
  Matrix18d noise_cov_;
  Eigen::Vector3d linearized_ba_;
  Eigen::Vector3d linearized_bg_;
  Eigen::Vector3d acc0_;  ///< the latest sample (start of the next step)
  Eigen::Vector3d gyr0_;

  double sum_dt_ = 0.0;
  PreintegratedDelta delta_;
  Matrix15d jacobian_;
  Matrix15d covariance_;

  std::vector<double> dt_buf_;  ///< dt_buf_[0] = 0 for the first sample
  std::vector<Eigen::Vector3d> acc_buf_;
  std::vector<Eigen::Vector3d> gyr_buf_;
};

}  // namespace vins::estimator
