#pragma once
/// @file
/// @brief The camera interface shared by the tracker, the estimator and the pose graph.
///
/// Conventions: pixels are (u, v) with (0, 0) at the centre of the top-left pixel; points are in
/// the camera frame (z forward, x right, y down). Parameters are read and written in the
/// camodocal YAML layout that VINS-Mono configs use.

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace vins {
class ConfigReader;
}

namespace vins::camera_models {

/// @brief The models VINS-Mono configs name in `model_type`.
enum class ModelType { kPinhole, kKannalaBrandt, kMei };

/// @brief "PINHOLE", "KANNALA_BRANDT" or "MEI".
std::string modelTypeName(ModelType type);
/// @brief The model a `model_type` value names (case-insensitive, as camodocal reads it), or
/// std::nullopt for an unknown name.
std::optional<ModelType> modelTypeFromName(const std::string& name);

/// @brief Abstract camera: pixel <-> ray mapping with the projection Jacobian.
class Camera {
 public:
  virtual ~Camera() = default;

  virtual ModelType modelType() const = 0;
  const std::string& cameraName() const { return camera_name_; }
  int imageWidth() const { return image_width_; }
  int imageHeight() const { return image_height_; }

  /// @brief Pixel -> unit-norm ray in the camera frame.
  virtual Eigen::Vector3d liftSphere(const Eigen::Vector2d& p_px) const = 0;
  /// @brief Pixel -> ray in the camera frame whose projection is @p p_px. For PINHOLE the ray has
  /// z = 1 (the undistorted normalized coordinates); the other models return a ray of any
  /// positive length (divide by z for normalized coordinates when z > 0).
  virtual Eigen::Vector3d liftProjective(const Eigen::Vector2d& p_px) const = 0;
  /// @brief Point in the camera frame -> pixel.
  virtual Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c) const = 0;
  /// @brief Point -> pixel, with the 2x3 Jacobian d(pixel)/d(P_c).
  virtual Eigen::Vector2d spaceToPlane(const Eigen::Vector3d& P_c,
                                       Eigen::Matrix<double, 2, 3>* J_px_P) const = 0;

  /// @brief Like liftSphere(), but std::nullopt when the model cannot invert @p p_px (outside the
  /// image circle of a MEI camera with xi > 1, beyond the monotonic range of a Kannala-Brandt
  /// polynomial, undistortion not converging). liftSphere() itself returns the clamped ray there.
  virtual std::optional<Eigen::Vector3d> tryLiftSphere(const Eigen::Vector2d& p_px) const {
    const Eigen::Vector3d ray = liftSphere(p_px);
    if (!ray.allFinite()) return std::nullopt;
    return ray;
  }
  /// @brief True when spaceToPlane() is defined at @p P_c and the model is invertible there
  /// (PINHOLE: z > 0; KANNALA_BRANDT: angle off the axis within the monotonic range of the
  /// polynomial; MEI: z + xi |P| > 0 and, for xi > 1, on the invertible side of the fold).
  virtual bool isProjectable(const Eigen::Vector3d& P_c) const { return P_c.z() > 0.0; }

  /// @brief The intrinsic parameters as a flat vector, in the model's documented order.
  virtual std::vector<double> parameters() const = 0;
  /// @brief Writes the parameters in the camodocal layout (model_type, camera_name, image_width,
  /// image_height and the model's blocks) to a new YAML file.
  virtual void writeYaml(const std::string& path) const = 0;
  /// @brief One line per parameter, for logs.
  virtual std::string toString() const = 0;

 protected:
  Camera(std::string camera_name, int image_width, int image_height)
      : camera_name_(std::move(camera_name)),
        image_width_(image_width),
        image_height_(image_height) {}

 private:
  std::string camera_name_;
  int image_width_;
  int image_height_;
};

using CameraPtr = std::shared_ptr<const Camera>;

/// @brief Builds the camera that @p reader's `model_type` names; throws vins::ConfigError with the
/// key on a missing, malformed or out-of-range parameter or an unknown model.
CameraPtr cameraFromConfig(const ConfigReader& reader);
/// @brief Same, opening @p path.
CameraPtr cameraFromYaml(const std::string& path);

}  // namespace vins::camera_models
