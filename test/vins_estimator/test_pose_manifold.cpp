// PoseManifold: Ceres' manifold invariants, the VINS perturbation, and the tangent -> ambient
// Jacobian conversion used by every factor.
#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <random>

#include "vins/estimator/pose_manifold.h"
#include "vins_test/numerical_jacobian.h"

namespace vins::estimator {
namespace {

Eigen::Matrix<double, 7, 1> randomPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix<double, 7, 1> x;
  x << 3 * n(rng), 3 * n(rng), 3 * n(rng), n(rng), n(rng), n(rng), n(rng);
  x.tail<4>().normalize();
  return x;
}

TEST(PoseManifold, CeresInvariantsHold) {
  using namespace ceres;  // the invariants macro names ceres' matchers unqualified
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 0.3);
  const PoseManifold manifold;
  for (int trial = 0; trial < 50; ++trial) {
    const ceres::Vector x = randomPose(rng);
    ceres::Vector y = randomPose(rng);
    // Keep y within the chart (relative rotation under a half turn).
    Eigen::Matrix<double, 6, 1> d;
    for (int i = 0; i < 6; ++i) d[i] = n(rng);
    ceres::Vector yy(7);
    manifold.Plus(x.data(), d.data(), yy.data());
    y = yy;
    ceres::Vector delta(6);
    for (int i = 0; i < 6; ++i) delta[i] = n(rng);
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
  }
}

TEST(PoseManifold, PerturbationIsRightMultiplicationWithHalfAngle) {
  const PoseManifold manifold;
  Eigen::Matrix<double, 7, 1> x;
  x << 1, 2, 3, 0, 0, std::sin(0.3), std::cos(0.3);  // 0.6 rad about z
  Eigen::Matrix<double, 6, 1> delta;
  delta << 0.1, 0, 0, 0.02, 0, 0;
  Eigen::Matrix<double, 7, 1> y;
  manifold.Plus(x.data(), delta.data(), y.data());
  const Eigen::Quaterniond q_x(x[6], x[3], x[4], x[5]);
  const Eigen::Quaterniond expected =
      (q_x * Eigen::Quaterniond(1.0, 0.01, 0.0, 0.0)).normalized();  // [1, dtheta/2]
  const Eigen::Quaterniond q_y(y[6], y[3], y[4], y[5]);
  EXPECT_LT(q_y.angularDistance(expected), 1e-15);
  EXPECT_DOUBLE_EQ(y[0], 1.1);
  // The rotation increment is applied in the body frame: q_x^-1 q_y is about x by ~0.02 rad.
  const Eigen::AngleAxisd rel(q_x.conjugate() * q_y);
  EXPECT_NEAR(rel.angle(), 2.0 * std::atan(0.01), 1e-14);
  EXPECT_NEAR(std::abs(rel.axis().x()), 1.0, 1e-12);
}

TEST(PoseManifold, MinusHandlesTheQuaternionSign) {
  const PoseManifold manifold;
  std::mt19937 rng(3);
  const Eigen::Matrix<double, 7, 1> x = randomPose(rng);
  Eigen::Matrix<double, 7, 1> y = x;
  y.tail<4>() = -y.tail<4>();  // the same rotation
  Eigen::Matrix<double, 6, 1> d;
  ASSERT_TRUE(manifold.Minus(y.data(), x.data(), d.data()));
  EXPECT_LT(d.norm(), 1e-15);
}

TEST(PoseManifold, AmbientJacobianReproducesTheTangentJacobian) {
  // A function of the pose, f(x) = R^T (a - p) (a point in the body frame), its tangent Jacobian
  // derived by hand: df/ddp = -R^T, df/ddtheta = [f]x.
  std::mt19937 rng(11);
  const PoseManifold manifold;
  const Eigen::Vector3d a(0.4, -1.2, 2.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix<double, 7, 1> x = randomPose(rng);
    const Eigen::Quaterniond q(x[6], x[3], x[4], x[5]);
    const Eigen::Vector3d f = q.conjugate() * (a - x.head<3>());
    Eigen::Matrix<double, 3, 6> J_tangent;
    J_tangent.leftCols<3>() = -q.conjugate().toRotationMatrix();
    J_tangent.rightCols<3>() << 0, -f.z(), f.y(), f.z(), 0, -f.x(), -f.y(), f.x(), 0;
    Eigen::Matrix<double, 3, 7, Eigen::RowMajor> J_ambient;
    ambientJacobian<3>(J_tangent, x.data(), J_ambient.data());
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus_jacobian;
    manifold.PlusJacobian(x.data(), plus_jacobian.data());
    EXPECT_LT((J_ambient * plus_jacobian - J_tangent).cwiseAbs().maxCoeff(), 1e-12);
    // And the tangent Jacobian is the derivative along Plus.
    const auto along_plus = [&](const Eigen::VectorXd& delta) {
      Eigen::Matrix<double, 7, 1> y;
      manifold.Plus(x.data(), delta.data(), y.data());
      const Eigen::Quaterniond qy(y[6], y[3], y[4], y[5]);
      return Eigen::VectorXd(qy.conjugate() * (a - y.head<3>()));
    };
    EXPECT_TRUE(vins_test::jacobianMatches("f(x ⊕ delta)", J_tangent, along_plus,
                                           Eigen::VectorXd::Zero(6), 1e-7));
  }
}

}  // namespace
}  // namespace vins::estimator
