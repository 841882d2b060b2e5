// The initialization report on generated features and IMU (no rendering): what it
// records, and the accuracy of the visual-inertial initialization from a moving start against
// fixed targets (within 3 s of motion, scale < 3 %, gravity < 1 deg, gyroscope bias
// < 0.005 rad/s, velocity < 0.1 m/s RMS), with the definitions of scripts/vins_init_report.py.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <numeric>

#include "estimator_sim_harness.h"
#include "init_report_metrics.h"

namespace vins::estimator {
namespace {

TEST(EstimatorInitReport, RecordsTheTriesAndTheWindow) {
  vins_test::SimRunOptions o;
  o.preset = "short";
  o.duration_s = 5.0;
  const vins_test::SimRunResult r = vins_test::runOnSimulation(vins_test::simEstimatorParams(), EstimatorOptions{}, o);
  ASSERT_EQ(r.initializations.size(), 1u);
  const InitializationReport& rep = r.initializations.front();
  const int window = EstimatorParams{}.window_size + 1;
  EXPECT_EQ(rep.index, 1);
  EXPECT_FALSE(rep.external);
  EXPECT_EQ(rep.t_ns, *r.initialized_ns);
  ASSERT_EQ(static_cast<int>(rep.aligned.size()), window);
  ASSERT_EQ(static_cast<int>(rep.optimized.size()), window);
  for (int i = 0; i < window; ++i) {
    EXPECT_EQ(rep.aligned[static_cast<std::size_t>(i)].t_ns,
              rep.optimized[static_cast<std::size_t>(i)].t_ns);
    if (i > 0) {
      EXPECT_GT(rep.aligned[static_cast<std::size_t>(i)].t_ns,
                rep.aligned[static_cast<std::size_t>(i - 1)].t_ns);
    }
  }
  EXPECT_EQ(rep.aligned.back().t_ns, rep.t_ns);
  // The alignment puts body 0 at the origin with zero yaw; the optimization then moves it.
  EXPECT_LT(rep.aligned.front().p_w_b.norm(), 1e-9);
  EXPECT_GT((rep.optimized.back().p_w_b - rep.aligned.back().p_w_b).norm(), 0.0);
  // Every try but the last was rejected, each rejection counted once.
  int rejected = 0;
  for (const auto& [reason, count] : rep.rejection_counts) rejected += count;
  EXPECT_EQ(rep.tries, rejected + 1);
  EXPECT_EQ(static_cast<int>(rep.rejections.size()), std::min<int>(rejected, 64));
  EXPECT_GT(rep.scale, 0.0);
  EXPECT_NEAR(rep.gravity_norm_linear, 9.81, 1.0);
  EXPECT_GE(rep.imu_excitation, EstimatorOptions{}.min_imu_excitation);
  EXPECT_GE(rep.sfm_reference_frame, 0);
  EXPECT_GE(rep.alignment_frames, window);
  EXPECT_EQ(rep.first_frame_ns, rep.initializing_since_ns);
  EXPECT_LE(rep.first_frame_ns, rep.aligned.front().t_ns);
  // The bias the window starts from is the alignment's.
  for (const NavState& x : rep.aligned) EXPECT_EQ(x.bg, rep.bg);
}

TEST(EstimatorInitReport, ExternalInitializerTriesAreCounted) {
  // An external initializer that declines twice: three tries, two kExternalDeclined.
  vins_test::SimRunOptions o;
  o.duration_s = 4.0;
  const vins::sim::SimTrajectory traj = vins::sim::makePreset(o.preset, o.seed);
  int calls = 0;
  EstimatorOptions opts;
  opts.external_initializer = [&](const std::vector<int64_t>& stamps) {
    if (++calls <= 2) return std::optional<std::vector<NavState>>();
    return std::optional<std::vector<NavState>>(vins_test::trueStates(traj, stamps));
  };
  const vins_test::SimRunResult r = vins_test::runOnSimulation(vins_test::simEstimatorParams(), opts, o);
  ASSERT_EQ(r.initializations.size(), 1u);
  const InitializationReport& rep = r.initializations.front();
  EXPECT_TRUE(rep.external);
  EXPECT_EQ(rep.tries, 3);
  ASSERT_EQ(rep.rejection_counts.size(), 1u);
  EXPECT_EQ(rep.rejection_counts.at(InitRejection::kExternalDeclined), 2);
  ASSERT_EQ(rep.rejections.size(), 2u);
  EXPECT_LT(rep.rejections[0].t_ns, rep.rejections[1].t_ns);
  const vins_test::InitMetrics m = vins_test::initMetrics(rep, rep.aligned, r);
  EXPECT_LT(std::abs(m.scale_error_pct), 1e-6);
  EXPECT_LT(m.velocity_rms, 1e-9);
}

struct Target {
  const char* preset;
  double duration_s;
};

/// Generated data like the rendered sequences': the tracker's sub-pixel noise (0.1 px: the
/// SfM windows then jitter by 0.3-0.6 mm after a Sim(3) fit, as on /tmp/seq_* with the real
/// tracker, 0.2-0.8 mm) and an accelerometer bias that starts at zero and walks
/// (vins_sim_generate's IMU). The harness' defaults (0.5 px on walls 4-5 m away, a 0.037 m/s^2
/// initial bias) are harsher: see ScaleGateWaitsForAnInformativeWindow.
vins_test::SimRunOptions renderedLike(const Target& target) {
  vins_test::SimRunOptions o;
  o.preset = target.preset;
  o.duration_s = target.duration_s;
  o.shared_data_dir = VINS_SHARED_DATA_DIR;
  o.pixel_noise_px = 0.1;
  o.initial_accel_bias.setZero();
  const std::string name = target.preset;
  if (name == "v101" || name == "mh01") o.num_landmarks = 4000;  // the replays' halls are larger
  return o;
}

/// The inverse-scale alignment (ScaleFormulation::kInverseScale); the default is the original's.
EstimatorOptions inverseScale() {
  EstimatorOptions opts;
  opts.alignment_formulation = ScaleFormulation::kInverseScale;
  return opts;
}

bool replayAvailable(const Target& target) {
  const std::string name = target.preset;
  if (name != "v101" && name != "mh01") return true;
  return std::filesystem::exists(std::string(VINS_SHARED_DATA_DIR) + "/euroc_gt");
}

TEST(EstimatorInitReport, MeetsTheIssueTargetsFromAMovingStart) {
  for (const Target& target :
       {Target{"short", 6.0}, Target{"fast", 6.0}, Target{"v101", 12.0}, Target{"mh01", 14.0}}) {
    SCOPED_TRACE(target.preset);
    if (!replayAvailable(target)) {
      std::cout << target.preset << ": skipped (no " << VINS_SHARED_DATA_DIR << "/euroc_gt)\n";
      continue;
    }
    const vins_test::SimRunResult r =
        vins_test::runOnSimulation(vins_test::simEstimatorParams(), inverseScale(), renderedLike(target));
    ASSERT_FALSE(r.initializations.empty()) << "never initialized";
    const InitializationReport& rep = r.initializations.front();
    const vins_test::InitMetrics aligned = vins_test::initMetrics(rep, rep.aligned, r);
    const vins_test::InitMetrics optimized = vins_test::initMetrics(rep, rep.optimized, r);
    std::cout << target.preset << ": " << rep.tries << " tries, scale " << rep.scale << " +- "
              << 100.0 * rep.scale_rel_std << " %\n  aligned:   " << aligned
              << "\n  optimized: " << optimized << "\n";
    EXPECT_EQ(r.failures, 0);
    EXPECT_LT(aligned.delay_s, 3.0);
    EXPECT_LT(std::abs(aligned.scale_error_pct), 3.0);
    EXPECT_LT(aligned.gravity_deg_max, 1.0);
    EXPECT_LT(aligned.gyro_bias_err_max, 0.005);
    EXPECT_LT(aligned.velocity_rms, 0.1);
  }
}

TEST(EstimatorInitReport, TheOriginalFormulationMissesTheScaleOnShort) {
  // The same data through the original linear alignment (the default; scale on the SfM
  // displacements): their noise shrinks its scale (regression dilution) beyond the target.
  const vins_test::SimRunResult r = vins_test::runOnSimulation(vins_test::simEstimatorParams(), EstimatorOptions{},
                                                               renderedLike(Target{"short", 6.0}));
  ASSERT_FALSE(r.initializations.empty());
  const InitializationReport& rep = r.initializations.front();
  const vins_test::InitMetrics m = vins_test::initMetrics(rep, rep.aligned, r);
  std::cout << "short, original formulation: " << m << "\n";
  EXPECT_LT(m.scale_error_pct, -3.0);
}

TEST(EstimatorInitReport, ScaleGateWaitsForAnInformativeWindow) {
  // The harness' harsh defaults (0.5 px, 0.037 m/s^2 initial accelerometer bias), short seed 3:
  // its first window's scale is uncertain (~10 %). With max_scale_rel_std 0.1 the tries are
  // rejected (kScaleUncertain, counted in the report) until a window carries enough
  // information; the scale accepted then meets the target, later than 3 s.
  vins_test::SimRunOptions o;
  o.preset = "short";
  o.seed = 3;
  o.duration_s = 6.0;
  EstimatorOptions opts = inverseScale();
  opts.max_scale_rel_std = 0.1;
  const vins_test::SimRunResult r = vins_test::runOnSimulation(vins_test::simEstimatorParams(), opts, o);
  ASSERT_FALSE(r.initializations.empty());
  const InitializationReport& rep = r.initializations.front();
  const vins_test::InitMetrics m = vins_test::initMetrics(rep, rep.aligned, r);
  std::cout << "short seed 3, gate 10 %: " << rep.tries << " tries, scale +- "
            << 100.0 * rep.scale_rel_std << " %: " << m << "\n";
  ASSERT_TRUE(rep.rejection_counts.count(InitRejection::kScaleUncertain));
  EXPECT_GT(rep.rejection_counts.at(InitRejection::kScaleUncertain), 0);
  EXPECT_EQ(rep.rejections.back().reason, InitRejection::kScaleUncertain);
  EXPECT_NE(rep.rejections.back().detail.find("%"), std::string::npos);
  EXPECT_LE(rep.scale_rel_std, 0.1);
  EXPECT_LT(std::abs(m.scale_error_pct), 3.0);
  // Without the gate the first window is taken.
  const vins_test::SimRunResult ungated =
      vins_test::runOnSimulation(vins_test::simEstimatorParams(), inverseScale(), o);
  ASSERT_FALSE(ungated.initializations.empty());
  EXPECT_EQ(ungated.initializations.front().tries, 1);
  EXPECT_GT(ungated.initializations.front().scale_rel_std, 0.1);
  EXPECT_LT(ungated.initializations.front().t_ns, rep.t_ns);
}

}  // namespace
}  // namespace vins::estimator
