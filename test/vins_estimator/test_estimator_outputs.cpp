// The estimator's map outputs for the nodes: keyframePoints() (the pose graph's keyframe_point)
// and marginalizedPoints() (history_cloud), on generated features whose landmarks lie on the
// hall's walls, floor and ceiling: each output point, moved into the ground-truth frame by the
// estimated-to-true pose of its frame, must lie on one of the hall's faces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>

#include "estimator_sim_harness.h"
#include "vins/sim/presets.h"

namespace vins::estimator {
namespace {

/// Distance of @p p to the nearest face of the (default, procedural presets') hall.
double distanceToHall(const Eigen::Vector3d& p) {
  const vins::sim::Hall hall;
  double d = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    d = std::min(d, std::abs(p[a] - hall.min_m[a]));
    d = std::min(d, std::abs(p[a] - hall.max_m[a]));
  }
  return d;
}

Eigen::Isometry3d isometry(const Eigen::Quaterniond& q, const Eigen::Vector3d& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = p;
  return T;
}

TEST(EstimatorOutputs, KeyframeAndMarginalizedPointsLieOnTheTrueWalls) {
  vins_test::SimRunOptions o;
  o.preset = "short";
  o.duration_s = 8.0;
  const vins::sim::SimTrajectory traj = vins::sim::makePreset(o.preset, o.seed);
  std::vector<double> keyframe_dist, margin_dist, reprojection_px;
  int keyframe_calls = 0, margin_frames = 0;
  o.after_frame = [&](const Estimator& e, const vins::tracker::FeatureFrame&) {
    if (!e.tracking() || e.frameCount() < e.params().window_size) return;
    // keyframe_point of window frame window_size - 2, as the node publishes it.
    const int k = e.params().window_size - 2;
    const NavState s = e.windowState(k);
    const Eigen::Isometry3d T_w_b_est = isometry(s.q_w_b, s.p_w_b);
    const vins::sim::TrajectoryState truth = traj.spline.evaluateNs(s.t_ns);
    const Eigen::Isometry3d T_true_est = isometry(truth.q_w_b, truth.p_w_b) * T_w_b_est.inverse();
    const Eigen::Isometry3d T_w_c = T_w_b_est * isometry(Eigen::Quaterniond(e.R_b_c()), e.p_b_c());
    ++keyframe_calls;
    for (const KeyframePoint& p : e.keyframePoints(k)) {
      keyframe_dist.push_back(distanceToHall(T_true_est * p.p_w));
      const Eigen::Vector3d x_c = T_w_c.inverse() * p.p_w;
      reprojection_px.push_back(460.0 * (x_c.head<2>() / x_c.z() - p.xyz.head<2>()).norm());
    }
    // history_cloud: the points that left with the oldest frame, in the current world; the
    // oldest window frame's pose gives the estimated-to-true transform.
    if (!e.marginalizedPoints().empty()) {
      ++margin_frames;
      const NavState s0 = e.windowState(0);
      const vins::sim::TrajectoryState t0 = traj.spline.evaluateNs(s0.t_ns);
      const Eigen::Isometry3d T0 =
          isometry(t0.q_w_b, t0.p_w_b) * isometry(s0.q_w_b, s0.p_w_b).inverse();
      for (const Eigen::Vector3d& p : e.marginalizedPoints()) {
        margin_dist.push_back(distanceToHall(T0 * p));
      }
    }
  };
  const vins_test::SimRunResult r = vins_test::runOnSimulation(vins_test::simEstimatorParams(), EstimatorOptions{}, o);
  ASSERT_TRUE(r.initialized_ns.has_value());
  ASSERT_GT(keyframe_calls, 20);
  ASSERT_GT(keyframe_dist.size(), 1000u);
  ASSERT_GT(margin_frames, 5);
  ASSERT_GT(margin_dist.size(), 20u);
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const auto p90 = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() * 9 / 10];
  };
  std::printf(
      "[ outputs ] keyframe points: %zu, distance to the true wall median %.3f m, 90th %.3f m, "
      "reprojection median %.3f px; marginalized points: %zu in %d frames, median %.3f m, 90th "
      "%.3f m\n",
      keyframe_dist.size(), median(keyframe_dist), p90(keyframe_dist), median(reprojection_px),
      margin_dist.size(), margin_frames, median(margin_dist), p90(margin_dist));
  EXPECT_LT(median(keyframe_dist), 0.05);
  EXPECT_LT(p90(keyframe_dist), 0.25);
  EXPECT_LT(median(reprojection_px), 1.5);
  // The marginalized points are the window's worst (seen last in its oldest frames, often with
  // little parallax): 0.18 m median here; a wrong frame or a stale pose would put them meters off.
  EXPECT_LT(median(margin_dist), 0.3);
  EXPECT_LT(p90(margin_dist), 0.8);
}

}  // namespace
}  // namespace vins::estimator

namespace vins::estimator {
namespace {

/// Yaw about world z of R_a R_b^T (gimbal-free for EuRoC's x-up body).
Eigen::Matrix3d yawOnly(const Eigen::Matrix3d& D) {
  const double yaw = std::atan2(D(1, 0) - D(0, 1), D(0, 0) + D(1, 1));
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

/// NEES per degree of freedom of the published pose covariance over one run.
struct NeesSummary {
  std::size_t frames = 0;
  double all = 0.0;         ///< 6 dof
  double position = 0.0;    ///< 3 dof
  double rotation = 0.0;    ///< 3 dof
  double roll_pitch = 0.0;  ///< the world-x/y part of the rotation (tilt), 2 dof
  double yaw = 0.0;         ///< the world-z part, 1 dof
  double mean_sigma_pos_m = 0.0;
};

/// Runs the estimator over @p o and scores the newest pose against the truth aligned at the
/// window's reference (the oldest frame's position and yaw, the covariance's gauge):
/// e = [p_est - p_true, Log(R_est R_true^T)], the rotation error in the world frame.
NeesSummary runAndScoreCovariance(const EstimatorParams& params, vins_test::SimRunOptions o) {
  const vins::sim::SimTrajectory traj = vins::sim::makePreset(o.preset, o.seed);
  EstimatorOptions opts;
  opts.compute_pose_covariance = true;
  std::vector<double> nees, nees_pos, nees_rot, nees_tilt, nees_yaw;
  double sigma_pos_sum = 0.0;
  o.after_frame = [&](const Estimator& e, const vins::tracker::FeatureFrame&) {
    if (!e.tracking()) return;
    const std::optional<PoseCovariance>& pc = e.newestPoseCovariance();
    if (!pc) return;
    const NavState sn = e.newestState();
    ASSERT_EQ(pc->t_ns, sn.t_ns);
    const vins::sim::TrajectoryState g0 = traj.spline.evaluateNs(pc->oldest_t_ns);
    const vins::sim::TrajectoryState gn = traj.spline.evaluateNs(sn.t_ns);
    const Eigen::Matrix3d& R0 = pc->R_w_b_oldest;
    const Eigen::Matrix3d Rz = yawOnly(R0 * g0.q_w_b.toRotationMatrix().transpose());
    const Eigen::Vector3d p_true = Rz * (gn.p_w_b - g0.p_w_b) + pc->p_w_b_oldest;
    const Eigen::Matrix3d R_true = Rz * gn.q_w_b.toRotationMatrix();
    Eigen::Matrix<double, 6, 1> err;
    err.head<3>() = sn.p_w_b - p_true;
    const Eigen::AngleAxisd aa(sn.q_w_b.toRotationMatrix() * R_true.transpose());
    err.tail<3>() = aa.angle() * aa.axis();
    const Eigen::Matrix<double, 6, 6>& P = pc->cov;
    ASSERT_TRUE(P.allFinite());
    ASSERT_GT(P.diagonal().minCoeff(), 0.0);
    const Eigen::Vector3d e_p = err.head<3>();
    const Eigen::Vector3d e_r = err.tail<3>();
    const Eigen::Vector2d e_tilt = e_r.head<2>();
    nees.push_back(err.dot(P.ldlt().solve(err)) / 6.0);
    nees_pos.push_back(e_p.dot(P.topLeftCorner<3, 3>().ldlt().solve(e_p)) / 3.0);
    nees_rot.push_back(e_r.dot(P.bottomRightCorner<3, 3>().ldlt().solve(e_r)) / 3.0);
    nees_tilt.push_back(e_tilt.dot(P.block<2, 2>(3, 3).ldlt().solve(e_tilt)) / 2.0);
    nees_yaw.push_back(e_r.z() * e_r.z() / P(5, 5));
    sigma_pos_sum += std::sqrt(P.topLeftCorner<3, 3>().trace());
  };
  const vins_test::SimRunResult r = vins_test::runOnSimulation(params, opts, o);
  EXPECT_TRUE(r.initialized_ns.has_value());
  const auto mean = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  NeesSummary out;
  out.frames = nees.size();
  out.all = mean(nees);
  out.position = mean(nees_pos);
  out.rotation = mean(nees_rot);
  out.roll_pitch = mean(nees_tilt);
  out.yaw = mean(nees_yaw);
  out.mean_sigma_pos_m = nees.empty() ? 0.0 : sigma_pos_sum / static_cast<double>(nees.size());
  std::printf(
      "[ covariance ] %s, %.0f s, acc_w %g gyr_w %g: %zu frames, NEES per degree of freedom %.2f "
      "(position %.2f, rotation %.2f: roll-pitch %.2f, yaw %.2f), mean position sigma %.4f m\n",
      o.preset.c_str(), o.duration_s, params.acc_w, params.gyr_w, out.frames, out.all,
      out.position, out.rotation, out.roll_pitch, out.yaw, out.mean_sigma_pos_m);
  return out;
}

TEST(EstimatorOutputs, PoseCovarianceIsConsistentWithTheError) {
  vins_test::SimRunOptions o;
  o.preset = "short";
  o.duration_s = 12.0;
  const NeesSummary n = runAndScoreCovariance(vins_test::simEstimatorParams(), o);
  ASSERT_GT(n.frames, 50u);
  // A covariance off by a factor of 10 either way (or in the wrong frame) fails this.
  EXPECT_GT(n.all, 0.2);
  EXPECT_LT(n.all, 5.0);
}

TEST(EstimatorOutputs, TiltCovarianceIsHonestWhenTheBiasWalkIsTheSensors) {
  // The sensor's accelerometer bias wanders (EuRoC's ADIS16448: 3e-3 m/s^3/sqrt(Hz), 0.013 m/s^2
  // in 20 s), and a horizontal bias error of b shows as a tilt of b / g. The original's EuRoC
  // acc_w (4e-5, which in its discretization is a walk of 2.8e-6 m/s^3/sqrt(Hz)) holds the bias
  // 1000 times steadier than that: the window then claims the tilt to a few hundredths of a
  // degree while the error follows the bias, on slow motion, which barely separates the two. The
  // sensor's own walk, converted to that discretization (acc_w = sigma_w / sqrt(dt), dt the IMU
  // period), makes the tilt covariance honest. The shipped euroc_config.yaml carries it.
  vins_test::SimRunOptions o;
  o.preset = "loop";
  o.duration_s = 60.0;
  const EstimatorParams original = vins_test::simEstimatorParams();
  EstimatorParams sensor = original;
  vins::sim::ImuNoiseParams imu;  // the harness's IMU: its rate, the options' walks
  imu.accelerometer_random_walk = o.accel_random_walk;
  imu.gyroscope_random_walk = o.gyro_random_walk;
  sensor.acc_w = imu.vinsAccW();
  sensor.gyr_w = imu.vinsGyrW();
  const NeesSummary n_original = runAndScoreCovariance(original, o);
  const NeesSummary n_sensor = runAndScoreCovariance(sensor, o);
  ASSERT_GT(n_original.frames, 300u);
  ASSERT_GT(n_sensor.frames, 300u);
  // With the original's walk the tilt is over-confident; with the sensor's it is not, and
  // position and yaw stay consistent.
  // (4.3 and 0.75 here; the rendered 75 s of `loop` through vins_run: 5.9 and 0.95 in rotation.)
  EXPECT_GT(n_original.roll_pitch, 3.0);
  EXPECT_LT(n_sensor.roll_pitch, 2.0);
  EXPECT_GT(n_sensor.roll_pitch, 0.2);
  EXPECT_LT(n_sensor.position, 3.0);
  EXPECT_GT(n_sensor.position, 0.2);
  EXPECT_LT(n_sensor.yaw, 3.0);
}

}  // namespace
}  // namespace vins::estimator
