#pragma once
/// @file
/// @brief KANNALA_BRANDT: the generic (equidistant-based) fisheye model, camodocal's
/// "EquidistantCamera" layout.

#include <string>

#include "vins/camera_models/camera.h"

namespace vins::camera_models {

/// @brief Intrinsics of a KannalaBrandtCamera, as in the YAML block `projection_parameters`.
struct KannalaBrandtParams {
  std::string camera_name = "camera";
  int image_width = 0;
  int image_height = 0;
  double k2 = 0.0;  ///< coefficient of theta^3
  double k3 = 0.0;  ///< coefficient of theta^5
  double k4 = 0.0;  ///< coefficient of theta^7
  double k5 = 0.0;  ///< coefficient of theta^9
  double mu = 0.0;  ///< focal length along u [px/rad]
  double mv = 0.0;  ///< focal length along v [px/rad]
  double u0 = 0.0;  ///< principal point [px]
  double v0 = 0.0;  ///< principal point [px]
};

/// @brief Kannala-Brandt fisheye camera.
///
/// theta = atan2(sqrt(x^2 + y^2), z) is the angle off the optical axis and phi the azimuth of
/// (x, y); theta_d = theta + k2 theta^3 + k3 theta^5 + k4 theta^7 + k5 theta^9;
/// u = mu theta_d cos(phi) + u0, v = mv theta_d sin(phi) + v0. Equal to cv::fisheye::projectPoints
/// with D = (k2, k3, k4, k5) for z > 0, and defined here for every direction with theta < pi.
///
/// The model is invertible on [0, maxTheta()], where maxTheta() is the first zero of
/// d theta_d / d theta in (0, pi] (pi when the polynomial is monotonic on the whole range).
class KannalaBrandtCamera final : public Camera {
 public:
  /// @brief Throws std::invalid_argument on a non-positive size or focal length or a non-finite
  /// parameter.
  explicit KannalaBrandtCamera(const KannalaBrandtParams& params);

  /// @brief The parameters the camera was built from.
  const KannalaBrandtParams& params() const { return params_; }
  /// @brief The largest angle off the axis [rad] up to which theta_d(theta) is increasing.
  double maxTheta() const { return max_theta_rad_; }
  /// @brief theta_d(maxTheta()): the largest distorted radius [rad] that can be lifted.
  double maxDistortedRadius() const { return max_theta_d_; }

  /// @brief theta_d(theta); fills @p dthetad_dtheta when not null.
  double distortTheta(double theta_rad, double* dthetad_dtheta = nullptr) const;
  /// @brief The theta in [0, maxTheta()] with theta_d(theta) = @p theta_d (Newton, safeguarded by
  /// bisection). Returns false, and maxTheta() in @p theta_rad, when
  /// theta_d > maxDistortedRadius().
  bool undistortTheta(double theta_d, double* theta_rad) const;

  ModelType modelType() const override { return ModelType::kKannalaBrandt; }
  Eigen::Vector3d liftSphere(const Eigen::Vector2d& p_px) const override;
  /// @brief The unit ray (same as liftSphere(): the model reaches behind the camera, so there is
  /// no z = 1 plane to return).
  Eigen::Vector3d liftProjective(const Eigen::Vector2d& p_px) const override;
  Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c) const override;
  /// @brief On the optical axis (x = y = 0, z > 0) the Jacobian is the limit diag(mu, mv) / z in
  /// the first two columns and zero in the third. Directly behind (x = y = 0, z <= 0) the
  /// projection is not defined: the pixel for phi = 0 is returned and the Jacobian is NaN.
  Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c,
                               Eigen::Matrix<double, 2, 3>* J_px_P) const override;
  std::optional<Eigen::Vector3d> tryLiftSphere(const Eigen::Vector2d& p_px) const override;
  /// @brief theta(P_c) <= maxTheta() and P_c not the origin.
  bool isProjectable(const Eigen::Vector3d& P_c) const override;

  /// @brief {k2, k3, k4, k5, mu, mv, u0, v0}.
  std::vector<double> parameters() const override;
  void writeYaml(const std::string& path) const override;
  std::string toString() const override;

 private:
  /// Lifts and reports whether theta was within the invertible range.
  Eigen::Vector3d lift(const Eigen::Vector2d& p_px, bool* valid) const;

  KannalaBrandtParams params_;
  double max_theta_rad_ = 0.0;
  double max_theta_d_ = 0.0;
};

}  // namespace vins::camera_models
