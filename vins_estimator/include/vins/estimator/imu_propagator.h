#pragma once
/// @file
/// @brief IMU-rate state propagation from the latest optimized state (the `imu_propagate` output).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>

#include "vins/estimator/imu_types.h"

namespace vins::estimator {

/// @brief A body state in the world frame at t_ns.
struct NavState {
  int64_t t_ns = 0;
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();  ///< accelerometer bias [m/s^2]
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();  ///< gyroscope bias [rad/s]
};

/// @brief Propagates a NavState through IMU samples with the midpoint scheme of the
/// preintegration, in the world frame (g_w = [0, 0, -g], imu_types.h):
///   w = (gyr0 + gyr1)/2 - bg,  q' = q ⊗ Exp(w dt),
///   a = (R(q)(acc0 - ba) + R(q')(acc1 - ba))/2 + g_w,  p' = p + v dt + a dt^2/2,  v' = v + a dt.
///
/// It holds no state until reset() with a valid one: propagate() and state() return nullopt
/// before, so a zero or non-finite quaternion (the original's first `imu_propagate` after
/// initialization) can never be published.
class ImuPropagator {
 public:
  explicit ImuPropagator(const Eigen::Vector3d& g_w);

  /// @brief Starts from @p state with @p sample, the IMU sample at state.t_ns (the first end of the
  /// next midpoint step). Returns false, and becomes uninitialized, if the state is not finite or
  /// its quaternion is not of unit norm within 1e-6 (it is re-normalized otherwise).
  bool reset(const NavState& state, const ImuSample& sample);
  /// @brief Forgets the state.
  void clear() { state_.reset(); }
  bool initialized() const { return state_.has_value(); }

  /// @brief Integrates up to @p sample and returns the new state; nullopt if uninitialized or if
  /// the sample is not newer than the state (ignored).
  std::optional<NavState> propagate(const ImuSample& sample);
  /// @brief The current state, nullopt until initialized.
  std::optional<NavState> state() const { return state_; }

 private:
  Eigen::Vector3d g_w_;
  std::optional<NavState> state_;
  ImuSample last_;
};

}  // namespace vins::estimator
