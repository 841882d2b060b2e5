#pragma once
/// @file
/// @brief Cameras, poses and image measurements shared by the renderer tests.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>

#include <opencv2/core.hpp>

#include "vins/camera_models/kannala_brandt_camera.h"
#include "vins/camera_models/pinhole_camera.h"

namespace vins_render_test {

/// @brief EuRoC MAV cam0 (pinhole radial-tangential), from the dataset's sensor.yaml.
inline std::shared_ptr<const vins::camera_models::Camera> eurocCam0() {
  vins::camera_models::PinholeParams p = vins::camera_models::eurocCam0Params();
  return std::make_shared<vins::camera_models::PinholeCamera>(p);
}

/// @brief A Kannala-Brandt fisheye on the same 752x480 sensor (about 75 degrees off the axis at
/// the image corners).
inline std::shared_ptr<const vins::camera_models::Camera> fisheyeCam() {
  vins::camera_models::KannalaBrandtParams p;
  p.camera_name = "fisheye";
  p.image_width = 752;
  p.image_height = 480;
  p.k2 = -0.02;
  p.k3 = 0.003;
  p.k4 = -0.0004;
  p.k5 = 0.00002;
  p.mu = 340.0;
  p.mv = 339.2;
  p.u0 = 378.4;
  p.v0 = 236.9;
  return std::make_shared<vins::camera_models::KannalaBrandtCamera>(p);
}

/// @brief EuRoC cam0 T_BS: the camera pose in the body (IMU) frame.
inline Eigen::Isometry3d eurocT_b_c() {
  Eigen::Matrix3d R;
  R << 0.0148655429818, -0.999880929698, 0.00414029679422,  //
      0.999557249008, 0.0149672133247, 0.025715529948,      //
      -0.0257744366974, 0.00375618835797, 0.999660727178;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949);
  return T;
}

/// @brief Camera orientation looking along yaw @p yaw_rad (about world z, 0 = +x), pitched down
/// by @p pitch_rad: camera z forward, x right, y down.
inline Eigen::Matrix3d lookRotation(double yaw_rad, double pitch_rad) {
  Eigen::Matrix3d R_level;  // camera z -> world x, camera x -> world -y, camera y -> world -z
  R_level << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).matrix() * R_level *
         Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitX()).matrix();
}

inline Eigen::Isometry3d lookPose(const Eigen::Vector3d& p_w, double yaw_rad, double pitch_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = lookRotation(yaw_rad, pitch_rad);
  T.translation() = p_w;
  return T;
}

/// @brief Body pose whose EuRoC camera looks along (yaw, pitch), camera centre at @p p_w_c.
/// Returns T_w_b; the camera pose is T_w_b * eurocT_b_c().
inline Eigen::Isometry3d eurocBodyPoseLooking(const Eigen::Vector3d& p_w_c, double yaw_rad,
                                              double pitch_rad) {
  const Eigen::Isometry3d T_b_c = eurocT_b_c();
  const Eigen::Isometry3d T_w_c = lookPose(p_w_c, yaw_rad, pitch_rad);
  return T_w_c * T_b_c.inverse();
}

/// @brief Darkness-weighted centroid (weight max(0, white - I)) of the pixels within @p radius_px
/// of @p guess; std::nullopt when the window leaves the image or holds no dark pixel.
inline std::optional<Eigen::Vector2d> darkCentroid(const cv::Mat& img, const Eigen::Vector2d& guess,
                                                   double radius_px, double white = 255.0) {
  const int u0 = static_cast<int>(std::floor(guess.x() - radius_px));
  const int u1 = static_cast<int>(std::ceil(guess.x() + radius_px));
  const int v0 = static_cast<int>(std::floor(guess.y() - radius_px));
  const int v1 = static_cast<int>(std::ceil(guess.y() + radius_px));
  if (u0 < 0 || v0 < 0 || u1 >= img.cols || v1 >= img.rows) return std::nullopt;
  double sw = 0.0, su = 0.0, sv = 0.0;
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      if ((Eigen::Vector2d(u, v) - guess).norm() > radius_px) continue;
      const double w = std::max(0.0, white - img.at<uint8_t>(v, u));
      sw += w;
      su += w * u;
      sv += w * v;
    }
  }
  if (sw <= 0.0) return std::nullopt;
  return Eigen::Vector2d(su / sw, sv / sw);
}

}  // namespace vins_render_test
