#pragma once
/// @file
/// @brief Two optional faces a factor can show WindowSolver (window_solver.h) besides
/// ceres::CostFunction::Evaluate, so that the solver gets its terms in the form it works in.
#include <Eigen/Core>

namespace vins::estimator {

/// @brief Jacobians with respect to the tangent perturbation of each block, as the factors derive
/// them (VINS' (dp, dtheta) for poses, 6 columns; the block itself otherwise), row-major.
/// Ceres needs ambient Jacobians (J_tangent * MinusJacobian, 7 columns), which it multiplies by
/// PlusJacobian again; this skips the round trip.
class TangentJacobianSource {
 public:
  virtual ~TangentJacobianSource() = default;
  /// @brief Residuals and, unless @p tangent_jacobians (or one of its entries) is null, the
  /// tangent Jacobians. False when the block cannot be evaluated there.
  virtual bool evaluateWithTangentJacobians(double const* const* parameters, double* residuals,
                                            double** tangent_jacobians) const = 0;
};

/// @brief A residual block given by its Gauss-Newton terms over the tangent columns of all its
/// blocks in order (T = the sum of their tangent sizes, constant blocks included): H = J^T J
/// (T x T), g = J^T r (T) and the cost 0.5 |r|^2. For a block with many rows over many blocks
/// (the marginalization prior: some 150 rows over 25 blocks) whose J^T J changes little in form
/// between evaluations.
class NormalEquationSource {
 public:
  virtual ~NormalEquationSource() = default;
  virtual bool normalEquations(double const* const* parameters, Eigen::MatrixXd* H,
                               Eigen::VectorXd* g, double* cost) const = 0;
};

}  // namespace vins::estimator
