#include "vins/estimator/initialization/visual_inertial_alignment.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <limits>

namespace vins::estimator {
namespace {

Eigen::Vector3d logQuaternion(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec() / q.w();
  return (2.0 * std::atan2(s, q.w()) / s) * q.vec();
}

bool framesUsable(const std::vector<AlignmentFrame>& frames) {
  if (frames.size() < 2) return false;
  for (size_t k = 1; k < frames.size(); ++k) {
    if (frames[k].imu_from_prev == nullptr || !(frames[k].imu_from_prev->sumDt() > 0.0)) {
      return false;
    }
  }
  return true;
}

/// The system of ScaleFormulation::kInverseScale (see the header): the file comment's equations
/// multiplied by lambda = 1/s, unknowns [v'_0 .. v'_{N-1}, w', lambda] with v' = lambda v and
/// lambda g_c0 = lambda g0 + G w'. Position rows:
///   R_k^T (pbar_{k+1} - pbar_k) = T v'_k + 1/2 T^2 R_k^T G w'
///                                 + lambda (alpha - p_b_c + R_k^T R_{k+1} p_b_c + 1/2 T^2 R_k^T
///                                 g0)
/// velocity rows:
///   0 = -v'_k + R_k^T R_{k+1} v'_{k+1} - T R_k^T G w' - lambda (beta + T R_k^T g0).
void buildInverseSystem(const std::vector<AlignmentFrame>& frames, const Eigen::Vector3d& p_b_c,
                        const Eigen::Vector3d& g0, const Eigen::MatrixXd& G, Eigen::MatrixXd* H,
                        Eigen::VectorXd* b) {
  const int N = static_cast<int>(frames.size());
  const int dg = static_cast<int>(G.cols());
  const int n_state = 3 * N + dg + 1;
  H->setZero(6 * (N - 1), n_state);
  b->setZero(6 * (N - 1));
  for (int k = 0; k + 1 < N; ++k) {
    const Preintegration& pre = *frames[k + 1].imu_from_prev;
    const double T = pre.sumDt();
    const Eigen::Matrix3d Rk_t = frames[k].R_c0_b.transpose();
    const Eigen::Matrix3d R_k_k1 = Rk_t * frames[k + 1].R_c0_b;
    const int r = 6 * k;
    const Eigen::Matrix3d Ag = 0.5 * T * T * Rk_t;
    H->block<3, 3>(r, 3 * k) = T * Eigen::Matrix3d::Identity();
    H->block(r, 3 * N, 3, dg) = Ag * G;
    H->block<3, 1>(r, 3 * N + dg) = pre.alpha() - p_b_c + R_k_k1 * p_b_c + Ag * g0;
    b->segment<3>(r) = Rk_t * (frames[k + 1].p_c0_c - frames[k].p_c0_c);
    const Eigen::Matrix3d Bg = -T * Rk_t;
    H->block<3, 3>(r + 3, 3 * k) = -Eigen::Matrix3d::Identity();
    H->block<3, 3>(r + 3, 3 * (k + 1)) = R_k_k1;
    H->block(r + 3, 3 * N, 3, dg) = Bg * G;
    H->block<3, 1>(r + 3, 3 * N + dg) = -pre.beta() + Bg * g0;
  }
}

/// The stacked system H x = b of the file comment (kScale) or of buildInverseSystem
/// (kInverseScale). Gravity enters as g_c0 = g0 + G w, where G is 3x3 identity (linear
/// alignment, g0 = 0) or the 3x2 tangent basis (refinement).
/// kScale unknowns: [v_0 .. v_{N-1}, w, kScaleConditioning * s].
void buildSystem(const std::vector<AlignmentFrame>& frames, const Eigen::Vector3d& p_b_c,
                 const Eigen::Vector3d& g0, const Eigen::MatrixXd& G, Eigen::MatrixXd* H,
                 Eigen::VectorXd* b, ScaleFormulation formulation) {
  if (formulation == ScaleFormulation::kInverseScale) {
    buildInverseSystem(frames, p_b_c, g0, G, H, b);
    return;
  }
  const int N = static_cast<int>(frames.size());
  const int dg = static_cast<int>(G.cols());
  const int n_state = 3 * N + dg + 1;
  H->setZero(6 * (N - 1), n_state);
  b->setZero(6 * (N - 1));
  for (int k = 0; k + 1 < N; ++k) {
    const Preintegration& pre = *frames[k + 1].imu_from_prev;
    const double T = pre.sumDt();
    const Eigen::Matrix3d Rk_t = frames[k].R_c0_b.transpose();
    const Eigen::Matrix3d R_k_k1 = Rk_t * frames[k + 1].R_c0_b;
    const int r = 6 * k;
    // Position rows (eq. 30 with g^{c0} = -g_c0).
    const Eigen::Matrix3d Ag = -0.5 * T * T * Rk_t;
    H->block<3, 3>(r, 3 * k) = -T * Eigen::Matrix3d::Identity();
    H->block(r, 3 * N, 3, dg) = Ag * G;
    H->block<3, 1>(r, 3 * N + dg) =
        Rk_t * (frames[k + 1].p_c0_c - frames[k].p_c0_c) / kScaleConditioning;
    b->segment<3>(r) = pre.alpha() - p_b_c + R_k_k1 * p_b_c - Ag * g0;
    // Velocity rows.
    const Eigen::Matrix3d Bg = -T * Rk_t;
    H->block<3, 3>(r + 3, 3 * k) = -Eigen::Matrix3d::Identity();
    H->block<3, 3>(r + 3, 3 * (k + 1)) = R_k_k1;
    H->block(r + 3, 3 * N, 3, dg) = Bg * G;
    b->segment<3>(r + 3) = pre.beta() - Bg * g0;
  }
}

Eigen::VectorXd solveLeastSquares(const Eigen::MatrixXd& H, const Eigen::VectorXd& b) {
  return H.colPivHouseholderQr().solve(b);
}

/// Scale, gravity correction and velocities from the solution @p x of buildSystem.
struct Unpacked {
  double scale = 0.0;
  Eigen::VectorXd w;
  std::vector<Eigen::Vector3d> v_b;
};
Unpacked unpack(const Eigen::VectorXd& x, int N, int dg, ScaleFormulation formulation) {
  Unpacked u;
  const double last = x(3 * N + dg);
  const bool inverse = formulation == ScaleFormulation::kInverseScale;
  u.scale = inverse ? 1.0 / last : last / kScaleConditioning;
  u.w = x.segment(3 * N, dg);
  if (inverse) u.w /= last;
  for (int k = 0; k < N; ++k) {
    const Eigen::Vector3d v = x.segment<3>(3 * k);
    u.v_b.push_back(inverse ? Eigen::Vector3d(v / last) : v);
  }
  return u;
}

/// sqrt(Cov(x)_ss) / |x_s| of the least-squares solution x of H x = b, with the covariance
/// sigma^2 (H^T H)^-1 and sigma^2 = |b - H x|^2 / (rows - cols) estimated from the residual;
/// the scale is the last unknown. Infinity when there is no redundancy or H^T H is singular.
double scaleRelativeStd(const Eigen::MatrixXd& H, const Eigen::VectorXd& b,
                        const Eigen::VectorXd& x) {
  const Eigen::Index m = H.rows(), n = H.cols();
  const double inf = std::numeric_limits<double>::infinity();
  if (m <= n || x(n - 1) == 0.0) return inf;
  const double sigma2 = (b - H * x).squaredNorm() / static_cast<double>(m - n);
  const Eigen::MatrixXd A = H.transpose() * H;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
  if (ldlt.info() != Eigen::Success) return inf;
  Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
  e(n - 1) = 1.0;
  const double var_s = sigma2 * ldlt.solve(e)(n - 1);
  if (!(var_s >= 0.0) || !std::isfinite(var_s)) return inf;
  return std::sqrt(var_s) / std::abs(x(n - 1));
}

}  // namespace

const char* alignmentStatusName(AlignmentStatus status) {
  switch (status) {
    case AlignmentStatus::kOk:
      return "ok";
    case AlignmentStatus::kTooFewFrames:
      return "too few frames or missing preintegration";
    case AlignmentStatus::kGravityNormMismatch:
      return "gravity magnitude mismatch";
    case AlignmentStatus::kNonPositiveScale:
      return "non-positive scale";
    case AlignmentStatus::kNotFinite:
      return "degenerate system (non-finite solution)";
  }
  return "unknown";
}

bool solveGyroscopeBias(const std::vector<AlignmentFrame>& frames, Eigen::Vector3d* bg) {
  if (!framesUsable(frames)) return false;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (size_t k = 0; k + 1 < frames.size(); ++k) {
    const Preintegration& pre = *frames[k + 1].imu_from_prev;
    const Eigen::Quaterniond q_k_k1(frames[k].R_c0_b.transpose() * frames[k + 1].R_c0_b);
    const Eigen::Matrix3d J = pre.jacobian().block<3, 3>(kIdxR, kIdxBg);
    // J (bg - bg_lin) = Log(gamma^-1 q_k_k1)  =>  J bg = Log(.) + J bg_lin.
    const Eigen::Vector3d r =
        logQuaternion(pre.gamma().conjugate() * q_k_k1) + J * pre.linearizedBg();
    A += J.transpose() * J;
    rhs += J.transpose() * r;
  }
  const Eigen::Vector3d x = A.ldlt().solve(rhs);
  if (!x.allFinite()) return false;
  *bg = x;
  return true;
}

Eigen::Matrix<double, 3, 2> gravityTangentBasis(const Eigen::Vector3d& g) {
  const Eigen::Vector3d a = g.normalized();
  // The coordinate axis least aligned with a (the original tests a == z exactly).
  Eigen::Vector3d e = Eigen::Vector3d::UnitZ();
  if (std::abs(a.z()) > 0.9) e = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d b1 = (e - a * a.dot(e)).normalized();
  const Eigen::Vector3d b2 = a.cross(b1);
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = b1;
  B.col(1) = b2;
  return B;
}

AlignmentResult refineGravity(const std::vector<AlignmentFrame>& frames,
                              const Eigen::Vector3d& p_b_c, double g_norm, Eigen::Vector3d g_c0,
                              ScaleFormulation formulation) {
  AlignmentResult result;
  if (!framesUsable(frames)) {
    result.message = "need at least two frames, each after the first with a preintegration";
    return result;
  }
  const int N = static_cast<int>(frames.size());
  Eigen::Vector3d g0 = g_c0.normalized() * g_norm;
  Eigen::VectorXd x;
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
  for (int it = 0; it < kGravityRefinementIterations; ++it) {
    const Eigen::MatrixXd B = gravityTangentBasis(g0);
    buildSystem(frames, p_b_c, g0, B, &H, &b, formulation);
    x = solveLeastSquares(H, b);
    if (!x.allFinite()) {
      result.status = AlignmentStatus::kNotFinite;
      result.message = "gravity refinement: non-finite solution";
      return result;
    }
    const Unpacked step = unpack(x, N, 2, formulation);
    if (!std::isfinite(step.scale) || !step.w.allFinite()) {
      result.status = AlignmentStatus::kNotFinite;
      result.message = "gravity refinement: zero inverse scale";
      return result;
    }
    g0 = (g0 + B * step.w).normalized() * g_norm;
  }
  const Unpacked u = unpack(x, N, 2, formulation);
  result.g_c0 = g0;
  result.scale = u.scale;
  result.scale_rel_std = scaleRelativeStd(H, b, x);
  result.v_b = u.v_b;
  if (!(result.scale > 0.0)) {
    result.status = AlignmentStatus::kNonPositiveScale;
    result.message = "refined scale " + std::to_string(result.scale) + " is not positive";
    return result;
  }
  result.status = AlignmentStatus::kOk;
  return result;
}

AlignmentResult linearAlignment(const std::vector<AlignmentFrame>& frames,
                                const Eigen::Vector3d& p_b_c, double g_norm,
                                ScaleFormulation formulation) {
  AlignmentResult result;
  if (!framesUsable(frames)) {
    result.message = "need at least two frames, each after the first with a preintegration";
    return result;
  }
  const int N = static_cast<int>(frames.size());
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
  buildSystem(frames, p_b_c, Eigen::Vector3d::Zero(), Eigen::MatrixXd::Identity(3, 3), &H, &b,
              formulation);
  const Eigen::VectorXd x = solveLeastSquares(H, b);
  if (!x.allFinite()) {
    result.status = AlignmentStatus::kNotFinite;
    result.message = "linear alignment: non-finite solution";
    return result;
  }
  const Unpacked u = unpack(x, N, 3, formulation);
  if (!std::isfinite(u.scale) || !u.w.allFinite()) {
    result.status = AlignmentStatus::kNotFinite;
    result.message = "linear alignment: zero inverse scale";
    return result;
  }
  result.g_c0_linear = u.w;
  result.scale_linear = u.scale;
  if (std::abs(result.g_c0_linear.norm() - g_norm) > kGravityNormTolerance) {
    result.status = AlignmentStatus::kGravityNormMismatch;
    result.message = "linear |g| = " + std::to_string(result.g_c0_linear.norm()) + ", expected " +
                     std::to_string(g_norm);
    return result;
  }
  if (!(result.scale_linear > 0.0)) {
    result.status = AlignmentStatus::kNonPositiveScale;
    result.message = "linear scale " + std::to_string(result.scale_linear) + " is not positive";
    return result;
  }
  AlignmentResult refined = refineGravity(frames, p_b_c, g_norm, result.g_c0_linear, formulation);
  refined.g_c0_linear = result.g_c0_linear;
  refined.scale_linear = result.scale_linear;
  return refined;
}

double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

Eigen::Matrix3d rotationFromGravity(const Eigen::Vector3d& g_c0, const Eigen::Matrix3d& R_c0_ref) {
  const Eigen::Matrix3d R0 =
      Eigen::Quaterniond::FromTwoVectors(g_c0.normalized(), -Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  const double yaw = yawOf(R0 * R_c0_ref);
  return Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R0;
}

double imuExcitation(const std::vector<AlignmentFrame>& frames) {
  std::vector<Eigen::Vector3d> acc;
  for (size_t k = 1; k < frames.size(); ++k) {
    const Preintegration* pre = frames[k].imu_from_prev;
    if (pre == nullptr || !(pre->sumDt() > 0.0)) continue;
    acc.push_back(pre->beta() / pre->sumDt());
  }
  if (acc.size() < 2) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& a : acc) mean += a;
  mean /= static_cast<double>(acc.size());
  double var = 0.0;
  for (const auto& a : acc) var += (a - mean).squaredNorm();
  return std::sqrt(var / static_cast<double>(acc.size() - 1));
}

}  // namespace vins::estimator
