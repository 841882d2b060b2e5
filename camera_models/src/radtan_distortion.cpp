#include "vins/camera_models/radtan_distortion.h"

#include <Eigen/LU>
#include <cmath>
#include <limits>

namespace vins::camera_models {

Eigen::Vector2d distortRadTan(const RadTanCoefficients& c, const Eigen::Vector2d& m_u,
                              Eigen::Matrix2d* J_md_mu) {
  const double x = m_u.x();
  const double y = m_u.y();
  const double x2 = x * x;
  const double y2 = y * y;
  const double xy = x * y;
  const double r2 = x2 + y2;
  const double radial = 1.0 + r2 * (c.k1 + c.k2 * r2);
  const Eigen::Vector2d m_d(x * radial + 2.0 * c.p1 * xy + c.p2 * (r2 + 2.0 * x2),
                            y * radial + c.p1 * (r2 + 2.0 * y2) + 2.0 * c.p2 * xy);
  if (J_md_mu != nullptr) {
    // d(radial)/dx = 2 x (k1 + 2 k2 r^2), likewise for y.
    const double dradial_dr2 = c.k1 + 2.0 * c.k2 * r2;
    const double cross = 2.0 * xy * dradial_dr2 + 2.0 * c.p1 * x + 2.0 * c.p2 * y;
    (*J_md_mu)(0, 0) = radial + 2.0 * x2 * dradial_dr2 + 2.0 * c.p1 * y + 6.0 * c.p2 * x;
    (*J_md_mu)(0, 1) = cross;
    (*J_md_mu)(1, 0) = cross;
    (*J_md_mu)(1, 1) = radial + 2.0 * y2 * dradial_dr2 + 6.0 * c.p1 * y + 2.0 * c.p2 * x;
  }
  return m_d;
}

double radTanMonotonicRadiusSquared(const RadTanCoefficients& c) {
  // Roots in s = r^2 of a s^2 + b s + 1 with a = 5 k2, b = 3 k1; the value at s = 0 is 1 > 0.
  constexpr double kNone = std::numeric_limits<double>::infinity();
  const double a = 5.0 * c.k2;
  const double b = 3.0 * c.k1;
  if (a == 0.0) return b < 0.0 ? -1.0 / b : kNone;
  const double disc = b * b - 4.0 * a;
  if (disc < 0.0) return kNone;
  // Numerically stable pair of roots: q / a and 1 / q.
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  double smallest = kNone;
  for (const double root : {q / a, 1.0 / q}) {
    if (root > 0.0 && root < smallest) smallest = root;
  }
  return smallest;
}

RadTanUndistortion undistortRadTan(const RadTanCoefficients& coeffs, const Eigen::Vector2d& m_d,
                                   const RadTanUndistortOptions& options) {
  constexpr double kResidualTolerance = 1e-12;
  RadTanUndistortion out;
  Eigen::Vector2d m_u = m_d;
  Eigen::Matrix2d J;
  Eigen::Vector2d residual = distortRadTan(coeffs, m_u, &J) - m_d;
  double residual_norm = residual.norm();
  bool step_small = residual_norm == 0.0;
  while (!step_small && out.iterations < options.max_iterations) {
    ++out.iterations;
    const double det = J.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-300) break;
    Eigen::Vector2d step = -J.inverse() * residual;
    // Step halving: accept the first step (full, 1/2, 1/4, ...) that does not increase the
    // residual; at the solution Newton converges quadratically and the full step is taken.
    Eigen::Vector2d candidate = m_u + step;
    Eigen::Matrix2d J_candidate;
    Eigen::Vector2d residual_candidate = distortRadTan(coeffs, candidate, &J_candidate) - m_d;
    for (int halving = 0; halving < 30 && !(residual_candidate.norm() <= residual_norm);
         ++halving) {
      step *= 0.5;
      candidate = m_u + step;
      residual_candidate = distortRadTan(coeffs, candidate, &J_candidate) - m_d;
    }
    if (!(residual_candidate.norm() <= residual_norm)) break;  // no descent: stuck
    m_u = candidate;
    J = J_candidate;
    residual = residual_candidate;
    residual_norm = residual.norm();
    step_small = step.norm() < options.step_tolerance || residual_norm == 0.0;
  }
  out.m_u = m_u;
  out.residual = residual_norm;
  // A step that stalls at the rounding level (no descent possible) with a tiny residual is also a
  // converged solution.
  out.converged = std::isfinite(residual_norm) && residual_norm < kResidualTolerance &&
                  m_u.squaredNorm() <= radTanMonotonicRadiusSquared(coeffs) &&
                  J.determinant() > 0.0;
  return out;
}

}  // namespace vins::camera_models
