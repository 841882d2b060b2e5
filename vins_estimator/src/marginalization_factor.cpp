#include "vins/estimator/marginalization_factor.h"

#include "vins/estimator/pose_manifold.h"

#include <Eigen/Geometry>
#include <cmath>
#include <vector>
#include <stdexcept>
#include <utility>

namespace vins::estimator {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

}  // namespace

Eigen::Matrix<double, 6, 7> poseMinusJacobianAt(const double* x, const double* x0) {
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  const Eigen::Map<const Eigen::Quaterniond> q0(x0 + 3);
  const Eigen::Quaterniond a = q0.conjugate();
  const Eigen::Quaterniond r = a * q;
  // (a ⊗ q) in (x, y, z, w) order as a linear map of q: [w_a I + [a_v]x, a_v; -a_v^T, w_a].
  Eigen::Matrix4d L;
  L.topLeftCorner<3, 3>() = a.w() * Eigen::Matrix3d::Identity() + skew(a.vec());
  L.topRightCorner<3, 1>() = a.vec();
  L.bottomLeftCorner<1, 3>() = -a.vec().transpose();
  L(3, 3) = a.w();
  Eigen::Matrix<double, 3, 4> d_theta_d_r;
  d_theta_d_r.leftCols<3>() = (2.0 / r.w()) * Eigen::Matrix3d::Identity();
  d_theta_d_r.col(3) = -2.0 * r.vec() / (r.w() * r.w());
  Eigen::Matrix<double, 6, 7> J = Eigen::Matrix<double, 6, 7>::Zero();
  J.topLeftCorner<3, 3>().setIdentity();
  J.bottomRightCorner<3, 4>() = d_theta_d_r * L;
  return J;
}

MarginalizationFactor::MarginalizationFactor(std::shared_ptr<const MarginalizationPrior> prior)
    : prior_(std::move(prior)) {
  if (!prior_) throw std::invalid_argument("MarginalizationFactor: null prior");
  if (prior_->r.size() == 0) throw std::invalid_argument("MarginalizationFactor: rank-0 prior");
  for (const int s : prior_->block_sizes) mutable_parameter_block_sizes()->push_back(s);
  set_num_residuals(static_cast<int>(prior_->r.size()));
}

bool MarginalizationFactor::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const MarginalizationPrior& p = *prior_;
  Eigen::VectorXd dx;
  if (!p.delta(parameters, &dx)) return false;
  const int rows = static_cast<int>(p.r.size());
  Eigen::Map<Eigen::VectorXd>{residuals, rows} = p.r + p.J * dx;
  if (jacobians == nullptr) return true;
  for (size_t k = 0; k < p.parameter_blocks.size(); ++k) {
    if (jacobians[k] == nullptr) continue;
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> out(
        jacobians[k], rows, p.block_sizes[k]);
    const auto J_k = p.J.middleCols(p.tangent_offsets[k], p.tangent_sizes[k]);
    if (p.kinds[k] == BlockKind::kPose) {
      const Eigen::Quaterniond r =
          Eigen::Map<const Eigen::Quaterniond>(p.linearization_points[k].data() + 3).conjugate() *
          Eigen::Map<const Eigen::Quaterniond>(parameters[k] + 3);
      if (std::abs(r.w()) < 1e-12) return false;
      out = J_k * poseMinusJacobianAt(parameters[k], p.linearization_points[k].data());
    } else {
      out = J_k;
    }
  }
  return true;
}

bool MarginalizationFactor::normalEquations(double const* const* parameters, Eigen::MatrixXd* H,
                                            Eigen::VectorXd* g, double* cost) const {
  const MarginalizationPrior& p = *prior_;
  Eigen::VectorXd dx;
  if (!p.delta(parameters, &dx)) return false;
  const Eigen::VectorXd r = p.r + p.J * dx;
  *cost = 0.5 * r.squaredNorm();
  const Eigen::VectorXd Jr = p.J.transpose() * r;
  const Eigen::MatrixXd* JtJ = &p.JtJ;
  Eigen::MatrixXd local;
  if (p.JtJ.rows() != p.J.cols()) {  // a prior built without it
    local = p.J.transpose() * p.J;
    JtJ = &local;
  }
  // M_k = d Minus(x_k, x0_k) / d x_k * PlusJacobian(x_k) for poses.
  const std::size_t n = p.parameter_blocks.size();
  std::vector<Eigen::Matrix<double, 6, 6>> M(n);
  const PoseManifold manifold;
  for (std::size_t k = 0; k < n; ++k) {
    if (p.kinds[k] != BlockKind::kPose) continue;
    const Eigen::Quaterniond rel =
        Eigen::Map<const Eigen::Quaterniond>(p.linearization_points[k].data() + 3).conjugate() *
        Eigen::Map<const Eigen::Quaterniond>(parameters[k] + 3);
    if (std::abs(rel.w()) < 1e-12) return false;
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus;
    manifold.PlusJacobian(parameters[k], plus.data());
    M[k] = poseMinusJacobianAt(parameters[k], p.linearization_points[k].data()) * plus;
  }
  // H = M^T JtJ M and g = M^T J^T r with M block diagonal: the pose blocks' columns, then
  // their rows, are turned by their 6x6 M_k (the other blocks have M_k = I).
  *H = *JtJ;
  *g = Jr;
  for (std::size_t k = 0; k < n; ++k) {
    if (p.kinds[k] != BlockKind::kPose) continue;
    const int o = p.tangent_offsets[k];
    H->middleCols<6>(o) = (H->middleCols<6>(o) * M[k]).eval();
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (p.kinds[k] != BlockKind::kPose) continue;
    const int o = p.tangent_offsets[k];
    H->middleRows<6>(o) = (M[k].transpose() * H->middleRows<6>(o)).eval();
    g->segment<6>(o) = (M[k].transpose() * g->segment<6>(o)).eval();
  }
  return true;
}

}  // namespace vins::estimator
