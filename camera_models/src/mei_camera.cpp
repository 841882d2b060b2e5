#include "vins/camera_models/mei_camera.h"

#include <algorithm>
#include <cmath>

#include "camera_internal.h"

namespace vins::camera_models {

MeiCamera::MeiCamera(const MeiParams& params)
    : Camera(params.camera_name, params.image_width, params.image_height),
      params_(params),
      distortion_{params.k1, params.k2, params.p1, params.p2},
      max_radius2_(radTanMonotonicRadiusSquared(distortion_)) {
  internal::requireValid("MEI", params.image_width, params.image_height,
                         {{"xi", params.xi},
                          {"k1", params.k1},
                          {"k2", params.k2},
                          {"p1", params.p1},
                          {"p2", params.p2},
                          {"gamma1", params.gamma1},
                          {"gamma2", params.gamma2},
                          {"u0", params.u0},
                          {"v0", params.v0}});
  if (params.xi < 0.0) {
    throw std::invalid_argument("MEI: parameter xi must be >= 0, got " + std::to_string(params.xi));
  }
  internal::requirePositive("MEI", {"gamma1", params.gamma1});
  internal::requirePositive("MEI", {"gamma2", params.gamma2});
}

Eigen::Vector3d MeiCamera::lift(const Eigen::Vector2d& p_px, bool* valid) const {
  const Eigen::Vector2d m_d((p_px.x() - params_.u0) / params_.gamma1,
                            (p_px.y() - params_.v0) / params_.gamma2);
  const RadTanUndistortion undistorted = undistortRadTan(distortion_, m_d);
  const Eigen::Vector2d& m = undistorted.m_u;
  // Inverse of m = (X_s.x, X_s.y) / (X_s.z + xi) on the unit sphere: X_s = (lambda m, lambda - xi)
  // with lambda (1 + r^2) = xi + sqrt(1 + (1 - xi^2) r^2), the root on the invertible side
  // (X_s.z >= -1/xi). A negative discriminant (outside the image circle when xi > 1) is clamped
  // to the rim of the circle.
  const double xi = params_.xi;
  const double r2 = m.squaredNorm();
  const double discriminant = 1.0 + (1.0 - xi * xi) * r2;
  *valid = undistorted.converged && discriminant >= 0.0;
  const double lambda = (xi + std::sqrt(std::max(discriminant, 0.0))) / (1.0 + r2);
  const Eigen::Vector3d X_s(lambda * m.x(), lambda * m.y(), lambda - xi);
  // X_s is unit by construction when the discriminant is >= 0; normalize to remove rounding and to
  // keep the clamped ray unit.
  return X_s.normalized();
}

Eigen::Vector3d MeiCamera::liftSphere(const Eigen::Vector2d& p_px) const {
  bool valid = false;
  return lift(p_px, &valid);
}

Eigen::Vector3d MeiCamera::liftProjective(const Eigen::Vector2d& p_px) const {
  return liftSphere(p_px);
}

std::optional<Eigen::Vector3d> MeiCamera::tryLiftSphere(const Eigen::Vector2d& p_px) const {
  bool valid = false;
  const Eigen::Vector3d ray = lift(p_px, &valid);
  if (!valid) return std::nullopt;
  return ray;
}

bool MeiCamera::isProjectable(const Eigen::Vector3d& P_c) const {
  const double norm = P_c.norm();
  if (!(norm > 0.0)) return false;
  const double zs = P_c.z() / norm;
  const double w = zs + params_.xi;
  if (!(w > 0.0)) return false;
  if (params_.xi > 1.0 && !(zs * params_.xi > -1.0)) return false;
  // |m|^2 = (1 - zs^2) / w^2.
  return (1.0 - zs * zs) <= max_radius2_ * w * w;
}

Eigen::Vector2d MeiCamera::spaceToPlane(const Eigen::Vector3d& P_c) const {
  return spaceToPlane(P_c, nullptr);
}

Eigen::Vector2d MeiCamera::spaceToPlane(const Eigen::Vector3d& P_c,
                                        Eigen::Matrix<double, 2, 3>* J_px_P) const {
  // m = (x, y) / w with w = z + xi |P| (the same as X_s.xy / (X_s.z + xi), scaled by |P|).
  const double norm = P_c.norm();
  const double w = P_c.z() + params_.xi * norm;
  const double inv_w = 1.0 / w;
  const Eigen::Vector2d m(P_c.x() * inv_w, P_c.y() * inv_w);
  Eigen::Matrix2d J_md_m;
  const Eigen::Vector2d m_d = distortRadTan(distortion_, m, J_px_P ? &J_md_m : nullptr);
  if (J_px_P != nullptr) {
    // d w / d P = xi P^T / |P| + (0, 0, 1);  d m / d P = ([I_2 0] - m dw/dP) / w.
    Eigen::RowVector3d dw_dP = (params_.xi / norm) * P_c.transpose();
    dw_dP(2) += 1.0;
    Eigen::Matrix<double, 2, 3> J_m_P = -m * dw_dP;
    J_m_P(0, 0) += 1.0;
    J_m_P(1, 1) += 1.0;
    J_m_P *= inv_w;
    *J_px_P = Eigen::Vector2d(params_.gamma1, params_.gamma2).asDiagonal() * (J_md_m * J_m_P);
  }
  return Eigen::Vector2d(params_.gamma1 * m_d.x() + params_.u0,
                         params_.gamma2 * m_d.y() + params_.v0);
}

std::vector<double> MeiCamera::parameters() const {
  return {params_.xi,     params_.k1,     params_.k2, params_.p1, params_.p2,
          params_.gamma1, params_.gamma2, params_.u0, params_.v0};
}

void MeiCamera::writeYaml(const std::string& path) const {
  cv::FileStorage fs = internal::openYamlForWrite(path, modelTypeName(modelType()), cameraName(),
                                                  imageWidth(), imageHeight());
  internal::writeBlock(fs, "mirror_parameters", {{"xi", params_.xi}});
  internal::writeBlock(
      fs, "distortion_parameters",
      {{"k1", params_.k1}, {"k2", params_.k2}, {"p1", params_.p1}, {"p2", params_.p2}});
  internal::writeBlock(fs, "projection_parameters",
                       {{"gamma1", params_.gamma1},
                        {"gamma2", params_.gamma2},
                        {"u0", params_.u0},
                        {"v0", params_.v0}});
  fs.release();
}

std::string MeiCamera::toString() const {
  return internal::describe(modelTypeName(modelType()), cameraName(), imageWidth(), imageHeight(),
                            {{"xi", params_.xi},
                             {"k1", params_.k1},
                             {"k2", params_.k2},
                             {"p1", params_.p1},
                             {"p2", params_.p2},
                             {"gamma1", params_.gamma1},
                             {"gamma2", params_.gamma2},
                             {"u0", params_.u0},
                             {"v0", params_.v0}});
}

}  // namespace vins::camera_models
