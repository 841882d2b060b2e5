#pragma once
/// @file
/// @brief Uniform cumulative cubic B-spline on SO(3) x R^3: a C2-continuous body trajectory with
/// analytic position, velocity, acceleration, orientation, body angular velocity and body angular
/// acceleration.
///
/// Control points are (p_k, q_k), k = 0..N-1, uniformly spaced by dt (seconds). On segment
/// i (t in [i dt, (i+1) dt), u = t/dt - i in [0, 1)) with the uniform cubic basis B_j(u):
///   position    p(t) = sum_{j=0..3} B_j(u) p_{i+j}
///   orientation q(t) = q_i * prod_{j=1..3} Exp(Bc_j(u) d_j),   d_j = Log(q_{i+j-1}^-1 q_{i+j})
/// where Bc_j(u) = sum_{l>=j} B_l(u) is the cumulative basis:
///   Bc_1 = (5 + 3u - 3u^2 + u^3)/6,  Bc_2 = (1 + 3u + 3u^2 - 2u^3)/6,  Bc_3 = u^3/6.
/// Derivatives (body frame, A_j = Exp(Bc_j d_j), starting from w_0 = 0, dw_0 = 0):
///   w_j  = A_j^T w_{j-1} + Bc_j' d_j                          (R^T dR/dt = [w]x)
///   dw_j = A_j^T dw_{j-1} + (A_j^T w_{j-1}) x (Bc_j' d_j) + Bc_j'' d_j
/// using d(A_j^T)/dt = -[Bc_j' d_j]x A_j^T. omega_b = w_3, alpha_b = dw_3 = d(omega_b)/dt, and the
/// world angular acceleration is R alpha_b. Both the R^3 and the SO(3) parts are C2 in time.
///
/// Times: the spline's own clock is seconds since its start, t_s in [0, duration_s()]; the absolute
/// clock is integer nanoseconds, t_ns = start_ns() + round(t_s * 1e9).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

namespace vins::sim {

/// @brief The full kinematic state of the body at one instant.
struct TrajectoryState {
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();  ///< body origin in world [m]
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();  ///< rotates body into world
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();      ///< velocity in world [m/s]
  Eigen::Vector3d a_w = Eigen::Vector3d::Zero();      ///< acceleration in world [m/s^2]
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();  ///< angular velocity in body [rad/s]
  Eigen::Vector3d alpha_b = Eigen::Vector3d::Zero();  ///< d(omega_b)/dt [rad/s^2]
};

/// @brief Uniform cumulative cubic B-spline on SO(3) x R^3 (see the file comment for the math).
class CubicBSplineTrajectory {
 public:
  CubicBSplineTrajectory() = default;
  /// @brief @p p_ctrl and @p q_ctrl hold the same number N >= 4 of control points; the spline is
  /// defined on [0, (N-3) dt] seconds from @p start_ns. Throws std::invalid_argument otherwise.
  CubicBSplineTrajectory(int64_t start_ns, double dt_s, std::vector<Eigen::Vector3d> p_ctrl,
                         std::vector<Eigen::Quaterniond> q_ctrl);

  int64_t startNs() const { return start_ns_; }
  /// @brief Last valid stamp (start + duration, rounded down to the nanosecond).
  int64_t endNs() const;
  double knotSpacing_s() const { return dt_s_; }
  double duration_s() const;
  size_t numControlPoints() const { return p_ctrl_.size(); }
  const std::vector<Eigen::Vector3d>& positionControlPoints() const { return p_ctrl_; }
  const std::vector<Eigen::Quaterniond>& rotationControlPoints() const { return q_ctrl_; }
  /// @brief Centre time (seconds since start) of control point k: (k - 1) dt.
  double controlPointTime_s(size_t k) const { return (static_cast<double>(k) - 1.0) * dt_s_; }

  /// @brief The full state at @p t_s seconds since the start. Throws std::out_of_range when
  /// t_s is outside [0, duration_s()] by more than 1 microsecond.
  TrajectoryState evaluate(double t_s) const;
  /// @brief The full state at the absolute stamp @p t_ns.
  TrajectoryState evaluateNs(int64_t t_ns) const { return evaluate(toSeconds(t_ns)); }
  Eigen::Vector3d position(double t_s) const;
  Eigen::Quaterniond orientation(double t_s) const;
  double toSeconds(int64_t t_ns) const { return 1e-9 * static_cast<double>(t_ns - start_ns_); }

  /// @brief Segment index i and local parameter u for @p t_s (index clamped to the valid range).
  void locate(double t_s, int* segment, double* u) const;

  /// @brief Position on one segment from its four control points (for fitting).
  static Eigen::Vector3d segmentPosition(const std::array<Eigen::Vector3d, 4>& p, double u);
  /// @brief Orientation on one segment from its four control rotations (for fitting).
  static Eigen::Quaterniond segmentOrientation(const std::array<Eigen::Quaterniond, 4>& q,
                                               double u);
  /// @brief Uniform cubic basis weights B_0..B_3 at u and their first and second u-derivatives.
  static void basis(double u, Eigen::Vector4d* B, Eigen::Vector4d* dB, Eigen::Vector4d* ddB);
  /// @brief Cumulative basis Bc_0..Bc_3 (Bc_0 = 1) and their first and second u-derivatives.
  static void cumulativeBasis(double u, Eigen::Vector4d* Bc, Eigen::Vector4d* dBc,
                              Eigen::Vector4d* ddBc);

 private:
  int64_t start_ns_ = 0;
  double dt_s_ = 1.0;
  std::vector<Eigen::Vector3d> p_ctrl_;
  std::vector<Eigen::Quaterniond> q_ctrl_;
};

}  // namespace vins::sim
