#include "vins/camera_models/kannala_brandt_camera.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "camera_internal.h"

namespace vins::camera_models {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

KannalaBrandtCamera::KannalaBrandtCamera(const KannalaBrandtParams& params)
    : Camera(params.camera_name, params.image_width, params.image_height), params_(params) {
  internal::requireValid("KANNALA_BRANDT", params.image_width, params.image_height,
                         {{"k2", params.k2},
                          {"k3", params.k3},
                          {"k4", params.k4},
                          {"k5", params.k5},
                          {"mu", params.mu},
                          {"mv", params.mv},
                          {"u0", params.u0},
                          {"v0", params.v0}});
  internal::requirePositive("KANNALA_BRANDT", {"mu", params.mu});
  internal::requirePositive("KANNALA_BRANDT", {"mv", params.mv});

  // maxTheta: the first zero of theta_d'(theta) on (0, pi]. theta_d'(0) = 1 > 0; scan in small
  // steps for a sign change, then bisect it to machine precision.
  auto derivative = [this](double theta) {
    double d = 0.0;
    distortTheta(theta, &d);
    return d;
  };
  constexpr int kScanSteps = 4096;
  max_theta_rad_ = kPi;
  double prev = 0.0;
  for (int i = 1; i <= kScanSteps; ++i) {
    const double theta = kPi * i / kScanSteps;
    if (!(derivative(theta) > 0.0)) {
      double lo = prev;
      double hi = theta;
      for (int it = 0; it < 200 && hi - lo > 0.0; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        (derivative(mid) > 0.0 ? lo : hi) = mid;
      }
      max_theta_rad_ = lo;
      break;
    }
    prev = theta;
  }
  max_theta_d_ = distortTheta(max_theta_rad_);
}

double KannalaBrandtCamera::distortTheta(double theta, double* dthetad_dtheta) const {
  const double t2 = theta * theta;
  // Horner in theta^2: theta_d = theta (1 + t2 (k2 + t2 (k3 + t2 (k4 + t2 k5)))).
  const double poly =
      1.0 + t2 * (params_.k2 + t2 * (params_.k3 + t2 * (params_.k4 + t2 * params_.k5)));
  if (dthetad_dtheta != nullptr) {
    *dthetad_dtheta =
        1.0 + t2 * (3.0 * params_.k2 +
                    t2 * (5.0 * params_.k3 + t2 * (7.0 * params_.k4 + t2 * 9.0 * params_.k5)));
  }
  return theta * poly;
}

bool KannalaBrandtCamera::undistortTheta(double theta_d, double* theta_rad) const {
  if (!(theta_d <= max_theta_d_)) {
    *theta_rad = max_theta_rad_;
    return false;
  }
  if (theta_d <= 0.0) {
    *theta_rad = 0.0;
    return theta_d == 0.0;
  }
  // theta_d(theta) - theta_d is increasing on [0, maxTheta]: keep a bracket [lo, hi] around the
  // root and fall back to bisection whenever the Newton step leaves it.
  double lo = 0.0;
  double hi = max_theta_rad_;
  double theta = std::min(theta_d, max_theta_rad_);
  for (int it = 0; it < 100; ++it) {
    double d = 0.0;
    const double f = distortTheta(theta, &d) - theta_d;
    if (f == 0.0) break;
    (f < 0.0 ? lo : hi) = theta;
    double next = theta - f / d;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const double step = std::abs(next - theta);
    theta = next;
    if (step < 1e-15 * std::max(1.0, theta) || hi - lo < 1e-300) break;
  }
  *theta_rad = theta;
  return true;
}

Eigen::Vector3d KannalaBrandtCamera::lift(const Eigen::Vector2d& p_px, bool* valid) const {
  const double mx = (p_px.x() - params_.u0) / params_.mu;
  const double my = (p_px.y() - params_.v0) / params_.mv;
  const double theta_d = std::hypot(mx, my);
  double theta = 0.0;
  *valid = undistortTheta(theta_d, &theta) && std::isfinite(theta_d);
  if (theta_d == 0.0) return Eigen::Vector3d(0.0, 0.0, 1.0);
  const double sin_theta = std::sin(theta);
  return Eigen::Vector3d(sin_theta * mx / theta_d, sin_theta * my / theta_d, std::cos(theta));
}

Eigen::Vector3d KannalaBrandtCamera::liftSphere(const Eigen::Vector2d& p_px) const {
  bool valid = false;
  return lift(p_px, &valid);
}

Eigen::Vector3d KannalaBrandtCamera::liftProjective(const Eigen::Vector2d& p_px) const {
  return liftSphere(p_px);
}

std::optional<Eigen::Vector3d> KannalaBrandtCamera::tryLiftSphere(
    const Eigen::Vector2d& p_px) const {
  bool valid = false;
  const Eigen::Vector3d ray = lift(p_px, &valid);
  if (!valid) return std::nullopt;
  return ray;
}

bool KannalaBrandtCamera::isProjectable(const Eigen::Vector3d& P_c) const {
  const double rho = std::hypot(P_c.x(), P_c.y());
  if (rho == 0.0) return P_c.z() > 0.0;
  return std::atan2(rho, P_c.z()) <= max_theta_rad_;
}

Eigen::Vector2d KannalaBrandtCamera::spaceToPlane(const Eigen::Vector3d& P_c) const {
  return spaceToPlane(P_c, nullptr);
}

Eigen::Vector2d KannalaBrandtCamera::spaceToPlane(const Eigen::Vector3d& P_c,
                                                  Eigen::Matrix<double, 2, 3>* J_px_P) const {
  const double x = P_c.x();
  const double y = P_c.y();
  const double z = P_c.z();
  const double rho = std::hypot(x, y);
  if (rho == 0.0) {
    if (z > 0.0) {
      // On the axis: theta_d / rho -> 1 / z and d theta_d / d rho -> 1 / z, so J = diag(mu, mv)/z.
      if (J_px_P != nullptr) {
        *J_px_P << params_.mu / z, 0.0, 0.0, 0.0, params_.mv / z, 0.0;
      }
      return Eigen::Vector2d(params_.u0, params_.v0);
    }
    if (J_px_P != nullptr) J_px_P->setConstant(std::numeric_limits<double>::quiet_NaN());
    const double theta_d = distortTheta(z < 0.0 ? kPi : 0.0);
    return Eigen::Vector2d(params_.mu * theta_d + params_.u0, params_.v0);
  }
  const double theta = std::atan2(rho, z);
  double dthetad_dtheta = 0.0;
  const double theta_d = distortTheta(theta, &dthetad_dtheta);
  const double cos_phi = x / rho;
  const double sin_phi = y / rho;
  const Eigen::Vector2d p_px(params_.mu * theta_d * cos_phi + params_.u0,
                             params_.mv * theta_d * sin_phi + params_.v0);
  if (J_px_P != nullptr) {
    // u - u0 = mu s x, v - v0 = mv s y with s = theta_d / rho, theta = atan2(rho, z):
    //   d theta / d rho = z / (rho^2 + z^2),  d theta / d z = -rho / (rho^2 + z^2).
    // With a = d theta_d / d rho = theta_d'(theta) z / (rho^2 + z^2):
    //   du/dx = mu (s sin^2 phi + a cos^2 phi),   du/dy = mu (a - s) cos phi sin phi,
    //   dv/dx = mv (a - s) cos phi sin phi,       dv/dy = mv (s cos^2 phi + a sin^2 phi),
    //   du/dz = -mu theta_d'(theta) cos(phi) rho / (rho^2 + z^2), likewise dv/dz with mv, sin phi.
    // All terms stay bounded as rho -> 0 (a, s -> 1/z), so no special case is needed near the
    // axis beyond rho == 0 above.
    const double norm2 = rho * rho + z * z;
    const double s = theta_d / rho;
    const double a = dthetad_dtheta * z / norm2;
    const double cross = (a - s) * cos_phi * sin_phi;
    const double dthetad_dz = -dthetad_dtheta * rho / norm2;
    (*J_px_P)(0, 0) = params_.mu * (s * sin_phi * sin_phi + a * cos_phi * cos_phi);
    (*J_px_P)(0, 1) = params_.mu * cross;
    (*J_px_P)(0, 2) = params_.mu * dthetad_dz * cos_phi;
    (*J_px_P)(1, 0) = params_.mv * cross;
    (*J_px_P)(1, 1) = params_.mv * (s * cos_phi * cos_phi + a * sin_phi * sin_phi);
    (*J_px_P)(1, 2) = params_.mv * dthetad_dz * sin_phi;
  }
  return p_px;
}

std::vector<double> KannalaBrandtCamera::parameters() const {
  return {params_.k2, params_.k3, params_.k4, params_.k5,
          params_.mu, params_.mv, params_.u0, params_.v0};
}

void KannalaBrandtCamera::writeYaml(const std::string& path) const {
  cv::FileStorage fs = internal::openYamlForWrite(path, modelTypeName(modelType()), cameraName(),
                                                  imageWidth(), imageHeight());
  internal::writeBlock(fs, "projection_parameters",
                       {{"k2", params_.k2},
                        {"k3", params_.k3},
                        {"k4", params_.k4},
                        {"k5", params_.k5},
                        {"mu", params_.mu},
                        {"mv", params_.mv},
                        {"u0", params_.u0},
                        {"v0", params_.v0}});
  fs.release();
}

std::string KannalaBrandtCamera::toString() const {
  return internal::describe(modelTypeName(modelType()), cameraName(), imageWidth(), imageHeight(),
                            {{"k2", params_.k2},
                             {"k3", params_.k3},
                             {"k4", params_.k4},
                             {"k5", params_.k5},
                             {"mu", params_.mu},
                             {"mv", params_.mv},
                             {"u0", params_.u0},
                             {"v0", params_.v0},
                             {"max_theta_rad", max_theta_rad_}});
}

}  // namespace vins::camera_models
