#include "vins/camera_models/pinhole_camera.h"

#include "camera_internal.h"

namespace vins::camera_models {

PinholeCamera::PinholeCamera(const PinholeParams& params)
    : Camera(params.camera_name, params.image_width, params.image_height),
      params_(params),
      distortion_{params.k1, params.k2, params.p1, params.p2},
      max_radius2_(radTanMonotonicRadiusSquared(distortion_)) {
  internal::requireValid("PINHOLE", params.image_width, params.image_height,
                         {{"k1", params.k1},
                          {"k2", params.k2},
                          {"p1", params.p1},
                          {"p2", params.p2},
                          {"fx", params.fx},
                          {"fy", params.fy},
                          {"cx", params.cx},
                          {"cy", params.cy}});
  internal::requirePositive("PINHOLE", {"fx", params.fx});
  internal::requirePositive("PINHOLE", {"fy", params.fy});
}

Eigen::Vector3d PinholeCamera::liftProjective(const Eigen::Vector2d& p_px) const {
  const Eigen::Vector2d m_d((p_px.x() - params_.cx) / params_.fx,
                            (p_px.y() - params_.cy) / params_.fy);
  const Eigen::Vector2d m_u = undistortRadTan(distortion_, m_d).m_u;
  return Eigen::Vector3d(m_u.x(), m_u.y(), 1.0);
}

Eigen::Vector3d PinholeCamera::liftSphere(const Eigen::Vector2d& p_px) const {
  return liftProjective(p_px).normalized();
}

std::optional<Eigen::Vector3d> PinholeCamera::tryLiftSphere(const Eigen::Vector2d& p_px) const {
  const Eigen::Vector2d m_d((p_px.x() - params_.cx) / params_.fx,
                            (p_px.y() - params_.cy) / params_.fy);
  const RadTanUndistortion result = undistortRadTan(distortion_, m_d);
  if (!result.converged) return std::nullopt;
  return Eigen::Vector3d(result.m_u.x(), result.m_u.y(), 1.0).normalized();
}

bool PinholeCamera::isProjectable(const Eigen::Vector3d& P_c) const {
  if (!(P_c.z() > 0.0)) return false;
  return P_c.head<2>().squaredNorm() <= max_radius2_ * P_c.z() * P_c.z();
}

Eigen::Vector2d PinholeCamera::spaceToPlane(const Eigen::Vector3d& P_c) const {
  return spaceToPlane(P_c, nullptr);
}

Eigen::Vector2d PinholeCamera::spaceToPlane(const Eigen::Vector3d& P_c,
                                            Eigen::Matrix<double, 2, 3>* J_px_P) const {
  const double inv_z = 1.0 / P_c.z();
  const Eigen::Vector2d m_u(P_c.x() * inv_z, P_c.y() * inv_z);
  Eigen::Matrix2d J_md_mu;
  const Eigen::Vector2d m_d = distortRadTan(distortion_, m_u, J_px_P ? &J_md_mu : nullptr);
  if (J_px_P != nullptr) {
    // d m_u / d P = [1/z 0 -x/z^2; 0 1/z -y/z^2]; d px / d m_d = diag(fx, fy).
    Eigen::Matrix<double, 2, 3> J_mu_P;
    J_mu_P << inv_z, 0.0, -m_u.x() * inv_z, 0.0, inv_z, -m_u.y() * inv_z;
    *J_px_P = Eigen::Vector2d(params_.fx, params_.fy).asDiagonal() * (J_md_mu * J_mu_P);
  }
  return Eigen::Vector2d(params_.fx * m_d.x() + params_.cx, params_.fy * m_d.y() + params_.cy);
}

std::vector<double> PinholeCamera::parameters() const {
  return {params_.k1, params_.k2, params_.p1, params_.p2,
          params_.fx, params_.fy, params_.cx, params_.cy};
}

void PinholeCamera::writeYaml(const std::string& path) const {
  cv::FileStorage fs = internal::openYamlForWrite(path, modelTypeName(modelType()), cameraName(),
                                                  imageWidth(), imageHeight());
  internal::writeBlock(
      fs, "distortion_parameters",
      {{"k1", params_.k1}, {"k2", params_.k2}, {"p1", params_.p1}, {"p2", params_.p2}});
  internal::writeBlock(
      fs, "projection_parameters",
      {{"fx", params_.fx}, {"fy", params_.fy}, {"cx", params_.cx}, {"cy", params_.cy}});
  fs.release();
}

std::string PinholeCamera::toString() const {
  return internal::describe(modelTypeName(modelType()), cameraName(), imageWidth(), imageHeight(),
                            {{"k1", params_.k1},
                             {"k2", params_.k2},
                             {"p1", params_.p1},
                             {"p2", params_.p2},
                             {"fx", params_.fx},
                             {"fy", params_.fy},
                             {"cx", params_.cx},
                             {"cy", params_.cy}});
}

PinholeParams eurocCam0Params() {
  PinholeParams p;
  p.camera_name = "cam0";
  p.image_width = 752;
  p.image_height = 480;
  p.k1 = -0.28340811;
  p.k2 = 0.07395907;
  p.p1 = 0.00019359;
  p.p2 = 1.76187114e-05;
  p.fx = 458.654;
  p.fy = 457.296;
  p.cx = 367.215;
  p.cy = 248.375;
  return p;
}

}  // namespace vins::camera_models
