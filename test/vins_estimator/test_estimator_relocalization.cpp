// Tightly coupled relocalization (the VINS-Mono T-RO paper, section VII-C): a loop's matched
// features, observed in an old keyframe at a known true pose, enter one window solve. The solve
// must recover where the old keyframe is seen from the query frame (the loop's relative pose, which
// the pose graph then uses) and the 4-DOF drift between the VIO world and the pose graph's, and
// must count and ignore requests it cannot use.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "estimator_sim_harness.h"
#include "vins/estimator/relocalization.h"
#include "vins/sim/sequence.h"

namespace {

using vins::estimator::Estimator;
using vins::estimator::RelocalizationRequest;
using vins::estimator::RelocalizationResult;

double angleDeg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI;
}

Eigen::Matrix3d yawRotation(double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

TEST(RelocalizationMath, RelativePoseAndDriftFromSolvedPoses) {
  // VIO world: query and old poses; the pose graph's world is the VIO one turned by 20 deg about
  // z and shifted.
  const Eigen::Matrix3d R_q =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  const Eigen::Vector3d p_q(1.0, -2.0, 0.5);
  const Eigen::Matrix3d R_o =
      (Eigen::AngleAxisd(0.5, Eigen::Vector3d(-1, 0.5, 2).normalized())).toRotationMatrix();
  const Eigen::Vector3d p_o(1.3, -1.8, 0.4);
  const Eigen::Matrix3d G = yawRotation(20.0);
  const Eigen::Vector3d g(0.7, -0.2, 0.1);
  RelocalizationRequest request;
  request.R_w_b_old = G * R_o;
  request.p_w_b_old = G * p_o + g;
  RelocalizationResult r;
  r.R_vio_b_old = R_o;
  r.p_vio_b_old = p_o;
  vins::estimator::completeRelocalization(R_q, p_q, request, &r);
  EXPECT_LT((r.R_old_query - R_o.transpose() * R_q).norm(), 1e-12);
  EXPECT_LT((r.p_old_query - R_o.transpose() * (p_q - p_o)).norm(), 1e-12);
  EXPECT_LT((r.R_drift - G).norm(), 1e-12);
  EXPECT_LT((r.p_drift - g).norm(), 1e-12);
  // The query mapped by the drift lands where the pose graph's old pose and the relative pose put
  // it.
  const Eigen::Vector3d p_q_pg = request.p_w_b_old + request.R_w_b_old * r.p_old_query;
  EXPECT_LT((r.R_drift * p_q + r.p_drift - p_q_pg).norm(), 1e-12);
  EXPECT_NEAR(r.relative_yaw_deg,
              vins::estimator::nearestYawRad(R_q * R_o.transpose()) * 180.0 / M_PI, 1e-12);
}

TEST(RelocalizationMath, NearestYawOfAPureYawIsItsAngle) {
  for (double deg : {-179.0, -90.0, -3.0, 0.0, 45.0, 170.0}) {
    EXPECT_NEAR(vins::estimator::nearestYawRad(yawRotation(deg)) * 180.0 / M_PI, deg, 1e-9);
  }
}

/// The loop of the test: the old keyframe was at the query's true pose moved by (old_in_query).
struct LoopSetup {
  Eigen::Isometry3d T_query_old = Eigen::Isometry3d::Identity();  ///< true old pose in the query
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();  ///< pose graph world = G * truth + g
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  double pixel_noise_px = 0.5;
  int max_points = 1000;
  double query_after_s = 6.0;  ///< the first keyframe this long after the start is the query
};

/// What the relocalization hook saw and sent.
struct LoopRecord {
  std::optional<RelocalizationRequest> sent;
  Eigen::Isometry3d T_truth_old = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_truth_query = Eigen::Isometry3d::Identity();
  std::optional<RelocalizationResult> result;
  int64_t result_frame_ns = 0;
  // The estimator's VIO world against the truth (4-DOF) at the query, from its own pose.
  Eigen::Isometry3d T_truth_vio = Eigen::Isometry3d::Identity();
  // For comparison: the old body pose from a PnP of the same matches against the window's points
  // at the request (what the pose graph's 3D-2D check gives), as the query in the old frame.
  std::optional<Eigen::Isometry3d> T_old_query_pnp;
};

/// PnP (OpenCV, iterative) of the old camera from world points and normalized observations;
/// returns the old body pose in that world.
std::optional<Eigen::Isometry3d> pnpBodyPose(const std::vector<Eigen::Vector3d>& p_w,
                                             const std::vector<Eigen::Vector2d>& norm,
                                             const Eigen::Isometry3d& T_b_c,
                                             const Eigen::Isometry3d& T_w_b_guess) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (std::size_t i = 0; i < p_w.size(); ++i) {
    object.emplace_back(p_w[i].x(), p_w[i].y(), p_w[i].z());
    image.emplace_back(norm[i].x(), norm[i].y());
  }
  const Eigen::Isometry3d T_c_w_guess = (T_w_b_guess * T_b_c).inverse();
  cv::Mat R_guess, rvec, tvec(3, 1, CV_64F);
  cv::eigen2cv(Eigen::Matrix3d(T_c_w_guess.linear()), R_guess);
  cv::Rodrigues(R_guess, rvec);
  for (int k = 0; k < 3; ++k) tvec.at<double>(k) = T_c_w_guess.translation()[k];
  if (!cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, true,
                    cv::SOLVEPNP_ITERATIVE)) {
    return std::nullopt;
  }
  cv::Mat R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R;
  cv::cv2eigen(R_cv, R);
  Eigen::Isometry3d T_c_w = Eigen::Isometry3d::Identity();
  T_c_w.linear() = R;
  T_c_w.translation() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return T_c_w.inverse() * T_b_c.inverse();
}

vins_test::SimRunOptions loopRun(const LoopSetup& setup, LoopRecord* record) {
  vins_test::SimRunOptions o;
  o.preset = "short";
  o.duration_s = 12.0;
  o.num_interior_landmarks = 300;
  const vins::sim::SimTrajectory traj = vins::sim::makePreset(o.preset, o.seed, "");
  const Eigen::Isometry3d T_b_c = vins::sim::eurocCam0TBodyCamera();
  auto rng = std::make_shared<std::mt19937>(5);
  o.after_frame = [record](const Estimator& est, const vins::tracker::FeatureFrame& frame) {
    if (est.lastRelocalization() && !record->result) {
      record->result = est.lastRelocalization();
      record->result_frame_ns = frame.t_ns;
    }
  };
  o.relocalization = [=](const Estimator& est, const std::vector<Eigen::Vector3d>& landmarks)
      -> std::optional<RelocalizationRequest> {
    if (record->sent || !est.tracking() || est.frameCount() < 2) return std::nullopt;
    if (est.lastMarginalization() != Estimator::Marginalization::kOld) return std::nullopt;
    const int k = est.frameCount() - 2;  // the keyframe the node hands to the pose graph
    const vins::estimator::NavState query = est.windowState(k);
    if (query.t_ns < traj.start_ns + static_cast<int64_t>(setup.query_after_s * 1e9)) {
      return std::nullopt;
    }
    const vins::sim::TrajectoryState truth = traj.spline.evaluateNs(query.t_ns);
    record->T_truth_query = vins_test::bodyPose(truth);
    record->T_truth_old = record->T_truth_query * setup.T_query_old;
    // The VIO world in the truth's, 4-DOF, from the query's estimated pose.
    const Eigen::Matrix3d R_est = query.q_w_b.toRotationMatrix();
    const double yaw = vins::estimator::nearestYawRad(truth.q_w_b.toRotationMatrix() *
                                                      R_est.transpose());
    record->T_truth_vio.linear() = yawRotation(yaw * 180.0 / M_PI);
    record->T_truth_vio.translation() = truth.p_w_b - record->T_truth_vio.linear() * query.p_w_b;

    RelocalizationRequest request;
    request.query_t_ns = query.t_ns;
    request.match_index = 7;
    request.R_w_b_old = setup.G * record->T_truth_old.linear();
    request.p_w_b_old = setup.G * record->T_truth_old.translation() + setup.g;
    const Eigen::Isometry3d T_c_w_old = (record->T_truth_old * T_b_c).inverse();
    std::normal_distribution<double> noise(0.0, setup.pixel_noise_px);
    std::vector<Eigen::Vector3d> pnp_points;
    std::vector<Eigen::Vector2d> pnp_norm;
    for (const vins::estimator::KeyframePoint& kp : est.keyframePoints(k)) {
      if (static_cast<int>(request.points.size()) >= setup.max_points) break;
      const Eigen::Vector3d X = T_c_w_old * landmarks.at(static_cast<std::size_t>(kp.id));
      if (X.z() < 0.3) continue;
      const double u = 460.0 * X.x() / X.z() + 376.0 + noise(*rng);
      const double v = 460.0 * X.y() / X.z() + 240.0 + noise(*rng);
      if (u < 0 || u > 751 || v < 0 || v > 479) continue;
      request.points.push_back({kp.id, Eigen::Vector2d((u - 376.0) / 460.0, (v - 240.0) / 460.0)});
      pnp_points.push_back(kp.p_w);
      pnp_norm.push_back(request.points.back().old_norm);
    }
    Eigen::Isometry3d T_vio_query = Eigen::Isometry3d::Identity();
    T_vio_query.linear() = R_est;
    T_vio_query.translation() = query.p_w_b;
    if (const auto T_vio_old = pnpBodyPose(pnp_points, pnp_norm, T_b_c, T_vio_query)) {
      record->T_old_query_pnp = T_vio_old->inverse() * T_vio_query;
    }
    record->sent = request;
    return request;
  };
  return o;
}

TEST(EstimatorRelocalization, RecoversTheLoopsRelativePoseAndTheDrift) {
  LoopSetup setup;
  setup.T_query_old.linear() =
      Eigen::AngleAxisd(6.0 * M_PI / 180.0, Eigen::Vector3d(0.2, 0.3, 1.0).normalized())
          .toRotationMatrix();
  setup.T_query_old.translation() = Eigen::Vector3d(0.25, -0.15, 0.08);
  setup.G = yawRotation(-12.0);
  setup.g = Eigen::Vector3d(0.4, 0.9, -0.05);
  LoopRecord record;
  const vins_test::SimRunOptions o = loopRun(setup, &record);
  const vins_test::SimRunResult run =
      vins_test::runOnSimulation(vins_test::simEstimatorParams(), {}, o);
  ASSERT_TRUE(run.initialized_ns.has_value());
  EXPECT_EQ(run.failures, 0);
  ASSERT_TRUE(record.sent.has_value());
  ASSERT_TRUE(record.result.has_value()) << "the request was not used in a solve";
  const RelocalizationResult& r = *record.result;
  EXPECT_EQ(r.query_t_ns, record.sent->query_t_ns);
  EXPECT_EQ(r.match_index, 7);
  EXPECT_GE(r.terms, 30);
  EXPECT_LE(r.terms, static_cast<int>(record.sent->points.size()));

  // The loop's relative pose: the query in the old body frame.
  const Eigen::Isometry3d T_old_query_true = setup.T_query_old.inverse();
  const double rel_t_err = (r.p_old_query - T_old_query_true.translation()).norm();
  const double rel_r_err = angleDeg(r.R_old_query * T_old_query_true.linear().transpose());
  std::printf("relocalization: %d terms, relative pose error %.4f m %.4f deg\n", r.terms,
              rel_t_err, rel_r_err);
  EXPECT_LT(rel_t_err, 0.02);
  EXPECT_LT(rel_r_err, 0.3);
  ASSERT_TRUE(record.T_old_query_pnp.has_value());
  const double pnp_t_err =
      (record.T_old_query_pnp->translation() - T_old_query_true.translation()).norm();
  const double pnp_r_err =
      angleDeg(record.T_old_query_pnp->linear() * T_old_query_true.linear().transpose());
  std::printf("PnP of the same matches on the window's points: %.4f m %.4f deg\n", pnp_t_err,
              pnp_r_err);
  // The window's solve beats the PnP the pose graph would keep (here 6 mm against 26 mm).
  EXPECT_LT(rel_t_err, pnp_t_err);
  EXPECT_LT(rel_r_err, pnp_r_err);

  // The drift VIO -> pose graph: G T_truth_vio (the estimator's own 4-DOF error included).
  const Eigen::Matrix3d R_drift_true = setup.G * record.T_truth_vio.linear();
  const Eigen::Vector3d p_drift_true = setup.G * record.T_truth_vio.translation() + setup.g;
  const double drift_yaw_err = angleDeg(r.R_drift * R_drift_true.transpose());
  // Compare where the drift puts the query (a position near the loop, not the origin far away).
  const Eigen::Vector3d p_query_vio =
      record.T_truth_vio.inverse() * record.T_truth_query.translation();
  const double drift_t_err =
      ((r.R_drift * p_query_vio + r.p_drift) - (R_drift_true * p_query_vio + p_drift_true)).norm();
  std::printf("relocalization: drift error %.4f deg, %.4f m at the query\n", drift_yaw_err,
              drift_t_err);
  EXPECT_LT(drift_yaw_err, 0.5);
  EXPECT_LT(drift_t_err, 0.05);
}

TEST(EstimatorRelocalization, UnusableRequestsAreCountedAndIgnored) {
  vins_test::SimRunOptions o;
  o.preset = "short";
  o.duration_s = 8.0;
  int sent = 0;
  bool initializing_sent = false;
  o.relocalization = [&](const Estimator& est, const std::vector<Eigen::Vector3d>&)
      -> std::optional<RelocalizationRequest> {
    RelocalizationRequest request;
    if (!est.tracking()) {
      if (initializing_sent || est.frameCount() < 3) return std::nullopt;
      initializing_sent = true;  // while initializing: dropped
      request.query_t_ns = est.windowState(0).t_ns;
      request.points.push_back({1, Eigen::Vector2d::Zero()});
      return request;
    }
    if (sent >= 2) return std::nullopt;
    ++sent;
    if (sent == 1) {
      request.query_t_ns = 1;  // no such frame in the window
    } else {
      request.query_t_ns = est.windowState(est.frameCount() - 2).t_ns;
      for (int64_t id = -5; id < 0; ++id) request.points.push_back({id, Eigen::Vector2d::Zero()});
    }
    return request;
  };
  std::optional<Estimator::RelocalizationStats> stats;
  o.after_frame = [&](const Estimator& est, const vins::tracker::FeatureFrame&) {
    EXPECT_FALSE(est.lastRelocalization().has_value());
    stats = est.relocalizationStats();
  };
  const vins_test::SimRunResult run =
      vins_test::runOnSimulation(vins_test::simEstimatorParams(), {}, o);
  ASSERT_TRUE(run.initialized_ns.has_value());
  ASSERT_TRUE(stats.has_value());
  EXPECT_TRUE(initializing_sent);
  EXPECT_EQ(stats->requests, 3);
  EXPECT_EQ(stats->not_tracking, 1);
  EXPECT_EQ(stats->query_not_in_window, 1);
  EXPECT_EQ(stats->too_few_terms, 1);  // unknown ids: no term
  EXPECT_EQ(stats->used, 0);
}

TEST(EstimatorRelocalization, DoesNotDegradeTheOdometry) {
  // The same run with and without one relocalization: the newest-state errors stay alike.
  LoopSetup setup;
  setup.T_query_old.translation() = Eigen::Vector3d(0.1, 0.05, 0.0);
  setup.query_after_s = 5.0;
  LoopRecord record;
  vins_test::SimRunOptions o = loopRun(setup, &record);
  const vins_test::SimRunResult with =
      vins_test::runOnSimulation(vins_test::simEstimatorParams(), {}, o);
  o.relocalization = nullptr;
  o.after_frame = nullptr;
  const vins_test::SimRunResult without =
      vins_test::runOnSimulation(vins_test::simEstimatorParams(), {}, o);
  ASSERT_TRUE(record.result.has_value());
  const double ate_with = vins_test::ateOf(with);
  const double ate_without = vins_test::ateOf(without);
  std::printf("ATE (4-DOF) with one relocalization %.4f m, without %.4f m\n", ate_with,
              ate_without);
  EXPECT_EQ(with.failures, 0);
  EXPECT_LT(ate_with, ate_without * 1.1 + 0.002);
}

}  // namespace
