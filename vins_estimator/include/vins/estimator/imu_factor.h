#pragma once
/// @file
/// @brief The IMU factor of the sliding window (paper eq. 16, Yibin Wu's derivation, eqs 44-49).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <memory>

#include "vins/estimator/preintegration.h"
#include "vins/estimator/solver_terms.h"

namespace vins::estimator {

/// @brief The original adds no IMU factor over a preintegration longer than this [s]: the
/// first-order model is not trusted any more (the frames stay linked by the visual factors).
constexpr double kMaxImuFactorSpanS = 10.0;

/// @brief IMU residual between frames i and j, whitened: e = W r, W^T W = P^-1.
///
/// Parameter blocks: [p_i q_i] (7, PoseManifold), [v_i ba_i bg_i] (9), [p_j q_j] (7),
/// [v_j ba_j bg_j] (9). r is Preintegration::evaluate (eq. 44, g_w = [0, 0, -g]):
///   r_p  = R_i^T (p_j - p_i - v_i T - 1/2 g_w T^2) - alpha_c
///   r_th = 2 vec(e),  e = gamma_c^-1 ⊗ q_i^-1 ⊗ q_j
///   r_v  = R_i^T (v_j - v_i - g_w T) - beta_c
///   r_ba = ba_j - ba_i,  r_bg = bg_j - bg_i
/// with dba = ba_i - ba_lin, dbg = bg_i - bg_lin and the corrected deltas
///   alpha_c = alpha + J^a_ba dba + J^a_bg dbg,  beta_c = beta + J^b_ba dba + J^b_bg dbg,
///   gamma_c = gamma ⊗ Exp(J^g_bg dbg).
///
/// Jacobians with respect to the tangent perturbations p + dp, q ⊗ [1, dth/2] (eqs 46-49, derived
/// again; L(q), R(q) are the 4x4 left/right product matrices, p ⊗ q = L(p) q = R(q) p, and
/// [M]_3 the block of M acting on and producing vector parts):
///   R_i^T x depends on th_i as Exp(-dth) R_i^T x, so d(R_i^T x)/d th_i = [R_i^T x]x:
///     dr_p/dp_i = -R_i^T,  dr_p/dp_j = R_i^T,
///     dr_p/dth_i = [R_i^T (p_j - p_i - v_i T - 1/2 g_w T^2)]x
///     dr_v/dth_i = [R_i^T (v_j - v_i - g_w T)]x,  dr_v/dv_i = -R_i^T,  dr_v/dv_j = R_i^T
///     dr_p/dv_i = -R_i^T T,  dr_p/dba_i = -J^a_ba,  dr_p/dbg_i = -J^a_bg  (r_v alike with J^b)
///   q_i^-1 becomes [1, -dth/2] ⊗ q_i^-1, so e = L(gamma_c^-1) R(q_i^-1 q_j) [1, -dth/2]:
///     dr_th/dth_i = -[L(gamma_c^-1) R(q_i^-1 q_j)]_3
///   q_j ⊗ [1, dth/2] gives e ⊗ [1, dth/2] = L(e) [1, dth/2]:      dr_th/dth_j = [L(e)]_3
///   gamma_c(bg + d) = gamma_c ⊗ Exp(J_r(J^g_bg dbg) J^g_bg d), so e = R(e) [1, -u/2]:
///     dr_th/dbg_i = -[R(e)]_3 J_r(J^g_bg dbg) J^g_bg
///   dr_ba/dba_i = -I, dr_ba/dba_j = I, dr_bg likewise.
/// The original uses [L(q_j^-1 q_i gamma)]_3 J^g_bg for the last one (gamma uncorrected, no J_r):
/// the same at the linearization point, approximate away from it. The pose Jacobians are
/// converted to Ceres' 7 ambient columns with ambientJacobian() (J_tangent * MinusJacobian).
///
/// Whitening: P = L L^T (Cholesky of the symmetrized covariance, not of its inverse) and W = L^-1,
/// so W^T W = P^-1 without forming the inverse; if P is not numerically positive definite, W is
/// built from its eigen-decomposition with eigenvalues floored at 1e-12 of the largest one.
class ImuFactor final : public ceres::SizedCostFunction<15, 7, 9, 7, 9>,
                        public TangentJacobianSource {
 public:
  /// @brief @p preintegration is shared, not copied: re-propagating it changes the factor's
  /// deltas, but the whitening is computed here, from the covariance at construction.
  ImuFactor(std::shared_ptr<const Preintegration> preintegration, const Eigen::Vector3d& g_w);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// @brief The same with the pose Jacobians 15x6 in the tangent (dp, dtheta).
  bool evaluateWithTangentJacobians(double const* const* parameters, double* residuals,
                                    double** tangent_jacobians) const override;

  /// @brief The unwhitened residual and, if @p J is non-null, its Jacobians with respect to the
  /// tangent perturbations of the four blocks (15x6, 15x9, 15x6, 15x9 in J[0..3]; any may be
  /// null).
  void evaluateTangent(double const* const* parameters, Vector15d* residual,
                       Eigen::Matrix<double, 15, 6>* J_pose_i,
                       Eigen::Matrix<double, 15, 9>* J_speed_bias_i,
                       Eigen::Matrix<double, 15, 6>* J_pose_j,
                       Eigen::Matrix<double, 15, 9>* J_speed_bias_j) const;

  /// @brief W with W^T W = P^-1.
  const Matrix15d& sqrtInformation() const { return sqrt_info_; }
  const Preintegration& preintegration() const { return *preintegration_; }

  /// @brief W with W^T W = P^-1 for a symmetric positive (semi-)definite @p covariance.
  static Matrix15d sqrtInformationOf(const Matrix15d& covariance);

 private:
  /// Evaluate (ambient pose Jacobians) and evaluateWithTangentJacobians (kTangent) in one.
  template <bool kTangent>
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const;

  std::shared_ptr<const Preintegration> preintegration_;
  Eigen::Vector3d g_w_;
  Matrix15d sqrt_info_;
};

}  // namespace vins::estimator
