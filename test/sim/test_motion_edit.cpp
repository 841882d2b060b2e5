// withStall: the stopped part stands still during the hold, the rest keeps its timing, and the
// motion continues where it stopped.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "vins/sim/motion_edit.h"
#include "vins/sim/presets.h"

namespace vs = vins::sim;

namespace {
constexpr int64_t kSecond = 1'000'000'000;
/// Re-sampling the spline at its own knots smooths it by about dt^2 a / 6 (< 1 mm here).
constexpr double kResampleTolM = 5e-3;
constexpr double kResampleTolRad = 5e-3;

double angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a.conjugate() * b).angle();
}
}  // namespace

TEST(SimMotionEdit, WarpIsContinuousAndStopsForTheHold) {
  EXPECT_DOUBLE_EQ(vs::stallWarp(3.0, 6.0, 5.0, 1.0), 3.0);
  EXPECT_NEAR(vs::stallWarp(7.0, 6.0, 5.0, 1.0), 6.5, 1e-12);   // end of the ramp: half of it
  EXPECT_NEAR(vs::stallWarp(9.0, 6.0, 5.0, 1.0), 6.5, 1e-12);   // held
  EXPECT_NEAR(vs::stallWarp(13.0, 6.0, 5.0, 1.0), 7.0, 1e-12);  // after the ramp up
  EXPECT_NEAR(vs::stallWarp(15.0, 6.0, 5.0, 1.0), 9.0, 1e-12);  // lag = hold + ramp
  for (double t = 5.0; t < 14.0; t += 0.01) {  // monotone, slope within [0, 1]
    const double d = vs::stallWarp(t + 0.01, 6.0, 5.0, 1.0) - vs::stallWarp(t, 6.0, 5.0, 1.0);
    EXPECT_GE(d, -1e-12);
    EXPECT_LE(d, 0.01 + 1e-12);
  }
}

TEST(SimMotionEdit, PureRotationKeepsTurningInPlace) {
  const vs::SimTrajectory base = vs::makePreset("short", 1);
  const int64_t t0 = base.start_ns + 6 * kSecond;
  const vs::SimTrajectory rot = vs::withStall(base, vs::StallKind::kTranslation, t0, 5.0);
  EXPECT_EQ(rot.end_ns, base.end_ns);
  const Eigen::Vector3d held = rot.spline.evaluateNs(t0 + 1200 * 1'000'000).p_w_b;
  for (int64_t t = t0 + 1200'000'000; t <= t0 + 5800'000'000; t += 100'000'000) {
    const vs::TrajectoryState s = rot.spline.evaluateNs(t);
    EXPECT_LT((s.p_w_b - held).norm(), 1e-9);
    EXPECT_LT(s.v_w.norm(), 1e-9);
    // The orientation keeps the original's clock.
    EXPECT_LT(angle(s.q_w_b, base.spline.evaluateNs(t).q_w_b), kResampleTolRad);
  }
  // After the stall the position continues 6 s late (hold + ramp).
  const int64_t t = t0 + 9 * kSecond;
  EXPECT_LT((rot.spline.evaluateNs(t).p_w_b - base.spline.evaluateNs(t - 6 * kSecond).p_w_b).norm(),
            kResampleTolM);
  // Before the stall nothing changed.
  EXPECT_LT((rot.spline.evaluateNs(t0 - kSecond).p_w_b - base.spline.evaluateNs(t0 - kSecond).p_w_b)
                .norm(),
            kResampleTolM);
}

TEST(SimMotionEdit, HoverHoldsEverythingAndDelaysTheRest) {
  const vs::SimTrajectory base = vs::makePreset("short", 1);
  const int64_t t0 = base.start_ns + 6 * kSecond;
  const vs::SimTrajectory hover = vs::withStall(base, vs::StallKind::kAll, t0, 30.0);
  EXPECT_EQ(hover.end_ns, base.end_ns + 31 * kSecond);
  const vs::TrajectoryState held = hover.spline.evaluateNs(t0 + 1200'000'000);
  for (int64_t t = t0 + 1200'000'000; t <= t0 + 30800'000'000; t += 500'000'000) {
    const vs::TrajectoryState s = hover.spline.evaluateNs(t);
    EXPECT_LT((s.p_w_b - held.p_w_b).norm(), 1e-9);
    EXPECT_LT(angle(s.q_w_b, held.q_w_b), 1e-9);
    EXPECT_LT(s.v_w.norm() + s.omega_b.norm(), 1e-9);
  }
  const int64_t t = t0 + 35 * kSecond;
  const vs::TrajectoryState a = hover.spline.evaluateNs(t);
  const vs::TrajectoryState b = base.spline.evaluateNs(t - 31 * kSecond);
  EXPECT_LT((a.p_w_b - b.p_w_b).norm(), kResampleTolM);
  EXPECT_LT(angle(a.q_w_b, b.q_w_b), kResampleTolRad);
  // A stall that does not fit.
  EXPECT_THROW(vs::withStall(base, vs::StallKind::kTranslation, t0, 30.0), std::invalid_argument);
}
