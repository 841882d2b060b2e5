#pragma once
/// @file
/// @brief Radial-tangential (Brown-Conrady, OpenCV's 4-coefficient model with k3 = 0) distortion
/// of normalized image coordinates, its Jacobian, and its Newton inverse.
///
/// Shared by PinholeCamera and MeiCamera, and usable by the feature tracker on its own. For an
/// undistorted normalized point m = (x, y), r^2 = x^2 + y^2:
///
///   x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2)
///   y_d = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y

#include <Eigen/Core>

namespace vins::camera_models {

/// @brief The four radial-tangential coefficients (k1, k2 radial; p1, p2 tangential).
struct RadTanCoefficients {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
};

/// @brief Distorts the undistorted normalized point @p m_u; fills @p J_md_mu (d m_d / d m_u) when
/// it is not null.
Eigen::Vector2d distortRadTan(const RadTanCoefficients& coeffs, const Eigen::Vector2d& m_u,
                              Eigen::Matrix2d* J_md_mu = nullptr);

/// @brief Outcome of undistortRadTan().
struct RadTanUndistortion {
  /// @brief The undistorted normalized point (the last iterate, even when not converged).
  Eigen::Vector2d m_u = Eigen::Vector2d::Zero();
  /// @brief |distortRadTan(m_u) - m_d| in normalized units.
  double residual = 0.0;
  /// @brief Newton steps taken.
  int iterations = 0;
  /// @brief True when the residual is below 1e-12 (normalized units, i.e. about 1e-9 px for a
  /// 1000 px focal length) AND the solution is on the physical branch: |m_u|^2 below
  /// radTanMonotonicRadiusSquared() and det(d m_d / d m_u) > 0. (Past the radius where the radial
  /// polynomial folds, a far-out m_d can have a mathematically exact but unphysical preimage, e.g.
  /// on the opposite side of the axis; that is reported as not converged.)
  bool converged = false;
};

/// @brief The squared radius r^2 up to which the radial part r (1 + k1 r^2 + k2 r^4) is increasing,
/// i.e. the smallest positive root of 1 + 3 k1 r^2 + 5 k2 r^4 (+infinity when there is none).
double radTanMonotonicRadiusSquared(const RadTanCoefficients& coeffs);

/// @brief Tuning of undistortRadTan().
struct RadTanUndistortOptions {
  /// @brief Newton iterations at most.
  int max_iterations = 20;
  /// @brief Stop when the Newton step is shorter than this (normalized units).
  double step_tolerance = 1e-14;
};

/// @brief Inverts distortRadTan(): finds m_u with distortRadTan(m_u) = @p m_d.
///
/// Newton's method on the 2x2 distortion Jacobian, starting from m_u = m_d, with step halving
/// whenever a full step would increase the residual (so a far-out point where the Jacobian is
/// poorly conditioned does not diverge). Iterates until the step is below
/// options.step_tolerance or options.max_iterations. Unlike the fixed 8-iteration
/// fixed-point recursion m_u <- m_d - (distort(m_u) - m_u) of the original VINS-Mono, this reaches
/// machine precision at the image corners of strongly distorted lenses.
RadTanUndistortion undistortRadTan(const RadTanCoefficients& coeffs, const Eigen::Vector2d& m_d,
                                   const RadTanUndistortOptions& options = {});

}  // namespace vins::camera_models
