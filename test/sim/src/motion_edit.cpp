#include "vins/sim/motion_edit.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace vins::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

double stallWarp(double t_s, double t0_s, double hold_s, double ramp_s) {
  // tau'(t): 1, then (1 + cos(pi s / r)) / 2 down to 0 over the ramp, 0 for the hold, then
  // (1 - cos(pi s / r)) / 2 back to 1. Each ramp advances tau by r / 2.
  if (t_s <= t0_s) return t_s;
  double s = t_s - t0_s;
  if (s <= ramp_s) return t0_s + 0.5 * (s + ramp_s / kPi * std::sin(kPi * s / ramp_s));
  const double after_down = t0_s + 0.5 * ramp_s;
  s -= ramp_s;
  if (s <= hold_s) return after_down;
  s -= hold_s;
  if (s <= ramp_s) return after_down + 0.5 * (s - ramp_s / kPi * std::sin(kPi * s / ramp_s));
  return after_down + 0.5 * ramp_s + (s - ramp_s);
}

SimTrajectory withStall(const SimTrajectory& traj, StallKind kind, int64_t t0_ns, double hold_s,
                        double ramp_s) {
  const CubicBSplineTrajectory& spline = traj.spline;
  const double t0_s = spline.toSeconds(t0_ns);
  const double traj_start_s = spline.toSeconds(traj.start_ns);
  const double traj_end_s = spline.toSeconds(traj.end_ns);
  // A hover delays the whole motion (the result is longer); a pure rotation must end, in real
  // time, before the trajectory's rotation runs out.
  const double needed_s =
      kind == StallKind::kAll ? t0_s + ramp_s : t0_s + 2.0 * ramp_s + hold_s;
  if (!(ramp_s > 0.0) || !(hold_s >= 0.0) || !(t0_s >= traj_start_s) ||
      !(needed_s < traj_end_s)) {
    throw std::invalid_argument("withStall: the stall does not fit in the trajectory");
  }
  // The stopped part lags by hold + ramp once moving again; the other part keeps the clock.
  const double lag_s = hold_s + ramp_s;
  const double end_s = kind == StallKind::kAll ? traj_end_s + lag_s : traj_end_s;
  const double dt = spline.knotSpacing_s();
  const double duration = spline.duration_s();
  const int n = static_cast<int>(std::ceil(end_s / dt - 1e-9)) + 3;
  std::vector<Eigen::Vector3d> p(static_cast<std::size_t>(n));
  std::vector<Eigen::Quaterniond> q(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double t = (k - 1) * dt;
    const double warped = stallWarp(t, t0_s, hold_s, ramp_s);
    const double t_pos = std::clamp(warped, 0.0, duration);
    const double t_rot = std::clamp(kind == StallKind::kAll ? warped : t, 0.0, duration);
    p[static_cast<std::size_t>(k)] = spline.position(t_pos);
    q[static_cast<std::size_t>(k)] = spline.orientation(t_rot);
    if (k > 0 && q[static_cast<std::size_t>(k)].coeffs().dot(
                     q[static_cast<std::size_t>(k - 1)].coeffs()) < 0.0) {
      q[static_cast<std::size_t>(k)].coeffs() *= -1.0;
    }
  }
  SimTrajectory out = traj;
  out.name = traj.name + (kind == StallKind::kAll ? "+hover" : "+rotation");
  out.spline = CubicBSplineTrajectory(spline.startNs(), dt, std::move(p), std::move(q));
  out.end_ns = spline.startNs() + static_cast<int64_t>(std::floor(end_s * 1e9));
  out.end_ns = std::min(out.end_ns, out.spline.endNs());
  return out;
}

}  // namespace vins::sim
