// Preintegration on the real EuRoC V1_01 IMU log against the 20 Hz ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "vins/estimator/preintegration.h"
#include "vins/sim/io.h"

namespace vins::estimator {
namespace {

std::string sharedDataDir() {
#ifdef VINS_SHARED_DATA_DIR
  return VINS_SHARED_DATA_DIR;
#else
  return "";
#endif
}

Eigen::Vector3d logQ(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  return 2.0 * std::atan2(s, q.w()) / s * q.vec();
}

/// The IMU sample at @p t_ns, interpolated linearly between its neighbours (EuRoC's camera
/// stamps normally coincide with IMU stamps, then this is the sample itself).
vins::sim::ImuSample sampleAt(const std::vector<vins::sim::ImuSample>& imu, size_t hi,
                              int64_t t_ns) {
  if (imu[hi].t_ns == t_ns || hi == 0) return imu[hi];
  const vins::sim::ImuSample& a = imu[hi - 1];
  const vins::sim::ImuSample& b = imu[hi];
  const double u = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  vins::sim::ImuSample s;
  s.t_ns = t_ns;
  s.accel_m_s2 = (1.0 - u) * a.accel_m_s2 + u * b.accel_m_s2;
  s.gyro_rad_s = (1.0 - u) * a.gyro_rad_s + u * b.gyro_rad_s;
  return s;
}

/// Preintegrates the log on [t0, t1] (interpolating at the ends when needed).
Preintegration integrateSpan(const std::vector<vins::sim::ImuSample>& imu, int64_t t0, int64_t t1,
                             const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                             const ImuNoise& noise) {
  auto ge = [&](int64_t t) {
    return static_cast<size_t>(
        std::lower_bound(imu.begin(), imu.end(), t,
                         [](const vins::sim::ImuSample& s, int64_t v) { return s.t_ns < v; }) -
        imu.begin());
  };
  size_t k = ge(t0);
  const vins::sim::ImuSample first = sampleAt(imu, k, t0);
  Preintegration pre(first.accel_m_s2, first.gyro_rad_s, ba, bg, noise);
  int64_t prev = t0;
  if (imu[k].t_ns == t0) ++k;
  for (; k < imu.size() && imu[k].t_ns < t1; ++k) {
    pre.push(1e-9 * static_cast<double>(imu[k].t_ns - prev), imu[k].accel_m_s2,
             imu[k].gyro_rad_s);
    prev = imu[k].t_ns;
  }
  const vins::sim::ImuSample last = sampleAt(imu, k, t1);
  pre.push(1e-9 * static_cast<double>(t1 - prev), last.accel_m_s2, last.gyro_rad_s);
  return pre;
}

struct RealDataStats {
  int pairs = 0;
  int interpolated = 0;
  double rms_pos_m = 0.0, rms_rot_deg = 0.0, rms_vel_mps = 0.0;
  double mean_nees9 = 0.0;  ///< mean over pairs of e^T P^-1 e (9-dim), 9 if consistent
  double rms_norm_pos = 0.0, rms_norm_rot = 0.0, rms_norm_vel = 0.0;  ///< per-axis e / sigma
  double expected_pos_std_m = 0.0, expected_rot_std_deg = 0.0;  ///< mean of sqrt(trace/3)
};

RealDataStats evaluateRealData(const std::vector<vins::sim::PoseSample>& gt,
                               const std::vector<vins::sim::ImuSample>& imu,
                               const Eigen::Vector3d& g_w, const ImuNoise& noise) {
  RealDataStats st;
  double sp = 0, sr = 0, sv = 0, snp = 0, snr = 0, snv = 0;
  for (size_t i = 0; i + 2 < gt.size(); ++i) {
    const vins::sim::PoseSample& a = gt[i];
    const vins::sim::PoseSample& b = gt[i + 2];  // 0.1 s later
    if (a.t_ns < imu.front().t_ns || b.t_ns > imu.back().t_ns) continue;
    if (a.v_w.norm() < 0.2 || b.v_w.norm() < 0.2) continue;  // the moving part
    const Preintegration pre =
        integrateSpan(imu, a.t_ns, b.t_ns, a.accel_bias_m_s2, a.gyro_bias_rad_s, noise);
    const double T = pre.sumDt();
    const Eigen::Quaterniond qi_inv = a.q_w_b.conjugate();
    Eigen::Matrix<double, 9, 1> e;
    e.segment<3>(0) = pre.alpha() - qi_inv * (b.p_w_b - a.p_w_b - a.v_w * T - 0.5 * g_w * T * T);
    e.segment<3>(3) = logQ(pre.gamma().conjugate() * (qi_inv * b.q_w_b));
    e.segment<3>(6) = pre.beta() - qi_inv * (b.v_w - a.v_w - g_w * T);
    const Eigen::Matrix<double, 9, 9> P = pre.covariance().topLeftCorner<9, 9>();
    st.mean_nees9 += e.dot(P.ldlt().solve(e));
    const Eigen::Matrix<double, 9, 1> sigma = P.diagonal().cwiseSqrt();
    const Eigen::Matrix<double, 9, 1> z = e.cwiseQuotient(sigma);
    sp += e.segment<3>(0).squaredNorm();
    sr += e.segment<3>(3).squaredNorm();
    sv += e.segment<3>(6).squaredNorm();
    snp += z.segment<3>(0).squaredNorm() / 3.0;
    snr += z.segment<3>(3).squaredNorm() / 3.0;
    snv += z.segment<3>(6).squaredNorm() / 3.0;
    st.expected_pos_std_m += sigma.segment<3>(0).norm() / std::sqrt(3.0);
    st.expected_rot_std_deg += sigma.segment<3>(3).norm() / std::sqrt(3.0) * 180.0 / M_PI;
    ++st.pairs;
  }
  if (st.pairs == 0) return st;
  const double n = st.pairs;
  st.rms_pos_m = std::sqrt(sp / n);
  st.rms_rot_deg = std::sqrt(sr / n) * 180.0 / M_PI;
  st.rms_vel_mps = std::sqrt(sv / n);
  st.mean_nees9 /= n;
  st.rms_norm_pos = std::sqrt(snp / n);
  st.rms_norm_rot = std::sqrt(snr / n);
  st.rms_norm_vel = std::sqrt(snv / n);
  st.expected_pos_std_m /= n;
  st.expected_rot_std_deg /= n;
  return st;
}

void printStats(const char* name, const RealDataStats& s) {
  std::printf("[ metric ] V1_01 %s: %d pairs 0.1 s apart; RMS position %.3g m, rotation %.4f deg, "
              "velocity %.3g m/s; propagated std position %.3g m, rotation %.4f deg; normalized "
              "RMS position %.2f rotation %.2f velocity %.2f; mean NEES9 %.1f\n",
              name, s.pairs, s.rms_pos_m, s.rms_rot_deg, s.rms_vel_mps, s.expected_pos_std_m,
              s.expected_rot_std_deg, s.rms_norm_pos, s.rms_norm_rot, s.rms_norm_vel,
              s.mean_nees9);
}

TEST(PreintegrationRealData, V101MatchesGroundTruthRelativeMotion) {
  const std::string dir = sharedDataDir();
  const std::string gt_path = dir + "/euroc_gt/V1_01_easy.csv";
  const std::string imu_path = dir + "/euroc_micro_v1_01/mav0/imu0/data.csv";
  if (dir.empty() || !std::filesystem::exists(gt_path) || !std::filesystem::exists(imu_path)) {
    GTEST_SKIP() << "shared real data (VINS_SHARED_DATA_DIR: euroc_gt/V1_01_easy.csv, "
                    "euroc_micro_v1_01/mav0/imu0/data.csv) is absent";
  }
  const std::vector<vins::sim::PoseSample> gt = vins::sim::readEurocGroundTruth(gt_path);
  const std::vector<vins::sim::ImuSample> imu = vins::sim::readEurocImu(imu_path);
  ASSERT_GT(gt.size(), 100u);
  ASSERT_TRUE(gt.front().has_velocity && gt.front().has_biases);

  const ImuNoise noise;  // the original's EuRoC config: acc_n 0.08, gyr_n 0.004
  const Eigen::Vector3d g_w = gravityWorld(9.81);
  const RealDataStats s = evaluateRealData(gt, imu, g_w, noise);
  printStats("g_w = [0, 0, -g]", s);
  ASSERT_GT(s.pairs, 500);
  EXPECT_LT(s.rms_rot_deg, 0.1);
  EXPECT_LT(s.rms_pos_m, 3e-3);
  EXPECT_LT(s.rms_vel_mps, 0.05);

  // Negative controls: VINS' G = +g passed as g_w, and the ground truth's quaternion read as
  // q_b_w instead of q_w_b.
  const RealDataStats flipped = evaluateRealData(gt, imu, -g_w, noise);
  printStats("wrong gravity sign", flipped);
  EXPECT_GT(flipped.rms_pos_m, 10 * s.rms_pos_m);
  EXPECT_GT(flipped.rms_pos_m, 0.05);
  std::vector<vins::sim::PoseSample> inverted = gt;
  for (auto& p : inverted) p.q_w_b = p.q_w_b.conjugate();
  const RealDataStats wrong_q = evaluateRealData(inverted, imu, g_w, noise);
  printStats("q read as q_b_w", wrong_q);
  EXPECT_GT(wrong_q.rms_rot_deg, 1.0);
  EXPECT_GT(wrong_q.rms_pos_m, 0.02);
}

}  // namespace
}  // namespace vins::estimator
