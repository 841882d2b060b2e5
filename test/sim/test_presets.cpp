#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "test_util.h"
#include "vins/sim/imu.h"
#include "vins/sim/presets.h"
#include "vins/sim/so3.h"
#include "vins/sim/spline_fit.h"

namespace vins::sim {
namespace {

class SimProceduralPreset : public ::testing::TestWithParam<std::tuple<std::string, uint32_t>> {};

TEST_P(SimProceduralPreset, InsideTheHallAndMovingFromTheStart) {
  const auto& [name, seed] = GetParam();
  const SimTrajectory traj = makePreset(name, seed);
  const Hall hall;
  EXPECT_TRUE(traj.procedural);
  EXPECT_EQ(traj.start_ns, kPresetStartNs);
  EXPECT_LE(traj.end_ns, traj.spline.endNs());
  const double duration = 1e-9 * static_cast<double>(traj.end_ns - traj.start_ns);
  double vmin_1s = 1e9, wmin_1s = 1e9, vmax = 0.0, wmax = 0.0;
  for (double t = 0.0; t <= duration; t += 0.005) {
    const TrajectoryState s = traj.spline.evaluate(t);
    ASSERT_TRUE(hall.containsWithMargin(s.p_w_b)) << name << " leaves the hall at t = " << t
                                                  << " s: " << s.p_w_b.transpose();
    if (t <= 1.0) {
      vmin_1s = std::min(vmin_1s, s.v_w.norm());
      wmin_1s = std::min(wmin_1s, s.omega_b.norm());
    }
    vmax = std::max(vmax, s.v_w.norm());
    wmax = std::max(wmax, s.omega_b.norm());
  }
  std::printf("[ metric ] preset %s seed %u: %.1f s, peak %.2f m/s %.2f rad/s, first-second "
              "minimum %.2f m/s %.2f rad/s\n",
              name.c_str(), seed, duration, vmax, wmax, vmin_1s, wmin_1s);
  EXPECT_GT(vmin_1s, 0.3);
  EXPECT_GT(wmin_1s, 0.3);
  if (name == "short") {
    EXPECT_NEAR(duration, 20.0, 1e-9);
  } else if (name == "loop") {
    EXPECT_GE(duration, 60.0);
    EXPECT_LE(duration, 90.0);
  } else if (name == "loop_long") {
    EXPECT_NEAR(duration, 1800.0, 1e-9);
  } else if (name == "fast") {
    EXPECT_GT(vmax, 2.3);
    EXPECT_LT(vmax, 2.8);
    EXPECT_GT(wmax, 1.5);
    EXPECT_LT(wmax, 2.3);
  }
}

INSTANTIATE_TEST_SUITE_P(
    SimPresets, SimProceduralPreset,
    ::testing::Combine(::testing::Values("short", "loop", "loop_long", "fast"),
                       ::testing::Values(1u, 2u, 3u)),
    [](const auto& info) {
      return std::get<0>(info.param) + "_seed" + std::to_string(std::get<1>(info.param));
    });

TEST(SimPresets, DeterministicFromTheSeed) {
  const SimTrajectory a = makePreset("fast", 4);
  const SimTrajectory b = makePreset("fast", 4);
  const SimTrajectory c = makePreset("fast", 5);
  ASSERT_EQ(a.spline.numControlPoints(), b.spline.numControlPoints());
  for (size_t k = 0; k < a.spline.numControlPoints(); ++k) {
    EXPECT_EQ(a.spline.positionControlPoints()[k], b.spline.positionControlPoints()[k]);
    EXPECT_EQ(a.spline.rotationControlPoints()[k].coeffs(),
              b.spline.rotationControlPoints()[k].coeffs());
  }
  EXPECT_GT((a.spline.position(3.0) - c.spline.position(3.0)).norm(), 0.05);
}

TEST(SimPresets, LoopRevisitsPlacesEveryLap) {
  const SimTrajectory traj = makePreset("loop", 1);
  double worst_p = 0.0, worst_r = 0.0;
  for (double t = 0.0; t + 25.0 <= traj.spline.duration_s() - 0.1; t += 0.1) {
    worst_p = std::max(worst_p, (traj.spline.position(t) - traj.spline.position(t + 25.0)).norm());
    worst_r = std::max(worst_r,
                       angleBetween(traj.spline.orientation(t), traj.spline.orientation(t + 25.0)));
  }
  std::printf("[ metric ] loop: pose one lap (25 s) later differs by at most %.3f m, %.2f deg\n",
              worst_p, worst_r * 180.0 / M_PI);
  EXPECT_LT(worst_p, 0.35);
  EXPECT_LT(worst_r, 1e-6);
  EXPECT_GT(worst_p, 0.01);  // not a bit-exact repeat
}

TEST(SimPresets, UnknownNameAndMissingDataThrow) {
  EXPECT_THROW(makePreset("nope"), std::invalid_argument);
  EXPECT_THROW(makePreset("mh01", 1, "/nonexistent"), std::runtime_error);
}

TEST(SimPresets, ReplaysOfRealGroundTruth) {
  VINS_SIM_REQUIRE_SHARED_DATA(data);
  for (const std::string name : {"v101", "mh01"}) {
    const auto t0 = std::chrono::steady_clock::now();
    const SimTrajectory traj = makePreset(name, 1, data);
    ImuNoiseParams params;
    const ImuSimulation imu = synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, params);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("[ metric ] replay %s: %.1f s, %zu IMU samples, peak %.2f m/s %.2f rad/s, built "
                "in %.2f s\n",
                name.c_str(), 1e-9 * static_cast<double>(traj.end_ns - traj.start_ns),
                imu.measured.size(), traj.advertised_speed_m_s, traj.advertised_rate_rad_s, secs);
    EXPECT_FALSE(traj.procedural);
    EXPECT_GT(imu.measured.size(), 20000u);
    EXPECT_GT(traj.advertised_speed_m_s, 0.5);
  }
}

}  // namespace
}  // namespace vins::sim
