#pragma once
/// @file
/// @brief PINHOLE: perspective projection with radial-tangential distortion (camodocal layout).

#include <string>

#include "vins/camera_models/camera.h"
#include "vins/camera_models/radtan_distortion.h"

namespace vins::camera_models {

/// @brief Intrinsics of a PinholeCamera, as in the YAML blocks `distortion_parameters` and
/// `projection_parameters`.
struct PinholeParams {
  std::string camera_name = "camera";
  int image_width = 0;
  int image_height = 0;
  double k1 = 0.0;  ///< radial, r^2
  double k2 = 0.0;  ///< radial, r^4
  double p1 = 0.0;  ///< tangential
  double p2 = 0.0;  ///< tangential
  double fx = 0.0;  ///< focal length [px]
  double fy = 0.0;  ///< focal length [px]
  double cx = 0.0;  ///< principal point [px]
  double cy = 0.0;  ///< principal point [px]
};

/// @brief Pinhole camera with radial-tangential distortion:
/// m = (x/z, y/z), m_d = distortRadTan(m), u = fx m_d.x + cx, v = fy m_d.y + cy.
///
/// Equal to cv::projectPoints with distCoeffs (k1, k2, p1, p2) (k3 = 0). Defined for z > 0.
class PinholeCamera final : public Camera {
 public:
  /// @brief Throws std::invalid_argument on a non-positive size or focal length or a non-finite
  /// parameter.
  explicit PinholeCamera(const PinholeParams& params);

  /// @brief The parameters the camera was built from.
  const PinholeParams& params() const { return params_; }
  /// @brief The distortion block as the shared radtan coefficients.
  const RadTanCoefficients& distortion() const { return distortion_; }

  ModelType modelType() const override { return ModelType::kPinhole; }
  Eigen::Vector3d liftSphere(const Eigen::Vector2d& p_px) const override;
  /// @brief (x, y, 1): the undistorted normalized coordinates of @p p_px (undistortRadTan()). Where
  /// the undistortion has no physical solution (far outside the image of a strongly distorted
  /// lens) the last Newton iterate is returned; tryLiftSphere() reports that case.
  Eigen::Vector3d liftProjective(const Eigen::Vector2d& p_px) const override;
  Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c) const override;
  Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c,
                               Eigen::Matrix<double, 2, 3>* J_px_P) const override;
  std::optional<Eigen::Vector3d> tryLiftSphere(const Eigen::Vector2d& p_px) const override;
  /// @brief z > 0 and (x/z)^2 + (y/z)^2 within radTanMonotonicRadiusSquared() (where the radial
  /// distortion has not folded over).
  bool isProjectable(const Eigen::Vector3d& P_c) const override;

  /// @brief {k1, k2, p1, p2, fx, fy, cx, cy}.
  std::vector<double> parameters() const override;
  void writeYaml(const std::string& path) const override;
  std::string toString() const override;

 private:
  PinholeParams params_;
  RadTanCoefficients distortion_;
  double max_radius2_;  ///< radTanMonotonicRadiusSquared(distortion_)
};

/// @brief EuRoC MAV cam0 (MT9M034, 752x480), from the dataset's cam0/sensor.yaml: the camera of
/// the shipped euroc_config.yaml, of the generated sequences and of the tests.
PinholeParams eurocCam0Params();

}  // namespace vins::camera_models
