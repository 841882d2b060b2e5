// ImuPropagator: the IMU-rate output, valid only after a valid state.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vins/estimator/imu_propagator.h"
#include "vins/estimator/preintegration.h"
#include "vins/sim/imu.h"
#include "vins/sim/presets.h"

namespace vins::estimator {
namespace {

ImuSample toSample(const vins::sim::ImuSample& s) {
  ImuSample o;
  o.t_ns = s.t_ns;
  o.acc_mps2 = s.accel_m_s2;
  o.gyr_radps = s.gyro_rad_s;
  return o;
}

NavState truthAt(const vins::sim::SimTrajectory& traj, int64_t t_ns, const Eigen::Vector3d& ba,
                 const Eigen::Vector3d& bg) {
  const vins::sim::TrajectoryState s = traj.spline.evaluateNs(t_ns);
  NavState n;
  n.t_ns = t_ns;
  n.p_w_b = s.p_w_b;
  n.q_w_b = s.q_w_b;
  n.v_w = s.v_w;
  n.ba = ba;
  n.bg = bg;
  return n;
}

TEST(ImuPropagator, YieldsNothingBeforeAValidState) {
  ImuPropagator prop(gravityWorld(9.81));
  ImuSample s;
  s.t_ns = 1000;
  s.acc_mps2 = Eigen::Vector3d(0, 0, 9.81);
  EXPECT_FALSE(prop.initialized());
  EXPECT_FALSE(prop.propagate(s).has_value());
  EXPECT_FALSE(prop.state().has_value());

  // The original's failure: a zero quaternion right after initialization. Refused here.
  NavState zero_q;
  zero_q.q_w_b = Eigen::Quaterniond(0, 0, 0, 0);
  EXPECT_FALSE(prop.reset(zero_q, s));
  s.t_ns = 2000;
  EXPECT_FALSE(prop.propagate(s).has_value());
  NavState nan_p;
  nan_p.p_w_b.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(prop.reset(nan_p, s));
  EXPECT_FALSE(prop.initialized());

  // A valid state, then every output carries a unit quaternion.
  NavState ok;
  ok.t_ns = 2000;
  ASSERT_TRUE(prop.reset(ok, s));
  s.t_ns = 7000000;
  const auto out = prop.propagate(s);
  ASSERT_TRUE(out.has_value());
  EXPECT_NEAR(out->q_w_b.norm(), 1.0, 1e-12);
  // A stale sample is ignored.
  s.t_ns = 5000;
  EXPECT_FALSE(prop.propagate(s).has_value());
  // A bad reset drops the state: no more output.
  EXPECT_FALSE(prop.reset(zero_q, s));
  s.t_ns = 9000000;
  EXPECT_FALSE(prop.propagate(s).has_value());
  prop.clear();
  EXPECT_FALSE(prop.initialized());
}

TEST(ImuPropagator, LevelAtRestStaysPut) {
  ImuPropagator prop(gravityWorld(9.81));
  ImuSample s;
  s.acc_mps2 = Eigen::Vector3d(0, 0, 9.81);  // specific force of a level IMU at rest
  NavState st;
  st.p_w_b = Eigen::Vector3d(1, 2, 3);
  ASSERT_TRUE(prop.reset(st, s));
  std::optional<NavState> out;
  for (int k = 1; k <= 200; ++k) {
    s.t_ns = 5000000LL * k;
    out = prop.propagate(s);
  }
  ASSERT_TRUE(out.has_value());
  EXPECT_LT((out->p_w_b - st.p_w_b).norm(), 1e-12);
  EXPECT_LT(out->v_w.norm(), 1e-12);
}

TEST(ImuPropagator, ReproducesTheTrajectoryOnZeroNoiseData) {
  const vins::sim::SimTrajectory traj = vins::sim::makePreset("fast", 1);
  vins::sim::ImuNoiseParams p;
  p.zero_noise = true;
  p.initial_accel_bias_m_s2 = Eigen::Vector3d(0.1, -0.2, 0.05);
  p.initial_gyro_bias_rad_s = Eigen::Vector3d(0.01, 0.02, -0.015);
  const int64_t start = traj.start_ns + 2000000000LL;
  const vins::sim::ImuSimulation imu =
      vins::sim::synthesizeImu(traj.spline, start, start + 1000000000LL, p);
  ImuPropagator prop(gravityWorld(9.81));
  ASSERT_TRUE(prop.reset(truthAt(traj, imu.measured[0].t_ns, p.initial_accel_bias_m_s2,
                                 p.initial_gyro_bias_rad_s),
                         toSample(imu.measured[0])));
  double worst_p = 0.0, worst_r = 0.0;
  for (size_t k = 1; k < imu.measured.size(); ++k) {
    const auto out = prop.propagate(toSample(imu.measured[k]));
    ASSERT_TRUE(out.has_value());
    const vins::sim::TrajectoryState t = traj.spline.evaluateNs(imu.measured[k].t_ns);
    worst_p = std::max(worst_p, (out->p_w_b - t.p_w_b).norm());
    worst_r = std::max(worst_r, out->q_w_b.angularDistance(t.q_w_b));
  }
  std::printf("[ metric ] ImuPropagator, fast preset, 1 s at 200 Hz: max position error %.3g m, "
              "rotation %.3g rad\n",
              worst_p, worst_r);
  EXPECT_LT(worst_p, 2e-4);
  EXPECT_LT(worst_r, 5e-6);
  // Same scheme as the preintegration: the propagated state equals the preintegration's
  // prediction from the first state.
  Preintegration pre(imu.measured[0].accel_m_s2, imu.measured[0].gyro_rad_s,
                     p.initial_accel_bias_m_s2, p.initial_gyro_bias_rad_s, ImuNoise());
  for (size_t k = 1; k < imu.measured.size(); ++k) {
    pre.push(1e-9 * static_cast<double>(imu.measured[k].t_ns - imu.measured[k - 1].t_ns),
             imu.measured[k].accel_m_s2, imu.measured[k].gyro_rad_s);
  }
  const NavState s0 = truthAt(traj, imu.measured[0].t_ns, Eigen::Vector3d::Zero(),
                              Eigen::Vector3d::Zero());
  const double T = pre.sumDt();
  const Eigen::Vector3d g_w = gravityWorld(9.81);
  const Eigen::Vector3d p_pred = s0.p_w_b + s0.v_w * T + 0.5 * g_w * T * T + s0.q_w_b * pre.alpha();
  EXPECT_LT((prop.state()->p_w_b - p_pred).norm(), 1e-9);
  EXPECT_LT(prop.state()->q_w_b.angularDistance(s0.q_w_b * pre.gamma()), 1e-9);
}

}  // namespace
}  // namespace vins::estimator
