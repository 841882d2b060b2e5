// Rolling shutter end to end: generated features read row by row (the harness's
// rolling_shutter_tr_s: row v of a frame at stamp + td + tr (v - rows/2) / rows, the estimator's
// and VINS-Mono's convention), fed to the sliding window with rolling_shutter on or off.
//
// The window starts from the true states (EstimatorOptions::external_initializer), so the numbers
// measure the window's model only: the visual-inertial initialization, like the original's,
// ignores the readout, and on some seeds (fast, seed 3) it starts from a scale 10x off on this data
// and swamps the comparison.
//
// Measured (Release, fast preset, 10 s, tr = 30 ms; seeds 1 2 4 5; ATE position + yaw; the
// short preset's in the first test):
//   global-shutter data, rolling_shutter off          14.1 12.6 14.4 25.4 mm
//   global-shutter data, rolling_shutter on, tr = 0   14.4 13.1 14.5 28.2 mm
//   30 ms data, rolling_shutter off                   95.7  163  202  202 mm
//   30 ms data, rolling_shutter on, tr = 30 ms        35.3 20.4 27.8 44.1 mm
//   the same with exact image velocities              20.6 10.5 15.1 18.8 mm
// The gap to the global-shutter level with the tracker's velocities is theirs: the previous
// interval's velocity lags the feature by 1.5 frames (150 ms at 10 Hz) at 2 rad/s, and its error
// times the row time (up to 15 ms) is a pixel-level error of the corrected observation.
// With estimate_td, a true td of 5 ms on 30 ms data (seeds 1 2 4 5): 4.98 5.45 4.86 4.87 ms with
// exact velocities, 5.23 4.10 4.12 6.69 ms with the tracker's, and 1.92 7.19 -1.35 -1.27 ms with
// rolling_shutter off (exact velocities).
// A convention mismatch is caught: features generated with the first row at the frame time (the
// readout tr/2 = 15 ms late against the estimator's middle row) give 89-202 mm with
// rolling_shutter on in the first test and td = 20.3 ms (5 + 15) in the third.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "estimator_sim_harness.h"

namespace {

using vins::estimator::EstimatorOptions;
using vins::estimator::EstimatorParams;
using vins::estimator::NavState;

constexpr double kReadoutS = 0.030;

struct Case {
  const char* preset = "fast";
  uint32_t seed = 1;
  double data_tr_s = 0.0;   ///< readout of the generated features
  double td_true_s = 0.0;
  bool rolling_shutter = false;  ///< the estimator's
  double tr_s = 0.0;             ///< the estimator's rolling_shutter_tr
  bool estimate_td = false;
  bool exact_velocity = false;
};

struct Outcome {
  double ate_m = 0.0;
  double td_s = 0.0;
  vins_test::SimRunResult run;
};

/// 10 s of the preset; the window is started from the true states (zero biases) at stamp + td.
Outcome runCase(const Case& c) {
  vins_test::SimRunOptions o;
  o.preset = c.preset;
  o.seed = c.seed;
  o.duration_s = 10.0;
  o.rolling_shutter_tr_s = c.data_tr_s;
  o.td_true_s = c.td_true_s;
  o.exact_velocity = c.exact_velocity;
  EstimatorParams p = vins_test::simEstimatorParams();
  p.rolling_shutter = c.rolling_shutter;
  p.rolling_shutter_tr_s = c.tr_s;
  p.estimate_td = c.estimate_td;
  const vins::sim::SimTrajectory traj = vins::sim::makePreset(o.preset, o.seed);
  const int64_t td_ns = static_cast<int64_t>(std::llround(c.td_true_s * 1e9));
  EstimatorOptions opts;
  opts.external_initializer = [&traj, td_ns](const std::vector<int64_t>& stamps) {
    return std::optional<std::vector<NavState>>(vins_test::trueStates(traj, stamps, td_ns));
  };
  Outcome out;
  out.run = vins_test::runOnSimulation(p, opts, o);
  out.ate_m = vins_test::ateOf(out.run);
  out.td_s = out.run.td_s;
  std::cout << c.preset << " seed " << c.seed << ", data tr " << c.data_tr_s * 1e3 << " ms, td "
            << c.td_true_s * 1e3 << " ms; estimator rolling_shutter " << c.rolling_shutter
            << " tr " << c.tr_s * 1e3 << " ms, estimate_td " << c.estimate_td
            << (c.exact_velocity ? ", exact velocities" : ", tracker velocities") << ": ATE "
            << out.ate_m * 1e3 << " mm, td " << out.td_s * 1e3 << " ms, "
            << out.run.estimates.size() << " frames, failures " << out.run.failures << "\n";
  return out;
}

void expectTracked(const Outcome& o) {
  EXPECT_GT(o.run.estimates.size(), 80u);
  EXPECT_EQ(o.run.failures, 0);
}

TEST(EstimatorRollingShutter, ModellingTheReadoutCutsTheTrajectoryError) {
  // fast (up to 2 rad/s): a 30 ms readout moves the top and bottom rows ~14 px against the middle
  // one; short turns at up to 1 rad/s.
  struct Run {
    const char* preset;
    uint32_t seed;
    double max_ratio;  ///< on / off
  };
  // Measured on / off: fast 0.37 0.13 0.14 0.22 (seeds 1 2 4 5; 0.44 on seed 3, whose ATE is
  // 331 mm off, 147 mm on), short 0.27 0.37 0.60 (seeds 1 2 3).
  for (const Run& r : {Run{"fast", 1, 0.5}, Run{"fast", 2, 0.5}, Run{"short", 1, 0.7}}) {
    SCOPED_TRACE(std::string(r.preset) + " seed " + std::to_string(r.seed));
    Case c;
    c.preset = r.preset;
    c.seed = r.seed;
    c.data_tr_s = kReadoutS;
    const Outcome off = runCase(c);
    c.rolling_shutter = true;
    c.tr_s = kReadoutS;
    const Outcome on = runCase(c);
    expectTracked(off);
    expectTracked(on);
    // Measured: off 76-202 mm, on 20-54 mm (global-shutter data: 13-38 mm).
    EXPECT_GT(off.ate_m, 0.070);
    EXPECT_LT(on.ate_m, 0.060);
    EXPECT_LT(on.ate_m, r.max_ratio * off.ate_m);
  }
}

TEST(EstimatorRollingShutter, OnGlobalShutterDataAZeroReadoutDoesNoHarm) {
  // The timed factor with tr = 0 and td held is the plain factor's model; only the solver's
  // path differs. Measured on / off: 1.02 1.04 1.01 1.11 (seeds 1 2 4 5).
  Case c;
  const Outcome off = runCase(c);
  c.rolling_shutter = true;
  const Outcome on = runCase(c);
  expectTracked(off);
  expectTracked(on);
  EXPECT_LT(off.ate_m, 0.030);
  EXPECT_LT(on.ate_m, 1.25 * off.ate_m + 0.001);
}

TEST(EstimatorRollingShutter, RecoversTheTimeOffsetOnRollingShutterData) {
  // td = 5 ms and a 30 ms readout, estimate_td from 0 with exact image velocities (so that the
  // test measures the factor's timing model, not the tracker's velocity).
  Case c;
  c.data_tr_s = kReadoutS;
  c.td_true_s = 0.005;
  c.estimate_td = true;
  c.exact_velocity = true;
  c.rolling_shutter = true;
  c.tr_s = kReadoutS;
  const Outcome on = runCase(c);
  // Negative control: the readout ignored, td absorbs part of it (measured errors 2.2-6.4 ms).
  c.rolling_shutter = false;
  c.tr_s = 0.0;
  const Outcome off = runCase(c);
  expectTracked(on);
  expectTracked(off);
  // Measured td errors -0.14..+0.45 ms (seeds 1 2 4 5); ATE 14-21 mm, the global-shutter level.
  EXPECT_NEAR(on.td_s, c.td_true_s, 1.0e-3);
  EXPECT_LT(on.ate_m, 0.035);
  EXPECT_GT(std::abs(off.td_s - c.td_true_s), 1.5e-3);
  EXPECT_GT(off.ate_m, 2.0 * on.ate_m);
}

}  // namespace
