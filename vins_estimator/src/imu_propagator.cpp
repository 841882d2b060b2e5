#include "vins/estimator/imu_propagator.h"

#include <cmath>

#include "vins/estimator/preintegration.h"

namespace vins::estimator {

ImuPropagator::ImuPropagator(const Eigen::Vector3d& g_w) : g_w_(g_w) {}

bool ImuPropagator::reset(const NavState& state, const ImuSample& sample) {
  state_.reset();
  const double qn = state.q_w_b.norm();
  const bool finite = state.p_w_b.allFinite() && state.q_w_b.coeffs().allFinite() &&
                      state.v_w.allFinite() && state.ba.allFinite() && state.bg.allFinite() &&
                      sample.acc_mps2.allFinite() && sample.gyr_radps.allFinite();
  if (!finite || std::abs(qn - 1.0) > 1e-6) return false;
  NavState s = state;
  s.q_w_b.normalize();
  state_ = s;
  last_ = sample;
  last_.t_ns = state.t_ns;
  return true;
}

std::optional<NavState> ImuPropagator::propagate(const ImuSample& sample) {
  if (!state_ || sample.t_ns <= last_.t_ns) return std::nullopt;
  NavState& s = *state_;
  const double dt = 1e-9 * static_cast<double>(sample.t_ns - last_.t_ns);
  const Eigen::Vector3d a0 = s.q_w_b * (last_.acc_mps2 - s.ba) + g_w_;
  const Eigen::Vector3d w = 0.5 * (last_.gyr_radps + sample.gyr_radps) - s.bg;
  s.q_w_b = (s.q_w_b * expQuaternion(w * dt)).normalized();
  const Eigen::Vector3d a1 = s.q_w_b * (sample.acc_mps2 - s.ba) + g_w_;
  const Eigen::Vector3d a = 0.5 * (a0 + a1);
  s.p_w_b += s.v_w * dt + 0.5 * a * dt * dt;
  s.v_w += a * dt;
  s.t_ns = sample.t_ns;
  last_ = sample;
  return s;
}

}  // namespace vins::estimator
