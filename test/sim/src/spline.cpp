#include "vins/sim/spline.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vins/sim/so3.h"

namespace vins::sim {

CubicBSplineTrajectory::CubicBSplineTrajectory(int64_t start_ns, double dt_s,
                                               std::vector<Eigen::Vector3d> p_ctrl,
                                               std::vector<Eigen::Quaterniond> q_ctrl)
    : start_ns_(start_ns), dt_s_(dt_s), p_ctrl_(std::move(p_ctrl)), q_ctrl_(std::move(q_ctrl)) {
  if (!(dt_s_ > 0.0) || !std::isfinite(dt_s_)) {
    throw std::invalid_argument("CubicBSplineTrajectory: knot spacing must be positive");
  }
  if (p_ctrl_.size() != q_ctrl_.size() || p_ctrl_.size() < 4) {
    std::ostringstream os;
    os << "CubicBSplineTrajectory: need the same number (>= 4) of position and rotation control "
          "points, got "
       << p_ctrl_.size() << " and " << q_ctrl_.size();
    throw std::invalid_argument(os.str());
  }
  for (auto& q : q_ctrl_) q.normalize();
}

double CubicBSplineTrajectory::duration_s() const {
  return dt_s_ * static_cast<double>(p_ctrl_.size() - 3);
}

int64_t CubicBSplineTrajectory::endNs() const {
  return start_ns_ + static_cast<int64_t>(std::floor(duration_s() * 1e9));
}

void CubicBSplineTrajectory::basis(double u, Eigen::Vector4d* B, Eigen::Vector4d* dB,
                                   Eigen::Vector4d* ddB) {
  const double u2 = u * u, u3 = u2 * u;
  const double m = 1.0 - u;
  if (B) {
    *B << m * m * m / 6.0, (4.0 - 6.0 * u2 + 3.0 * u3) / 6.0,
        (1.0 + 3.0 * u + 3.0 * u2 - 3.0 * u3) / 6.0, u3 / 6.0;
  }
  if (dB) {
    *dB << -0.5 * m * m, (-12.0 * u + 9.0 * u2) / 6.0, (3.0 + 6.0 * u - 9.0 * u2) / 6.0, 0.5 * u2;
  }
  if (ddB) *ddB << m, -2.0 + 3.0 * u, 1.0 - 3.0 * u, u;
}

void CubicBSplineTrajectory::cumulativeBasis(double u, Eigen::Vector4d* Bc, Eigen::Vector4d* dBc,
                                             Eigen::Vector4d* ddBc) {
  const double u2 = u * u, u3 = u2 * u;
  if (Bc) {
    *Bc << 1.0, (5.0 + 3.0 * u - 3.0 * u2 + u3) / 6.0, (1.0 + 3.0 * u + 3.0 * u2 - 2.0 * u3) / 6.0,
        u3 / 6.0;
  }
  if (dBc) {
    *dBc << 0.0, (3.0 - 6.0 * u + 3.0 * u2) / 6.0, (3.0 + 6.0 * u - 6.0 * u2) / 6.0, 0.5 * u2;
  }
  if (ddBc) *ddBc << 0.0, -1.0 + u, 1.0 - 2.0 * u, u;
}

void CubicBSplineTrajectory::locate(double t_s, int* segment, double* u) const {
  const double x = t_s / dt_s_;
  const int n_seg = static_cast<int>(p_ctrl_.size()) - 3;
  int i = static_cast<int>(std::floor(x));
  if (i < 0) i = 0;
  if (i > n_seg - 1) i = n_seg - 1;
  *segment = i;
  *u = x - static_cast<double>(i);
}

Eigen::Vector3d CubicBSplineTrajectory::segmentPosition(const std::array<Eigen::Vector3d, 4>& p,
                                                        double u) {
  Eigen::Vector4d Bc;
  cumulativeBasis(u, &Bc, nullptr, nullptr);
  return p[0] + Bc[1] * (p[1] - p[0]) + Bc[2] * (p[2] - p[1]) + Bc[3] * (p[3] - p[2]);
}

Eigen::Quaterniond CubicBSplineTrajectory::segmentOrientation(
    const std::array<Eigen::Quaterniond, 4>& q, double u) {
  Eigen::Vector4d Bc;
  cumulativeBasis(u, &Bc, nullptr, nullptr);
  Eigen::Quaterniond r = q[0];
  for (int j = 1; j <= 3; ++j) {
    const Eigen::Vector3d d = logSO3(q[j - 1].conjugate() * q[j]);
    r = r * expSO3(Bc[j] * d);
  }
  return r.normalized();
}

Eigen::Vector3d CubicBSplineTrajectory::position(double t_s) const {
  int i;
  double u;
  locate(t_s, &i, &u);
  return segmentPosition({p_ctrl_[i], p_ctrl_[i + 1], p_ctrl_[i + 2], p_ctrl_[i + 3]}, u);
}

Eigen::Quaterniond CubicBSplineTrajectory::orientation(double t_s) const {
  int i;
  double u;
  locate(t_s, &i, &u);
  return segmentOrientation({q_ctrl_[i], q_ctrl_[i + 1], q_ctrl_[i + 2], q_ctrl_[i + 3]}, u);
}

TrajectoryState CubicBSplineTrajectory::evaluate(double t_s) const {
  if (!(t_s >= -1e-6 && t_s <= duration_s() + 1e-6)) {
    std::ostringstream os;
    os << "CubicBSplineTrajectory::evaluate: t = " << t_s << " s is outside [0, " << duration_s()
       << "] s";
    throw std::out_of_range(os.str());
  }
  int i;
  double u;
  locate(t_s, &i, &u);
  const double inv_dt = 1.0 / dt_s_;

  TrajectoryState s;
  Eigen::Vector4d Bc, dBc, ddBc;
  cumulativeBasis(u, &Bc, &dBc, &ddBc);
  // Cumulative form p = P_i + sum_j Bc_j (P_{i+j} - P_{i+j-1}): equal to sum_j B_j P_{i+j}, and a
  // constant trajectory gives exactly zero velocity and acceleration.
  s.p_w_b = p_ctrl_[i];
  for (int j = 1; j <= 3; ++j) {
    const Eigen::Vector3d dP = p_ctrl_[i + j] - p_ctrl_[i + j - 1];
    s.p_w_b += Bc[j] * dP;
    s.v_w += (dBc[j] * inv_dt) * dP;
    s.a_w += (ddBc[j] * inv_dt * inv_dt) * dP;
  }

  Eigen::Quaterniond q = q_ctrl_[i];
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  Eigen::Vector3d dw = Eigen::Vector3d::Zero();
  for (int j = 1; j <= 3; ++j) {
    const Eigen::Vector3d d = logSO3(q_ctrl_[i + j - 1].conjugate() * q_ctrl_[i + j]);
    const Eigen::Quaterniond A = expSO3(Bc[j] * d);
    const Eigen::Quaterniond At = A.conjugate();
    const Eigen::Vector3d rate = (dBc[j] * inv_dt) * d;
    const Eigen::Vector3d w_rot = At * w;
    dw = At * dw + w_rot.cross(rate) + (ddBc[j] * inv_dt * inv_dt) * d;
    w = w_rot + rate;
    q = q * A;
  }
  s.q_w_b = q.normalized();
  s.omega_b = w;
  s.alpha_b = dw;
  return s;
}

}  // namespace vins::sim
