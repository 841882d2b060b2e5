#pragma once
/// @file
/// @brief The pose manifold of VINS: parameter block [p_x p_y p_z q_x q_y q_z q_w] (Eigen storage
/// order), perturbed as p + dp and q ⊗ [1, dtheta/2] (right multiplication, half angle).
///
/// Factors in this project derive their Jacobians with respect to that tangent perturbation
/// (dp, dtheta), as the derivations do (Yibin Wu's derivation, appendix; Cui Huakun's notes,
/// section 3). Ceres wants Jacobians with respect to the 7 ambient coordinates; ambientJacobian()
/// converts with the Minus Jacobian, so that J_ambient * PlusJacobian = J_tangent exactly. Unlike
/// the original's LocalParameterization (whose ComputeJacobian is a fake identity), PlusJacobian
/// and MinusJacobian here are the true derivatives, so Ceres' manifold invariants hold and
/// GradientChecker works on every factor.

#include <ceres/manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vins::estimator {

/// @brief dq = normalize([1, dtheta/2]): the rotation increment of the VINS perturbation.
Eigen::Quaterniond deltaQ(const Eigen::Vector3d& dtheta);

/// @brief The 7-dimensional pose manifold (3 position + unit quaternion), tangent size 6.
class PoseManifold final : public ceres::Manifold {
 public:
  static constexpr int kAmbientSize = 7;
  static constexpr int kTangentSize = 6;

  int AmbientSize() const override { return kAmbientSize; }
  int TangentSize() const override { return kTangentSize; }
  /// @brief p' = p + dp, q' = q ⊗ normalize([1, dtheta/2]).
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  /// @brief 7x6 row-major d Plus(x, delta) / d delta at delta = 0.
  bool PlusJacobian(const double* x, double* jacobian) const override;
  /// @brief dp = p_y - p_x, dtheta = 2 r_vec / r_w with r = q_x^-1 ⊗ q_y (r_w >= 0): the exact
  /// inverse of Plus.
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  /// @brief 6x7 row-major d Minus(y, x) / d y at y = x.
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

/// @brief The 6x7 Minus Jacobian of PoseManifold at @p x, as an Eigen matrix.
Eigen::Matrix<double, 6, 7> poseMinusJacobian(const double* x);

/// @brief Converts a Jacobian with respect to the tangent perturbation (dp, dtheta) of the pose
/// block @p x into the ambient 7-column Jacobian that Ceres expects: J_tangent * MinusJacobian(x).
/// @p J_ambient is row-major with 7 columns, as Ceres passes it.
template <int Rows>
void ambientJacobian(const Eigen::Matrix<double, Rows, 6>& J_tangent, const double* x,
                     double* J_ambient) {
  Eigen::Map<Eigen::Matrix<double, Rows, 7, Eigen::RowMajor>> out(J_ambient);
  out = J_tangent * poseMinusJacobian(x);
}

/// @brief Writes a pose Jacobian given with respect to the tangent: as it is (kTangent, 6
/// columns, for TangentJacobianSource) or as Ceres' 7 ambient columns (ambientJacobian()); both
/// row-major.
template <bool kTangent, int Rows>
void writePoseJacobian(const Eigen::Matrix<double, Rows, 6>& J_tangent, const double* x,
                       double* out) {
  if constexpr (kTangent) {
    Eigen::Map<Eigen::Matrix<double, Rows, 6, Eigen::RowMajor>>{out} = J_tangent;
  } else {
    ambientJacobian<Rows>(J_tangent, x, out);
  }
}

}  // namespace vins::estimator
