// The whole estimator (initialization, sliding window, marginalization) on generated features and
// IMU: it must initialize from a moving start and track the ground truth.
#include <gtest/gtest.h>

#include <iostream>

#include "estimator_sim_harness.h"

namespace vins::estimator {
namespace {

EstimatorParams simParams() {
  EstimatorParams p;
  p.output_path = "/tmp";
  const Eigen::Isometry3d T_b_c = vins::sim::eurocCam0TBodyCamera();
  p.R_b_c = T_b_c.linear();
  p.p_b_c = T_b_c.translation();
  p.g_norm = 9.81;
  return p;  // stock VINS-Mono noise and solver settings
}

struct Errors {
  double ate_m, init_s, gyro_bias_err, vel_err_m_s;
};

Errors evaluate(const vins_test::SimRunResult& r, const char* name) {
  std::vector<Eigen::Vector3d> est, gt;
  double vel_err = 0.0;
  for (std::size_t i = 0; i < r.estimates.size(); ++i) {
    est.push_back(r.estimates[i].p_w_b);
    gt.push_back(r.truth[i].p_w_b);
  }
  Errors e{};
  e.ate_m = vins_test::ateRmsePosYaw(est, gt);
  e.init_s = r.initialized_ns ? 1e-9 * static_cast<double>(*r.initialized_ns - r.start_ns) : -1.0;
  if (!r.estimates.empty()) {
    e.gyro_bias_err = (r.estimates.front().bg - r.true_gyro_bias.front()).norm();
    // Speed is yaw-invariant: compare magnitudes and vertical components at initialization.
    const Eigen::Vector3d v_est = r.estimates.front().v_w, v_gt = r.truth.front().v_w;
    vel_err = std::abs(v_est.norm() - v_gt.norm()) + std::abs(v_est.z() - v_gt.z());
  }
  e.vel_err_m_s = vel_err;
  std::cout << name << ": initialized after " << e.init_s << " s, " << r.estimates.size()
            << " tracked frames, ATE (pos+yaw) " << e.ate_m << " m, gyro bias error at init "
            << e.gyro_bias_err << " rad/s, velocity error at init " << e.vel_err_m_s
            << " m/s, failures " << r.failures << "\n";
  return e;
}

TEST(EstimatorSim, TracksFromPerturbedGroundTruth) {
  // Start from ground truth perturbed by 5 cm / 2 deg / 0.1 m/s: the window must pull back.
  vins_test::SimRunOptions o;
  o.duration_s = 8.0;
  EstimatorOptions opts;
  const vins::sim::SimTrajectory traj = vins::sim::makePreset(o.preset, o.seed);
  opts.external_initializer = [&](const std::vector<int64_t>& stamps) {
    std::vector<NavState> states;
    for (std::size_t i = 0; i < stamps.size(); ++i) {
      const auto s = traj.spline.evaluateNs(stamps[i]);
      NavState x;
      x.t_ns = stamps[i];
      x.p_w_b = s.p_w_b + Eigen::Vector3d(0.05, -0.03, 0.02);
      x.q_w_b = s.q_w_b * Eigen::Quaterniond(Eigen::AngleAxisd(0.035, Eigen::Vector3d::UnitY()));
      x.v_w = s.v_w + Eigen::Vector3d(0.1, 0.0, -0.05);
      states.push_back(x);
    }
    return std::optional<std::vector<NavState>>(states);
  };
  const vins_test::SimRunResult r = vins_test::runOnSimulation(simParams(), opts, o);
  const Errors e = evaluate(r, "perturbed start");
  ASSERT_GT(r.estimates.size(), 40u);
  EXPECT_EQ(r.failures, 0);
  EXPECT_LT(e.ate_m, 0.08);
  // Late in the run the estimate has converged: compare the last velocity.
  EXPECT_LT((r.estimates.back().v_w.norm() - r.truth.back().v_w.norm()), 0.1);
}

TEST(EstimatorSim, InitializesFromAMovingStartAndTracks) {
  for (const char* preset : {"short", "fast"}) {
    vins_test::SimRunOptions o;
    o.preset = preset;
    o.duration_s = 10.0;
    const vins_test::SimRunResult r = vins_test::runOnSimulation(simParams(), EstimatorOptions{}, o);
    const Errors e = evaluate(r, preset);
    SCOPED_TRACE(preset);
    ASSERT_TRUE(r.initialized_ns.has_value()) << "never initialized";
    EXPECT_LT(e.init_s, 3.0);
    EXPECT_EQ(r.failures, 0);
    EXPECT_LT(e.ate_m, 0.15);
  }
}

}  // namespace
}  // namespace vins::estimator
