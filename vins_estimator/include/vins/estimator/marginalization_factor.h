#pragma once
/// @file
/// @brief The prior left by marginalization as a Ceres cost function (Yibin Wu's
/// derivation, eq. 64).

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>

#include "vins/estimator/marginalization.h"
#include "vins/estimator/solver_terms.h"

namespace vins::estimator {

/// @brief d Minus(x, x0) / dx for a pose block at any x (6x7, columns p_x..p_z, q_x..q_w): the
/// exact derivative, not the one at x = x0. With r = q0^-1 ⊗ q (not sign-normalized: dtheta =
/// 2 r_vec / r_w is invariant to the sign of r, and so is this derivative),
///
///     d dtheta / d r = 2 [I / r_w,  -r_vec / r_w^2],   d r / d q = L(q0^-1) (left product),
///
/// and d dp / dp = I. At x = x0 it equals PoseManifold::MinusJacobian(x0).
Eigen::Matrix<double, 6, 7> poseMinusJacobianAt(const double* x, const double* x0);

/// @brief Linear prior r(x) = r* + J* dx, dx = [Minus(x_k, x0_k)]_k, over the kept blocks of a
/// marginalization (in the order of MarginalizationPrior::parameter_blocks, which are the blocks to
/// pass to ceres::Problem::AddResidualBlock). Ambient Jacobian of block k: J*_k d Minus(x_k,
/// x0_k)/dx_k, exact at every x (the original used J*_k padded with a zero column, correct only
/// together with its identity "local parameterization" and only at x = x0).
///
/// Residual count: rank of the marginal Hessian (prior.r.size()); do not add a prior of rank 0.
class MarginalizationFactor final : public ceres::CostFunction, public NormalEquationSource {
 public:
  explicit MarginalizationFactor(std::shared_ptr<const MarginalizationPrior> prior);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// @brief H = M^T (J*^T J*) M and g = M^T J*^T r over the tangent columns, M the block
  /// diagonal of d Minus(x_k, x0_k) / d delta_k (6x6 for poses, identity otherwise): the same
  /// terms as the rows of Evaluate, with J*^T J* formed once per prior instead of per evaluation.
  bool normalEquations(double const* const* parameters, Eigen::MatrixXd* H, Eigen::VectorXd* g,
                       double* cost) const override;

  const MarginalizationPrior& prior() const { return *prior_; }
  const std::shared_ptr<const MarginalizationPrior>& sharedPrior() const { return prior_; }

 private:
  std::shared_ptr<const MarginalizationPrior> prior_;
};

}  // namespace vins::estimator
