// Motion fault cases on generated features and IMU: a pure-rotation segment (the body
// stays in place and keeps turning: no new triangulation) and a 30 s hover (no motion at all: no
// parallax, no excitation). Neither must reset or diverge; the estimate must stay still where the
// body is still.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>

#include "estimator_sim_harness.h"
#include "vins/sim/motion_edit.h"

namespace vins::estimator {
namespace {

constexpr int64_t kSecond = 1'000'000'000;
/// The re-sampled spline blends over two knots (0.1 s): the hold is exact from 0.2 s after the
/// 1 s ramp to 0.2 s before the next one.
constexpr int64_t kSplineSettleNs = 200'000'000;
constexpr int64_t kHoldStartNs = kSecond + kSplineSettleNs;
constexpr int64_t kStallStartNs = 6 * kSecond;  ///< from the preset's start

double at(int64_t t_ns) { return 1e-9 * static_cast<double>(t_ns - vins::sim::kPresetStartNs); }

/// What a stall run did inside the window where the true position is constant.
struct HoldMetrics {
  int frames = 0;
  double max_true_speed_m_s = 0.0;  ///< of the truth: ~0 in a real hold
  double max_true_rate_rad_s = 0.0;
  double max_speed_m_s = 0.0;    ///< largest estimated speed
  double position_spread_m = 0.0;  ///< largest distance of an estimate from the first one
  double max_rate_error_deg = 0.0;  ///< largest orientation error change vs the first frame
};

HoldMetrics holdMetrics(const vins_test::SimRunResult& r, int64_t from_ns, int64_t to_ns) {
  HoldMetrics m;
  const NavState* first = nullptr;
  const vins::sim::TrajectoryState* first_truth = nullptr;
  for (std::size_t i = 0; i < r.estimates.size(); ++i) {
    const NavState& s = r.estimates[i];
    if (s.t_ns < from_ns || s.t_ns > to_ns) continue;
    if (first == nullptr) {
      first = &s;
      first_truth = &r.truth[i];
    }
    ++m.frames;
    m.max_true_speed_m_s = std::max(m.max_true_speed_m_s, r.truth[i].v_w.norm());
    m.max_true_rate_rad_s = std::max(m.max_true_rate_rad_s, r.truth[i].omega_b.norm());
    m.max_speed_m_s = std::max(m.max_speed_m_s, s.v_w.norm());
    m.position_spread_m = std::max(m.position_spread_m, (s.p_w_b - first->p_w_b).norm());
    // Orientation drift relative to the first hold frame, the truth's change removed.
    const Eigen::Quaterniond d_est = first->q_w_b.conjugate() * s.q_w_b;
    const Eigen::Quaterniond d_true = first_truth->q_w_b.conjugate() * r.truth[i].q_w_b;
    m.max_rate_error_deg = std::max(
        m.max_rate_error_deg, Eigen::AngleAxisd(d_true.conjugate() * d_est).angle() * 180.0 / M_PI);
  }
  return m;
}

void print(const char* name, const vins_test::SimRunResult& r, const HoldMetrics& m) {
  std::cout << "[ metric ] " << name << ": " << r.estimates.size() << " tracked frames, "
            << r.resets.size() << " resets, " << r.initializations.size()
            << " initializations, ATE (pos + yaw) " << vins_test::ateOf(r) << " m; in the hold: "
            << m.frames << " frames, max speed " << m.max_speed_m_s << " m/s, position spread "
            << m.position_spread_m << " m, orientation drift " << m.max_rate_error_deg << " deg\n";
  for (const auto& x : r.resets) std::cout << "  reset at " << at(x.t_ns) << " s\n";
}

/// Runs the short preset with a stall of @p kind from 6 s, holding for @p hold_s, for
/// @p duration_s of data; fills @p m with the metrics of the exact hold.
vins_test::SimRunResult runWithStall(vins::sim::StallKind kind, double hold_s, double duration_s,
                                     const char* name, HoldMetrics* m) {
  const int64_t t0 = vins::sim::kPresetStartNs + kStallStartNs;
  vins_test::SimRunOptions o;
  o.duration_s = duration_s;
  o.trajectory_edit = [&](const vins::sim::SimTrajectory& t) {
    return vins::sim::withStall(t, kind, t0, hold_s);
  };
  vins_test::SimRunResult r =
      vins_test::runOnSimulation(vins_test::simEstimatorParams(), EstimatorOptions{}, o);
  const int64_t hold_ns = static_cast<int64_t>(hold_s * 1e9);
  *m = holdMetrics(r, t0 + kHoldStartNs, t0 + kSecond + hold_ns - kSplineSettleNs);
  print(name, r, *m);
  return r;
}

/// The checks both cases share: never reset, tracked, the estimate still where the body is.
void expectStill(const vins_test::SimRunResult& r, const HoldMetrics& m, int min_frames,
                 double max_spread_m) {
  EXPECT_TRUE(r.resets.empty());
  ASSERT_TRUE(r.initialized_ns.has_value());
  EXPECT_GE(m.frames, min_frames);
  EXPECT_LT(vins_test::ateOf(r), 0.05);
  EXPECT_LT(m.max_speed_m_s, 0.06);
  EXPECT_LT(m.position_spread_m, max_spread_m);
  EXPECT_LT(m.max_rate_error_deg, 0.5);
}

}  // namespace

TEST(EstimatorMotion, PureRotationSegment) {
  // From 6 s the body slows to a stop over 1 s, turns in place for 5 s at the preset's rates (up
  // to 1 rad/s about the IMU; the camera, 6 cm off, moves a little), then flies on.
  HoldMetrics m;
  const vins_test::SimRunResult r =
      runWithStall(vins::sim::StallKind::kTranslation, 5.0, 16.0, "pure rotation, 5 s", &m);
  // The case is what it claims: the body still, turning fast.
  ASSERT_LT(m.max_true_speed_m_s, 1e-6);
  ASSERT_GT(m.max_true_rate_rad_s, 0.5);
  // Measured (seed 1): no reset, ATE 0.015 m, speed up to 0.023 m/s, spread 0.023 m, 0.12 deg.
  expectStill(r, m, 44, 0.06);
}

TEST(EstimatorMotion, ThirtySecondHover) {
  // From 6 s the body slows to a stop over 1 s and hovers, perfectly still, for 30 s, then flies
  // on: no parallax and no excitation for 30 s.
  HoldMetrics m;
  const vins_test::SimRunResult r =
      runWithStall(vins::sim::StallKind::kAll, 30.0, 45.0, "hover, 30 s", &m);
  ASSERT_LT(m.max_true_speed_m_s, 1e-6);
  ASSERT_LT(m.max_true_rate_rad_s, 1e-6);
  // Measured (seed 1): no reset, ATE 0.009 m, speed up to 0.027 m/s, spread 0.005 m, 0.08 deg.
  expectStill(r, m, 290, 0.03);
  // The flight after the hover is tracked too (the run goes on 7 s past the hold).
  EXPECT_GT(r.estimates.back().t_ns, vins::sim::kPresetStartNs + kStallStartNs + 38 * kSecond);
}

}  // namespace vins::estimator
