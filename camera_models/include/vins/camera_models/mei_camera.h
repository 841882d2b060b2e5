#pragma once
/// @file
/// @brief MEI: the unified omnidirectional model (Mei and Rives 2007) with radial-tangential
/// distortion, camodocal layout.

#include <string>

#include "vins/camera_models/camera.h"
#include "vins/camera_models/radtan_distortion.h"

namespace vins::camera_models {

/// @brief Intrinsics of a MeiCamera, as in the YAML blocks `mirror_parameters`,
/// `distortion_parameters` and `projection_parameters`.
struct MeiParams {
  std::string camera_name = "camera";
  int image_width = 0;
  int image_height = 0;
  double xi = 0.0;      ///< mirror parameter (>= 0; 0 is a pinhole)
  double k1 = 0.0;      ///< radial, r^2
  double k2 = 0.0;      ///< radial, r^4
  double p1 = 0.0;      ///< tangential
  double p2 = 0.0;      ///< tangential
  double gamma1 = 0.0;  ///< generalized focal length along u [px]
  double gamma2 = 0.0;  ///< generalized focal length along v [px]
  double u0 = 0.0;      ///< principal point [px]
  double v0 = 0.0;      ///< principal point [px]
};

/// @brief Unified omnidirectional camera: X_s = P / |P|, m = (X_s.x, X_s.y) / (X_s.z + xi),
/// m_d = distortRadTan(m), u = gamma1 m_d.x + u0, v = gamma2 m_d.y + v0.
///
/// Equal to cv::omnidir::projectPoints with K = [gamma1 0 u0; 0 gamma2 v0; 0 0 1] and
/// D = (k1, k2, p1, p2). Defined where X_s.z + xi > 0; invertible where in addition
/// X_s.z > -1/xi (for xi > 1 the sphere folds over at X_s.z = -1/xi, the rim of the image circle).
class MeiCamera final : public Camera {
 public:
  /// @brief Throws std::invalid_argument on a non-positive size or focal length, xi < 0 or a
  /// non-finite parameter.
  explicit MeiCamera(const MeiParams& params);

  /// @brief The parameters the camera was built from.
  const MeiParams& params() const { return params_; }
  /// @brief The distortion block as the shared radtan coefficients.
  const RadTanCoefficients& distortion() const { return distortion_; }

  ModelType modelType() const override { return ModelType::kMei; }
  Eigen::Vector3d liftSphere(const Eigen::Vector2d& p_px) const override;
  /// @brief The unit ray (same as liftSphere(): with xi >= 1 the model reaches behind the camera).
  Eigen::Vector3d liftProjective(const Eigen::Vector2d& p_px) const override;
  Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c) const override;
  Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c,
                               Eigen::Matrix<double, 2, 3>* J_px_P) const override;
  std::optional<Eigen::Vector3d> tryLiftSphere(const Eigen::Vector2d& p_px) const override;
  /// @brief X_s.z + xi > 0, X_s.z > -1/xi, and |m|^2 within radTanMonotonicRadiusSquared().
  bool isProjectable(const Eigen::Vector3d& P_c) const override;

  /// @brief {xi, k1, k2, p1, p2, gamma1, gamma2, u0, v0}.
  std::vector<double> parameters() const override;
  void writeYaml(const std::string& path) const override;
  std::string toString() const override;

 private:
  /// Lifts and reports whether the pixel was inside the invertible region.
  Eigen::Vector3d lift(const Eigen::Vector2d& p_px, bool* valid) const;

  MeiParams params_;
  RadTanCoefficients distortion_;
  double max_radius2_;  ///< radTanMonotonicRadiusSquared(distortion_)
};

}  // namespace vins::camera_models
