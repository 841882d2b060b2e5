#include "vins/estimator/projection_factor.h"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "vins/estimator/pose_manifold.h"

namespace vins::estimator {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Eigen::Matrix3d rotationOf(const double* pose) {
  return Eigen::Map<const Eigen::Quaterniond>(pose + 3).normalized().toRotationMatrix();
}

/// The rotations of a (pose i, pose j, extrinsic) triple and the products of them that every
/// visual term between frames i and j needs. They depend on the three quaternions only, and one
/// evaluation of the window meets each of its 50-odd frame pairs in a dozen terms or more, so
/// they are kept per pair (below) instead of computed per term.
struct PairRotations {
  double q[12] = {};  ///< the quaternions of pose i, pose j and the extrinsic they come from
  bool valid = false;
  Eigen::Matrix3d R_w_bi, R_w_bj, R_b_c;
  Eigen::Matrix3d R_c_w_j;      ///< R_b_c^T R_w_bj^T
  Eigen::Matrix3d R_c_ci;       ///< rotation camera i -> camera j
  Eigen::Matrix3d neg_R_cj_bi;  ///< -R_c_w_j R_w_bi (the rotation part of dP/d pose_i)
};

/// The triple's rotations: from a small per-thread table keyed by the blocks' addresses and
/// checked against the quaternions' bits, so that it is a pure function of the three
/// quaternions (a changed or reused block only costs a recomputation), and the values are
/// those of the same expressions evaluated in place, bit for bit.
const PairRotations& pairRotations(const double* pose_i, const double* pose_j,
                                   const double* ex_pose) {
  constexpr std::size_t kSlots = 128;
  thread_local std::array<PairRotations, kSlots> table;
  double q[12];
  std::memcpy(q, pose_i + 3, 4 * sizeof(double));
  std::memcpy(q + 4, pose_j + 3, 4 * sizeof(double));
  std::memcpy(q + 8, ex_pose + 3, 4 * sizeof(double));
  const std::uint64_t a = reinterpret_cast<std::uintptr_t>(pose_i) >> 3;
  const std::uint64_t b = reinterpret_cast<std::uintptr_t>(pose_j) >> 3;
  const std::size_t slot =
      static_cast<std::size_t>(((a * 0x9E3779B97F4A7C15ULL) ^ (b * 0xC2B2AE3D27D4EB4FULL)) >> 57) %
      kSlots;
  PairRotations& e = table[slot];
  if (e.valid && std::memcmp(e.q, q, sizeof(q)) == 0) return e;
  std::memcpy(e.q, q, sizeof(q));
  e.R_w_bi = rotationOf(pose_i);
  e.R_w_bj = rotationOf(pose_j);
  e.R_b_c = rotationOf(ex_pose);
  e.R_c_w_j = e.R_b_c.transpose() * e.R_w_bj.transpose();
  e.R_c_ci = e.R_c_w_j * e.R_w_bi * e.R_b_c;
  e.neg_R_cj_bi = -e.R_c_w_j * e.R_w_bi;
  e.valid = true;
  return e;
}

/// The point chain of the file comment, with the rotations the Jacobians need.
struct PointChain {
  const PairRotations* rot = nullptr;
  Eigen::Vector3d P_ci, P_bi, P_bj, P_cj;
};

PointChain pointChain(const double* pose_i, const double* pose_j, const double* ex_pose,
                      double inv_depth, const Eigen::Vector3d& ray_i) {
  PointChain c;
  const Eigen::Map<const Eigen::Vector3d> p_w_bi(pose_i);
  const Eigen::Map<const Eigen::Vector3d> p_w_bj(pose_j);
  const Eigen::Map<const Eigen::Vector3d> p_b_c(ex_pose);
  c.rot = &pairRotations(pose_i, pose_j, ex_pose);
  const PairRotations& r = *c.rot;
  c.P_ci = ray_i / inv_depth;
  c.P_bi = r.R_b_c * c.P_ci + p_b_c;
  const Eigen::Vector3d P_w = r.R_w_bi * c.P_bi + p_w_bi;
  c.P_bj = r.R_w_bj.transpose() * (P_w - p_w_bj);
  c.P_cj = r.R_b_c.transpose() * (c.P_bj - p_b_c);
  return c;
}

/// Fills the requested Jacobians of the first four blocks (pose_i, pose_j, extrinsic, inverse
/// depth) from dr/dP_cj and the chain: tangent (kTangent) or ambient pose Jacobians.
template <bool kTangent>
void chainJacobians(const Eigen::Matrix<double, 2, 3>& dr_dP, const PointChain& c,
                    const Eigen::Vector3d& ray_i, double inv_depth, double const* const* parameters,
                    double** jacobians) {
  const PairRotations& r = *c.rot;
  if (jacobians[0] != nullptr) {
    Eigen::Matrix<double, 3, 6> dP;
    dP.leftCols<3>() = r.R_c_w_j;
    dP.rightCols<3>() = r.neg_R_cj_bi * skew(c.P_bi);
    writePoseJacobian<kTangent, 2>(dr_dP * dP, parameters[0], jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Matrix<double, 3, 6> dP;
    dP.leftCols<3>() = -r.R_c_w_j;
    dP.rightCols<3>() = r.R_b_c.transpose() * skew(c.P_bj);
    writePoseJacobian<kTangent, 2>(dr_dP * dP, parameters[1], jacobians[1]);
  }
  if (jacobians[2] != nullptr) {
    Eigen::Matrix<double, 3, 6> dP;
    dP.leftCols<3>() =
        r.R_b_c.transpose() * (r.R_w_bj.transpose() * r.R_w_bi - Eigen::Matrix3d::Identity());
    dP.rightCols<3>() = skew(c.P_cj) - r.R_c_ci * skew(c.P_ci);
    writePoseJacobian<kTangent, 2>(dr_dP * dP, parameters[2], jacobians[2]);
  }
  if (jacobians[3] != nullptr) {
    const Eigen::Vector3d dP = -r.R_c_ci * ray_i / (inv_depth * inv_depth);
    Eigen::Map<Eigen::Vector2d>{jacobians[3]} = dr_dP * dP;
  }
}

/// Sphere residual s B^T (P/|P| - u) and, unless @p dr_dP is null, its derivative with respect
/// to P.
void sphereResidual(const Eigen::Vector3d& P, const Eigen::Vector3d& u,
                    const Eigen::Matrix<double, 3, 2>& B, double s, Eigen::Vector2d* r,
                    Eigen::Matrix<double, 2, 3>* dr_dP) {
  const double norm = P.norm();
  const Eigen::Vector3d n = P / norm;
  *r = s * B.transpose() * (n - u);
  if (dr_dP == nullptr) return;
  *dr_dP = s * B.transpose() * (Eigen::Matrix3d::Identity() - n * n.transpose()) / norm;
}

/// Plane residual s (P.xy/P.z - m.xy) and, unless @p dr_dP is null, its derivative with respect
/// to P.
void planeResidual(const Eigen::Vector3d& P, const Eigen::Vector2d& m, double s, Eigen::Vector2d* r,
                   Eigen::Matrix<double, 2, 3>* dr_dP) {
  const double inv_z = 1.0 / P.z();
  *r = s * (P.head<2>() * inv_z - m);
  if (dr_dP == nullptr) return;
  *dr_dP << inv_z, 0.0, -P.x() * inv_z * inv_z, 0.0, inv_z, -P.y() * inv_z * inv_z;
  *dr_dP *= s;
}

}  // namespace

Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& u) {
  const Eigen::Vector3d n = u.normalized();
  // |n_z| > cos(8 deg) ~ 0.99: e_z is too close to n for a well-conditioned cross product.
  const Eigen::Vector3d a =
      std::abs(n.z()) > 0.99 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = n.cross(a).normalized();
  B.col(1) = n.cross(B.col(0));
  return B;
}

ProjectionFactor::ProjectionFactor(const Eigen::Vector3d& ray_i, const Eigen::Vector3d& ray_j,
                                   VisualResidualModel model, double sqrt_info)
    : ray_i_(ray_i), model_(model), sqrt_info_(sqrt_info) {
  if (model_ == VisualResidualModel::kUnitSphere) {
    meas_j_ = ray_j.normalized();
  } else {
    meas_j_ = ray_j / ray_j.z();
  }
  basis_j_ = tangentBasis(meas_j_);
}

Eigen::Vector3d ProjectionFactor::pointInCameraJ(const double* pose_i, const double* pose_j,
                                                 const double* ex_pose, double inv_depth,
                                                 const Eigen::Vector3d& ray_i) {
  return pointChain(pose_i, pose_j, ex_pose, inv_depth, ray_i).P_cj;
}

bool ProjectionFactor::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  return evaluate<false>(parameters, residuals, jacobians);
}

bool ProjectionFactor::evaluateWithTangentJacobians(double const* const* parameters,
                                                    double* residuals,
                                                    double** tangent_jacobians) const {
  return evaluate<true>(parameters, residuals, tangent_jacobians);
}

template <bool kTangent>
bool ProjectionFactor::evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const double inv_depth = parameters[3][0];
  const PointChain c = pointChain(parameters[0], parameters[1], parameters[2], inv_depth, ray_i_);
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 3> dr_dP;
  Eigen::Matrix<double, 2, 3>* want_dr_dP = jacobians != nullptr ? &dr_dP : nullptr;
  if (model_ == VisualResidualModel::kUnitSphere) {
    sphereResidual(c.P_cj, meas_j_, basis_j_, sqrt_info_, &r, want_dr_dP);
  } else {
    planeResidual(c.P_cj, meas_j_.head<2>(), sqrt_info_, &r, want_dr_dP);
  }
  Eigen::Map<Eigen::Vector2d>{residuals} = r;
  if (jacobians != nullptr) {
    chainJacobians<kTangent>(dr_dP, c, ray_i_, inv_depth, parameters, jacobians);
  }
  return true;
}

ProjectionTdFactor::ProjectionTdFactor(const TimedObservation& obs_i, const TimedObservation& obs_j,
                                       const RollingShutter& rolling_shutter,
                                       VisualResidualModel model, double sqrt_info)
    : point_i_(obs_i.point / obs_i.point.z()),
      point_j_(obs_j.point / obs_j.point.z()),
      vel_i_(obs_i.velocity.x(), obs_i.velocity.y(), 0.0),
      vel_j_(obs_j.velocity.x(), obs_j.velocity.y(), 0.0),
      row_time_i_(rolling_shutter.readout_s * (obs_i.row_px - 0.5 * rolling_shutter.rows) /
                  rolling_shutter.rows),
      row_time_j_(rolling_shutter.readout_s * (obs_j.row_px - 0.5 * rolling_shutter.rows) /
                  rolling_shutter.rows),
      td_ref_i_(obs_i.td_ref_s),
      td_ref_j_(obs_j.td_ref_s),
      basis_j_(tangentBasis(point_j_)),
      model_(model),
      sqrt_info_(sqrt_info) {}

bool ProjectionTdFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  return evaluate<false>(parameters, residuals, jacobians);
}

bool ProjectionTdFactor::evaluateWithTangentJacobians(double const* const* parameters,
                                                      double* residuals,
                                                      double** tangent_jacobians) const {
  return evaluate<true>(parameters, residuals, tangent_jacobians);
}

template <bool kTangent>
bool ProjectionTdFactor::evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const double inv_depth = parameters[3][0];
  const double td = parameters[4][0];
  const Eigen::Vector3d m_i = point_i_ - shiftI(td) * vel_i_;
  const Eigen::Vector3d m_j = point_j_ - shiftJ(td) * vel_j_;
  const PointChain c = pointChain(parameters[0], parameters[1], parameters[2], inv_depth, m_i);

  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 3> dr_dP;
  Eigen::Matrix<double, 2, 3>* want_dr_dP = jacobians != nullptr ? &dr_dP : nullptr;
  Eigen::Vector2d dr_dtd_meas;  // the measurement's part of dr/dtd (Jacobians only)
  if (model_ == VisualResidualModel::kUnitSphere) {
    const double m_norm = m_j.norm();
    const Eigen::Vector3d u_j = m_j / m_norm;
    sphereResidual(c.P_cj, u_j, basis_j_, sqrt_info_, &r, want_dr_dP);
    // r = s B^T (n - u_j(td)), du_j/dtd = -(I - u u^T) v_j / |m_j|.
    if (jacobians != nullptr) {
      dr_dtd_meas = sqrt_info_ * basis_j_.transpose() *
                    ((Eigen::Matrix3d::Identity() - u_j * u_j.transpose()) * vel_j_) / m_norm;
    }
  } else {
    planeResidual(c.P_cj, m_j.head<2>(), sqrt_info_, &r, want_dr_dP);
    dr_dtd_meas = sqrt_info_ * vel_j_.head<2>();
  }
  Eigen::Map<Eigen::Vector2d>{residuals} = r;
  if (jacobians == nullptr) return true;
  chainJacobians<kTangent>(dr_dP, c, m_i, inv_depth, parameters, jacobians);
  if (jacobians[4] != nullptr) {
    // dP_ci/dtd = -[v_i; 0] / lambda.
    const Eigen::Vector3d dP = c.rot->R_c_ci * (-vel_i_ / inv_depth);
    Eigen::Map<Eigen::Vector2d>{jacobians[4]} = dr_dP * dP + dr_dtd_meas;
  }
  return true;
}

}  // namespace vins::estimator
