#include "vins/estimator/imu_factor.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <utility>

#include "vins/estimator/pose_manifold.h"

namespace vins::estimator {

namespace {

/// L(p) with p ⊗ q = L(p) q, coefficients ordered (w, x, y, z).
Eigen::Matrix4d quatLeft(const Eigen::Quaterniond& p) {
  Eigen::Matrix4d m;
  m(0, 0) = p.w();
  m.block<1, 3>(0, 1) = -p.vec().transpose();
  m.block<3, 1>(1, 0) = p.vec();
  m.block<3, 3>(1, 1) = p.w() * Eigen::Matrix3d::Identity() + skewSymmetric(p.vec());
  return m;
}

/// R(q) with p ⊗ q = R(q) p, coefficients ordered (w, x, y, z).
Eigen::Matrix4d quatRight(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d m;
  m(0, 0) = q.w();
  m.block<1, 3>(0, 1) = -q.vec().transpose();
  m.block<3, 1>(1, 0) = q.vec();
  m.block<3, 3>(1, 1) = q.w() * Eigen::Matrix3d::Identity() - skewSymmetric(q.vec());
  return m;
}

}  // namespace

ImuFactor::ImuFactor(std::shared_ptr<const Preintegration> preintegration,
                     const Eigen::Vector3d& g_w)
    : preintegration_(std::move(preintegration)),
      g_w_(g_w),
      sqrt_info_(sqrtInformationOf(preintegration_->covariance())) {}

Matrix15d ImuFactor::sqrtInformationOf(const Matrix15d& covariance) {
  const Matrix15d P = 0.5 * (covariance + covariance.transpose());
  const Eigen::LLT<Matrix15d> llt(P);
  if (llt.info() == Eigen::Success) {
    const Eigen::Matrix<double, 15, 1> d = llt.matrixL().toDenseMatrix().diagonal();
    // Reject a factorization whose pivots span more than 1e6 (a condition number above 1e12).
    if (d.minCoeff() > 1e-6 * d.maxCoeff()) {
      return llt.matrixL().solve(Matrix15d::Identity());
    }
  }
  const Eigen::SelfAdjointEigenSolver<Matrix15d> eig(P);
  const double floor = std::max(1e-12 * eig.eigenvalues().maxCoeff(), 1e-300);
  const Eigen::Matrix<double, 15, 1> inv_sqrt =
      eig.eigenvalues().cwiseMax(floor).cwiseSqrt().cwiseInverse();
  return inv_sqrt.asDiagonal() * eig.eigenvectors().transpose();
}

void ImuFactor::evaluateTangent(double const* const* parameters, Vector15d* residual,
                                Eigen::Matrix<double, 15, 6>* J_pose_i,
                                Eigen::Matrix<double, 15, 9>* J_speed_bias_i,
                                Eigen::Matrix<double, 15, 6>* J_pose_j,
                                Eigen::Matrix<double, 15, 9>* J_speed_bias_j) const {
  const Eigen::Map<const Eigen::Vector3d> p_i(parameters[0]);
  const Eigen::Quaterniond q_i =
      Eigen::Map<const Eigen::Quaterniond>(parameters[0] + 3).normalized();
  const Eigen::Map<const Eigen::Vector3d> v_i(parameters[1]);
  const Eigen::Map<const Eigen::Vector3d> ba_i(parameters[1] + 3);
  const Eigen::Map<const Eigen::Vector3d> bg_i(parameters[1] + 6);
  const Eigen::Map<const Eigen::Vector3d> p_j(parameters[2]);
  const Eigen::Quaterniond q_j =
      Eigen::Map<const Eigen::Quaterniond>(parameters[2] + 3).normalized();
  const Eigen::Map<const Eigen::Vector3d> v_j(parameters[3]);
  const Eigen::Map<const Eigen::Vector3d> ba_j(parameters[3] + 3);
  const Eigen::Map<const Eigen::Vector3d> bg_j(parameters[3] + 6);

  const Preintegration& pre = *preintegration_;
  if (residual != nullptr) {
    *residual = pre.evaluate(p_i, q_i, v_i, ba_i, bg_i, p_j, q_j, v_j, ba_j, bg_j, g_w_);
  }
  if (J_pose_i == nullptr && J_speed_bias_i == nullptr && J_pose_j == nullptr &&
      J_speed_bias_j == nullptr) {
    return;
  }

  const Matrix15d& J = pre.jacobian();
  const Eigen::Matrix3d dp_dba = J.block<3, 3>(kIdxP, kIdxBa);
  const Eigen::Matrix3d dp_dbg = J.block<3, 3>(kIdxP, kIdxBg);
  const Eigen::Matrix3d dq_dbg = J.block<3, 3>(kIdxR, kIdxBg);
  const Eigen::Matrix3d dv_dba = J.block<3, 3>(kIdxV, kIdxBa);
  const Eigen::Matrix3d dv_dbg = J.block<3, 3>(kIdxV, kIdxBg);
  const Eigen::Vector3d dbg = bg_i - pre.linearizedBg();
  const Eigen::Vector3d phi = dq_dbg * dbg;
  const Eigen::Quaterniond gamma_c = (pre.gamma() * expQuaternion(phi)).normalized();
  const Eigen::Quaterniond q_ij = q_i.conjugate() * q_j;
  const Eigen::Quaterniond e = gamma_c.conjugate() * q_ij;
  const Eigen::Matrix3d Ri_T = q_i.conjugate().toRotationMatrix();
  const double T = pre.sumDt();

  if (J_pose_i != nullptr) {
    J_pose_i->setZero();
    J_pose_i->block<3, 3>(kIdxP, 0) = -Ri_T;
    J_pose_i->block<3, 3>(kIdxP, 3) =
        skewSymmetric(Ri_T * (p_j - p_i - v_i * T - 0.5 * g_w_ * T * T));
    J_pose_i->block<3, 3>(kIdxR, 3) =
        -(quatLeft(gamma_c.conjugate()) * quatRight(q_ij)).block<3, 3>(1, 1);
    J_pose_i->block<3, 3>(kIdxV, 3) = skewSymmetric(Ri_T * (v_j - v_i - g_w_ * T));
  }
  if (J_speed_bias_i != nullptr) {
    J_speed_bias_i->setZero();
    J_speed_bias_i->block<3, 3>(kIdxP, 0) = -Ri_T * T;
    J_speed_bias_i->block<3, 3>(kIdxP, 3) = -dp_dba;
    J_speed_bias_i->block<3, 3>(kIdxP, 6) = -dp_dbg;
    J_speed_bias_i->block<3, 3>(kIdxR, 6) =
        -quatRight(e).block<3, 3>(1, 1) * rightJacobianSO3(phi) * dq_dbg;
    J_speed_bias_i->block<3, 3>(kIdxV, 0) = -Ri_T;
    J_speed_bias_i->block<3, 3>(kIdxV, 3) = -dv_dba;
    J_speed_bias_i->block<3, 3>(kIdxV, 6) = -dv_dbg;
    J_speed_bias_i->block<3, 3>(kIdxBa, 3) = -Eigen::Matrix3d::Identity();
    J_speed_bias_i->block<3, 3>(kIdxBg, 6) = -Eigen::Matrix3d::Identity();
  }
  if (J_pose_j != nullptr) {
    J_pose_j->setZero();
    J_pose_j->block<3, 3>(kIdxP, 0) = Ri_T;
    J_pose_j->block<3, 3>(kIdxR, 3) = quatLeft(e).block<3, 3>(1, 1);
  }
  if (J_speed_bias_j != nullptr) {
    J_speed_bias_j->setZero();
    J_speed_bias_j->block<3, 3>(kIdxV, 0) = Ri_T;
    J_speed_bias_j->block<3, 3>(kIdxBa, 3) = Eigen::Matrix3d::Identity();
    J_speed_bias_j->block<3, 3>(kIdxBg, 6) = Eigen::Matrix3d::Identity();
  }
}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  return evaluate<false>(parameters, residuals, jacobians);
}

bool ImuFactor::evaluateWithTangentJacobians(double const* const* parameters, double* residuals,
                                             double** tangent_jacobians) const {
  return evaluate<true>(parameters, residuals, tangent_jacobians);
}

template <bool kTangent>
bool ImuFactor::evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  Vector15d r;
  Eigen::Matrix<double, 15, 6> J0, J2;
  Eigen::Matrix<double, 15, 9> J1, J3;
  const bool want = jacobians != nullptr;
  evaluateTangent(parameters, &r, want && jacobians[0] ? &J0 : nullptr,
                  want && jacobians[1] ? &J1 : nullptr, want && jacobians[2] ? &J2 : nullptr,
                  want && jacobians[3] ? &J3 : nullptr);
  Eigen::Map<Vector15d> e(residuals);
  e = sqrt_info_ * r;
  if (!want) return true;
  if (jacobians[0] != nullptr) {
    const Eigen::Matrix<double, 15, 6> W0 = sqrt_info_ * J0;
    writePoseJacobian<kTangent, 15>(W0, parameters[0], jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> J(jacobians[1]);
    J = sqrt_info_ * J1;
  }
  if (jacobians[2] != nullptr) {
    const Eigen::Matrix<double, 15, 6> W2 = sqrt_info_ * J2;
    writePoseJacobian<kTangent, 15>(W2, parameters[2], jacobians[2]);
  }
  if (jacobians[3] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> J(jacobians[3]);
    J = sqrt_info_ * J3;
  }
  return true;
}

}  // namespace vins::estimator
