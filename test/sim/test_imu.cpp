#include "vins_test/temp_dir.h"
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "test_util.h"
#include "vins/sim/imu.h"
#include "vins/sim/io.h"
#include "vins/sim/presets.h"

namespace vins::sim {
namespace {

CubicBSplineTrajectory stillSpline(const Eigen::Quaterniond& q, double duration_s) {
  const int n = static_cast<int>(std::ceil(duration_s / 0.05)) + 3;
  return CubicBSplineTrajectory(kPresetStartNs, 0.05,
                                std::vector<Eigen::Vector3d>(n, Eigen::Vector3d(0.4, 1.0, 1.5)),
                                std::vector<Eigen::Quaterniond>(n, q));
}

TEST(SimImu, LevelAtRestReadsPlusGravityOnZ) {
  const CubicBSplineTrajectory spline = stillSpline(Eigen::Quaterniond::Identity(), 2.0);
  ImuNoiseParams params;
  params.zero_noise = true;
  const ImuSimulation imu = synthesizeImu(spline, spline.startNs(), spline.endNs(), params);
  ASSERT_EQ(imu.measured.size(), 401u);
  for (const auto& s : imu.measured) {
    EXPECT_EQ(s.accel_m_s2, Eigen::Vector3d(0.0, 0.0, 9.81));
    EXPECT_EQ(s.gyro_rad_s, Eigen::Vector3d::Zero());
  }
  EXPECT_EQ(imu.measured[1].t_ns - imu.measured[0].t_ns, 5000000);
}

TEST(SimImu, TiltedAtRestSeesGravityInBodyFrame) {
  // Body x axis pointing up (as the EuRoC MAV's IMU at rest): the accelerometer reads +g on x.
  const Eigen::Quaterniond q_w_b(Eigen::AngleAxisd(-M_PI / 2.0, Eigen::Vector3d::UnitY()));
  ASSERT_LT((q_w_b * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const CubicBSplineTrajectory spline = stillSpline(q_w_b, 1.0);
  ImuNoiseParams params;
  params.zero_noise = true;
  const ImuSimulation imu = synthesizeImu(spline, spline.startNs(), spline.endNs(), params);
  for (const auto& s : imu.measured) {
    EXPECT_LT((s.accel_m_s2 - Eigen::Vector3d(9.81, 0.0, 0.0)).norm(), 1e-12);
  }
}

TEST(SimImu, ZeroNoiseIsIdealPlusConstantInitialBias) {
  const SimTrajectory traj = makePreset("short", 1);
  ImuNoiseParams params;
  params.zero_noise = true;
  params.initial_gyro_bias_rad_s = Eigen::Vector3d(0.01, -0.02, 0.03);
  params.initial_accel_bias_m_s2 = Eigen::Vector3d(-0.1, 0.2, 0.05);
  const ImuSimulation imu = synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, params);
  for (size_t k = 0; k < imu.measured.size(); ++k) {
    EXPECT_EQ(imu.measured[k].gyro_rad_s, imu.ideal[k].gyro_rad_s + params.initial_gyro_bias_rad_s);
    EXPECT_EQ(imu.measured[k].accel_m_s2,
              imu.ideal[k].accel_m_s2 + params.initial_accel_bias_m_s2);
    EXPECT_EQ(imu.gyro_bias_rad_s[k], params.initial_gyro_bias_rad_s);
  }
}

/// Zero-noise IMU + RK4 from the true state reproduces the ground truth.
void checkIntegration(const std::string& preset, double* worst_m) {
  const SimTrajectory traj = makePreset(preset, 1);
  ImuNoiseParams params;
  params.zero_noise = true;
  const ImuSimulation imu = synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, params);
  const size_t per_5s = 1000;  // 200 Hz
  double worst = 0.0, worst_rot = 0.0;
  for (size_t k0 = 0; k0 + per_5s < imu.measured.size(); k0 += per_5s) {
    double rot = 0.0;
    const double err = test::integrateAndCompare(traj.spline, imu.ideal, k0, per_5s / 2, 9.81,
                                                 &rot);
    worst = std::max(worst, err);
    worst_rot = std::max(worst_rot, rot);
  }
  std::printf("[ metric ] %s: max position error after 5 s of RK4 on the zero-noise IMU: %.3g m "
              "(rotation %.3g rad)\n",
              preset.c_str(), worst, worst_rot);
  *worst_m = worst;
}

TEST(SimImu, ZeroNoiseIntegrationReproducesShortPreset) {
  double worst;
  checkIntegration("short", &worst);
  EXPECT_LT(worst, 1e-3);
}

TEST(SimImu, ZeroNoiseIntegrationReproducesFastPreset) {
  double worst;
  checkIntegration("fast", &worst);
  EXPECT_LT(worst, 1e-3);
}

TEST(SimImu, IntegrationWithWrongGravitySignDrifts) {
  // Negative control for the integration check: the same samples with +g instead of -g.
  const SimTrajectory traj = makePreset("short", 1);
  ImuNoiseParams params;
  params.zero_noise = true;
  const ImuSimulation imu = synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, params);
  EXPECT_GT(test::integrateAndCompare(traj.spline, imu.ideal, 0, 500, -9.81), 1.0);
}

TEST(SimImu, WhiteNoiseStdMatchesDensityOverSqrtDt) {
  const CubicBSplineTrajectory spline = stillSpline(Eigen::Quaterniond::Identity(), 120.0);
  ImuNoiseParams params;  // EuRoC defaults
  params.seed = 11;
  const ImuSimulation imu = synthesizeImu(spline, spline.startNs(), spline.endNs(), params);
  const double dt = 1.0 / params.rate_hz;
  const size_t n = imu.measured.size();
  for (int sensor = 0; sensor < 2; ++sensor) {
    const double expected = (sensor == 0 ? params.gyroscope_noise_density
                                         : params.accelerometer_noise_density) /
                            std::sqrt(dt);
    for (int axis = 0; axis < 3; ++axis) {
      double s = 0.0, s2 = 0.0;
      for (size_t k = 0; k < n; ++k) {
        const double e =
            sensor == 0
                ? imu.measured[k].gyro_rad_s[axis] - imu.ideal[k].gyro_rad_s[axis] -
                      imu.gyro_bias_rad_s[k][axis]
                : imu.measured[k].accel_m_s2[axis] - imu.ideal[k].accel_m_s2[axis] -
                      imu.accel_bias_m_s2[k][axis];
        s += e;
        s2 += e * e;
      }
      const double mean = s / n;
      const double sd = std::sqrt(s2 / n - mean * mean);
      EXPECT_NEAR(sd / expected, 1.0, 0.05) << "sensor " << sensor << " axis " << axis;
    }
    // The bias moves: per-step increments have std rw * sqrt(dt).
    const double rw =
        sensor == 0 ? params.gyroscope_random_walk : params.accelerometer_random_walk;
    double s2 = 0.0;
    for (size_t k = 1; k < n; ++k) {
      const Eigen::Vector3d d = sensor == 0 ? imu.gyro_bias_rad_s[k] - imu.gyro_bias_rad_s[k - 1]
                                            : imu.accel_bias_m_s2[k] - imu.accel_bias_m_s2[k - 1];
      s2 += d.squaredNorm();
    }
    EXPECT_NEAR(std::sqrt(s2 / (3.0 * (n - 1))) / (rw * std::sqrt(dt)), 1.0, 0.05);
  }
}

TEST(SimImu, BiasRandomWalkVarianceGrowsLinearly) {
  const CubicBSplineTrajectory spline = stillSpline(Eigen::Quaterniond::Identity(), 10.0);
  const int runs = 200;
  const std::vector<double> times_s = {2.5, 5.0, 10.0};
  std::vector<double> var_g(times_s.size(), 0.0), var_a(times_s.size(), 0.0);
  ImuNoiseParams params;
  for (int r = 0; r < runs; ++r) {
    params.seed = 1000 + r;
    const ImuSimulation imu = synthesizeImu(spline, spline.startNs(), spline.endNs(), params);
    for (size_t i = 0; i < times_s.size(); ++i) {
      const size_t k = static_cast<size_t>(std::llround(times_s[i] * params.rate_hz));
      var_g[i] += imu.gyro_bias_rad_s[k].squaredNorm() / (3.0 * runs);
      var_a[i] += imu.accel_bias_m_s2[k].squaredNorm() / (3.0 * runs);
    }
  }
  for (size_t i = 0; i < times_s.size(); ++i) {
    const double eg = params.gyroscope_random_walk * params.gyroscope_random_walk * times_s[i];
    const double ea =
        params.accelerometer_random_walk * params.accelerometer_random_walk * times_s[i];
    EXPECT_NEAR(var_g[i] / eg, 1.0, 0.2) << "t = " << times_s[i];
    EXPECT_NEAR(var_a[i] / ea, 1.0, 0.2) << "t = " << times_s[i];
  }
}

TEST(SimImu, SameSeedSameStreamDifferentSeedDifferentStream) {
  const SimTrajectory traj = makePreset("short", 3);
  ImuNoiseParams params;
  params.seed = 5;
  const ImuSimulation a = synthesizeImu(traj.spline, traj.start_ns, traj.start_ns + 1000000000,
                                        params);
  const ImuSimulation b = synthesizeImu(traj.spline, traj.start_ns, traj.start_ns + 1000000000,
                                        params);
  params.seed = 6;
  const ImuSimulation c = synthesizeImu(traj.spline, traj.start_ns, traj.start_ns + 1000000000,
                                        params);
  for (size_t k = 0; k < a.measured.size(); ++k) {
    EXPECT_EQ(a.measured[k].accel_m_s2, b.measured[k].accel_m_s2);
  }
  EXPECT_NE(a.measured[10].accel_m_s2, c.measured[10].accel_m_s2);
}

TEST(SimEurocIo, WritesExactHeadersAndRoundTrips) {
  const SimTrajectory traj = makePreset("short", 2);
  ImuNoiseParams params;
  params.seed = 9;
  const ImuSimulation imu = synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, params);
  const std::filesystem::path dir =
      vins_test::uniqueTempPath("vins_sim_test_euroc_io");
  std::filesystem::remove_all(dir);
  writeEurocImuFolder(dir.string(), traj.spline, imu, params);

  std::ifstream f((dir / "mav0/imu0/data.csv").string());
  std::string header;
  std::getline(f, header);
  EXPECT_EQ(header,
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
            "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]");
  std::ifstream g((dir / "mav0/state_groundtruth_estimate0/data.csv").string());
  std::getline(g, header);
  EXPECT_EQ(header,
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
            "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
            "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
            "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]");

  const std::vector<ImuSample> back = readEurocImu((dir / "mav0/imu0/data.csv").string());
  ASSERT_EQ(back.size(), imu.measured.size());
  EXPECT_EQ(back.size(), 4001u);  // 20 s at 200 Hz, both ends
  for (size_t k = 0; k < back.size(); ++k) {
    EXPECT_EQ(back[k].t_ns, imu.measured[k].t_ns);
    EXPECT_EQ(back[k].gyro_rad_s, imu.measured[k].gyro_rad_s);
    EXPECT_EQ(back[k].accel_m_s2, imu.measured[k].accel_m_s2);
    if (k > 0) {
      EXPECT_EQ(back[k].t_ns - back[k - 1].t_ns, 5000000);
    }
  }
  const std::vector<PoseSample> gt =
      readEurocGroundTruth((dir / "mav0/state_groundtruth_estimate0/data.csv").string());
  ASSERT_EQ(gt.size(), imu.measured.size());
  for (size_t k = 0; k < gt.size(); k += 97) {
    const TrajectoryState s = traj.spline.evaluateNs(gt[k].t_ns);
    EXPECT_LT((gt[k].p_w_b - s.p_w_b).norm(), 1e-12);
    EXPECT_LT(gt[k].q_w_b.angularDistance(s.q_w_b), 1e-12);
    EXPECT_LT((gt[k].v_w - s.v_w).norm(), 1e-12);
    EXPECT_EQ(gt[k].gyro_bias_rad_s, imu.gyro_bias_rad_s[k]);
    EXPECT_EQ(gt[k].accel_bias_m_s2, imu.accel_bias_m_s2[k]);
    EXPECT_GE(gt[k].q_w_b.w(), 0.0);
  }
  std::ifstream y((dir / "mav0/imu0/sensor.yaml").string());
  const std::string yaml((std::istreambuf_iterator<char>(y)), std::istreambuf_iterator<char>());
  EXPECT_NE(yaml.find("gyroscope_noise_density: 1.696800e-04"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("accelerometer_random_walk: 3.000000e-03"), std::string::npos);
  EXPECT_NE(yaml.find("rate_hz: 200"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(SimEurocIo, ReadsTheRealFilesAndRejectsMalformedOnes) {
  VINS_SIM_REQUIRE_SHARED_DATA(data);
  const auto imu = readEurocImu(data + "/euroc_micro_v1_01/mav0/imu0/data.csv");
  EXPECT_GT(imu.size(), 29000u);
  // At rest the EuRoC IMU's x axis points up: +g mostly on x.
  EXPECT_GT(imu.front().accel_m_s2.x(), 8.5);
  const auto v2 = readEurocGroundTruth(data + "/euroc_gt/V2_01_easy.csv");
  ASSERT_FALSE(v2.empty());
  EXPECT_TRUE(v2.front().has_biases);
  EXPECT_EQ(v2.front().t_ns, 1413393213480760576LL);
  EXPECT_NEAR(v2.front().q_w_b.w(), 0.606377, 1e-6);
  const auto tum = readTumTrajectory(data + "/euroc_gt/V2_01_easy.txt");
  ASSERT_EQ(tum.size(), v2.size());
  // The same poses in the two formats (TUM stamps have 10 us resolution, xyzw order).
  EXPECT_NEAR(static_cast<double>(tum.front().t_ns - v2.front().t_ns), 0.0, 1e4);
  EXPECT_LT(tum.front().q_w_b.angularDistance(v2.front().q_w_b), 1e-5);

  const std::filesystem::path bad = vins_test::uniqueTempPath("vins_sim_bad.csv");
  {
    std::ofstream o(bad.string());
    o << "#timestamp [ns],w,w,w,a,a,a\n1,0,0,0,0,0,9.81\n2,0,0,x,0,0,9.81\n";
  }
  EXPECT_THROW(readEurocImu(bad.string()), std::runtime_error);
  std::filesystem::remove(bad);
  EXPECT_THROW(readEurocImu("/nonexistent/imu.csv"), std::runtime_error);
}

}  // namespace
}  // namespace vins::sim
