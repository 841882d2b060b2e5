#pragma once
/// @file
/// @brief Central-difference Jacobians and a gtest helper that compares them with analytic ones.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <string>

namespace vins_test {

/// @brief J(i, j) = d f_i / d x_j by central differences with step @p h, for f: R^n -> R^m.
/// @p f takes an Eigen::VectorXd and returns something convertible to Eigen::VectorXd.
template <typename F>
Eigen::MatrixXd centralDifferenceJacobian(const F& f, const Eigen::VectorXd& x0, double h = 1e-6) {
  const Eigen::VectorXd y0 = f(x0);
  Eigen::MatrixXd J(y0.size(), x0.size());
  for (Eigen::Index j = 0; j < x0.size(); ++j) {
    Eigen::VectorXd xp = x0, xm = x0;
    xp[j] += h;
    xm[j] -= h;
    const Eigen::VectorXd yp = f(xp);
    const Eigen::VectorXd ym = f(xm);
    J.col(j) = (yp - ym) / (2.0 * h);
  }
  return J;
}

/// @brief Checks @p J_analytic against central differences of @p f at @p x0: the largest absolute
/// difference must be below @p rel_tol times max(1, largest |entry| of the numerical Jacobian).
template <typename F>
::testing::AssertionResult jacobianMatches(const std::string& name,
                                           const Eigen::MatrixXd& J_analytic, const F& f,
                                           const Eigen::VectorXd& x0, double rel_tol = 1e-6,
                                           double h = 1e-6) {
  const Eigen::MatrixXd J_num = centralDifferenceJacobian(f, x0, h);
  if (J_num.rows() != J_analytic.rows() || J_num.cols() != J_analytic.cols()) {
    return ::testing::AssertionFailure()
           << name << ": analytic Jacobian is " << J_analytic.rows() << "x" << J_analytic.cols()
           << ", numerical is " << J_num.rows() << "x" << J_num.cols();
  }
  const double scale = std::max(1.0, J_num.cwiseAbs().maxCoeff());
  const double err = (J_analytic - J_num).cwiseAbs().maxCoeff();
  if (err <= rel_tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << name << ": max |J_analytic - J_numerical| = " << err << " > " << rel_tol << " * "
         << scale << "\nanalytic:\n"
         << J_analytic << "\nnumerical:\n"
         << J_num;
}

}  // namespace vins_test
