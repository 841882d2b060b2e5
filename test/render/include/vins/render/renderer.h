#pragma once
/// @file
/// @brief Ray-casting image renderer of the synthetic hall: supersampled, mip-mapped, optional
/// sensor noise, gain and rolling shutter; ground-truth depth and point visibility.
///
/// Usage:
/// @code
///   auto scene = std::make_shared<vins::render::Scene>(vins::render::SceneParams{});  // seed 1
///   vins::render::Renderer renderer(scene, camera);        // camera: camera_models::CameraPtr
///   const Eigen::Isometry3d T_w_c = T_w_b * T_b_c;
///   cv::Mat depth;                                         // CV_32FC1, z in the camera frame
///   cv::Mat img = renderer.render(T_w_c, frame_options, &depth);             // mono8
///   cv::Mat rs = renderer.renderRollingShutter(pose_at, t_s, 0.03, frame_options);
///   vins::render::PointProjection p = renderer.projectPoint(T_w_c, X_w);     // px + visibility
/// @endcode

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "vins/camera_models/camera.h"
#include "vins/render/scene.h"

namespace vins::render {

/// @brief Camera pose in the world at a time [s]: T_w_c maps camera-frame points to the world.
using PoseFunction = std::function<Eigen::Isometry3d(double t_s)>;

/// @brief What the depth map holds.
enum class DepthKind {
  kZ,      ///< z of the hit point in the camera frame [m]
  kRange,  ///< distance from the camera centre to the hit point along the ray [m]
};

/// @brief Fixed settings of a Renderer (the lifted rays are cached for them).
struct RendererOptions {
  int supersampling = 2;     ///< N: N x N samples per pixel, box filtered
  bool use_mipmaps = true;   ///< false: always the finest texture level (aliases far away)
  /// Render rows with cv::parallel_for_. The output is bit-identical either way (every pixel and
  /// its noise are computed independently of the row split).
  bool parallel = false;
};

/// @brief Per-frame settings.
struct FrameOptions {
  double gain = 1.0;          ///< exposure x gain factor applied to the radiance
  double noise_sigma = 0.0;   ///< Gaussian sensor noise [grey levels], added after the gain
  uint64_t noise_seed = 0;    ///< seed of the noise (use e.g. the frame index)
  DepthKind depth_kind = DepthKind::kZ;
};

/// @brief Where a world point shows in an image and whether it can be seen.
enum class Visibility {
  kVisible,    ///< projects into the image and nothing lies between it and the camera
  kOccluded,   ///< projects into the image but a surface is in front
  kOutOfView,  ///< not projectable by the model or outside the image
};

/// @brief Result of Renderer::projectPoint().
struct PointProjection {
  Visibility visibility = Visibility::kOutOfView;
  Eigen::Vector2d px = Eigen::Vector2d::Zero();  ///< valid unless visibility is kOutOfView
  double t_s = 0.0;  ///< exposure time of the point (projectPointRollingShutter), else 0
};

/// @brief Renders mono8 images of a Scene through a camera model.
///
/// A pixel (u, v) (camera convention: (0, 0) is the centre of the top-left pixel) is the mean of
/// N x N samples at (u + (i + 0.5)/N - 0.5, v + (j + 0.5)/N - 0.5); each sample's ray is
/// Camera::liftSphere() of its position, cached at construction. Texture level from the ray
/// footprint: range x (angle between neighbouring pixel rays / N) / sqrt(cos incidence) (the
/// geometric mean of the footprint's two axes). Output value: round(gain x radiance + noise),
/// saturated to [0, 255]; samples whose ray hits nothing are mid grey (128), samples the model
/// cannot lift are black.
///
/// Rolling shutter: row r is exposed at t_frame + tr (r - rows/2) / rows, so the middle row is
/// at the frame stamp (VINS-Mono's convention for td/tr), and every sample of the row uses the
/// pose at that time.
class Renderer {
 public:
  /// @brief Throws std::invalid_argument on a null scene or camera or supersampling < 1.
  Renderer(std::shared_ptr<const Scene> scene, camera_models::CameraPtr camera,
           const RendererOptions& options = {});

  /// @brief Global-shutter frame at pose @p T_w_c. Fills @p depth (CV_32FC1, NaN where the
  /// centre ray hits nothing) when not null; depth is taken along each pixel's centre ray.
  cv::Mat render(const Eigen::Isometry3d& T_w_c, const FrameOptions& frame = {},
                 cv::Mat* depth = nullptr) const;
  /// @brief Rolling-shutter frame stamped @p t_frame_s with readout time @p readout_s (tr).
  cv::Mat renderRollingShutter(const PoseFunction& T_w_c_at, double t_frame_s, double readout_s,
                               const FrameOptions& frame = {}, cv::Mat* depth = nullptr) const;

  /// @brief Exposure time of row @p row: t_frame + tr (row - rows/2) / rows. @p row may be
  /// fractional.
  double rowTime(double t_frame_s, double readout_s, double row) const;

  /// @brief Projects @p X_w with camera pose @p T_w_c and tests it against the scene.
  PointProjection projectPoint(const Eigen::Isometry3d& T_w_c, const Eigen::Vector3d& X_w) const;
  /// @brief Same with rolling shutter: solves v = proj(T(t(v)), X).v by fixed-point iteration
  /// (converges while the image speed times tr / rows is below one pixel per row), t(v) the
  /// continuous rowTime(). The visibility test uses the pose at that time.
  PointProjection projectPointRollingShutter(const PoseFunction& T_w_c_at, double t_frame_s,
                                             double readout_s, const Eigen::Vector3d& X_w) const;

  const camera_models::Camera& camera() const { return *camera_; }
  const Scene& scene() const { return *scene_; }
  const RendererOptions& options() const { return options_; }

 private:
  struct RowPose {
    Eigen::Matrix3d R_w_c;
    Eigen::Vector3d p_w_c;
  };
  cv::Mat renderRows(const std::vector<RowPose>& poses, const FrameOptions& frame,
                     cv::Mat* depth) const;
  void renderRow(int row, const RowPose& pose, const FrameOptions& frame, uint8_t* out,
                 float* depth_row) const;
  PointProjection classify(const Eigen::Isometry3d& T_w_c, const Eigen::Vector3d& X_w,
                           Eigen::Vector2d* px, bool* projectable) const;

  std::shared_ptr<const Scene> scene_;
  camera_models::CameraPtr camera_;
  RendererOptions options_;
  int width_ = 0, height_ = 0;
  /// Sample rays, unit (zero where the model cannot lift), pixel-major: pixel (u, v) owns
  /// N^2 consecutive entries.
  std::vector<Eigen::Vector3f> sample_rays_c_;
  std::vector<Eigen::Vector3f> centre_rays_c_;  ///< one per pixel, for depth
  std::vector<float> sample_angle_rad_;          ///< per pixel: ray spacing / N
};

}  // namespace vins::render
