#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "test_util.h"
#include "vins/sim/imu.h"
#include "vins/sim/io.h"
#include "vins/sim/so3.h"
#include "vins/sim/spline_fit.h"

namespace vins::sim {
namespace {

void printFit(const std::string& what, const SplineFitReport& r, double secs) {
  std::printf("[ metric ] fit %s: %zu poses, %zu control points, %d iterations, %.2f s: position "
              "rms %.3g mm max %.3g mm, rotation rms %.3g deg max %.3g deg\n",
              what.c_str(), r.num_samples, r.num_control_points, r.iterations, secs,
              1e3 * r.position_rms_m, 1e3 * r.position_max_m, r.rotation_rms_rad * 180 / M_PI,
              r.rotation_max_rad * 180 / M_PI);
}

SplineFitReport fitFile(const std::string& path, const std::string& what,
                        const SplineFitOptions& o = {}) {
  const auto gt = readGroundTruth(path);
  const auto t0 = std::chrono::steady_clock::now();
  SplineFitReport rep;
  fitSpline(gt, o, &rep);
  printFit(what, rep,
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return rep;
}

TEST(SimSplineFit, RecoversASplineFromItsOwnSamples) {
  const CubicBSplineTrajectory truth = test::randomSpline(8, 40, 0.1);
  std::vector<PoseSample> samples;
  for (int64_t t = truth.startNs(); t <= truth.endNs(); t += 5000000) {
    PoseSample s;
    s.t_ns = t;
    const TrajectoryState st = truth.evaluateNs(t);
    s.p_w_b = st.p_w_b;
    s.q_w_b = st.q_w_b;
    samples.push_back(s);
  }
  SplineFitOptions o;
  o.knot_spacing_s = 0.1;
  o.jerk_sigma_m_s3 = o.angular_jerk_sigma_rad_s3 = 0.0;  // no smoothing: exact recovery
  SplineFitReport rep;
  const CubicBSplineTrajectory fit = fitSpline(samples, o, &rep);
  EXPECT_LT(rep.position_max_m, 1e-7);
  EXPECT_LT(rep.rotation_max_rad, 1e-7);
  for (double t = 0.0; t < fit.duration_s(); t += 0.0123) {
    EXPECT_LT((fit.evaluate(t).omega_b - truth.evaluate(t).omega_b).norm(), 1e-5);
    EXPECT_LT((fit.evaluate(t).a_w - truth.evaluate(t).a_w).norm(), 1e-4);
  }
}

TEST(SimSplineFit, RealGroundTruthFilesWithinMillimetresAndTenthsOfADegree) {
  VINS_SIM_REQUIRE_SHARED_DATA(data);
  const std::string gt = data + "/euroc_gt/";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"V1_01_easy.csv", "V1_01 csv (20 Hz re-estimate)"},
      {"V1_01_easy_original.txt", "V1_01 original (200 Hz)"},
      {"V2_01_easy.csv", "V2_01 csv (200 Hz)"},
      {"MH_01_easy.txt", "MH_01 (200 Hz)"}};
  for (const auto& [file, what] : files) {
    const SplineFitReport r = fitFile(gt + file, what);
    EXPECT_LT(r.position_rms_m, 2e-3) << what;
    EXPECT_LT(r.position_max_m, 1e-2) << what;
    EXPECT_LT(r.rotation_rms_rad, 0.1 * M_PI / 180.0) << what;
    EXPECT_LT(r.rotation_max_rad, 0.5 * M_PI / 180.0) << what;
  }
}

TEST(SimSplineFit, QuaternionSignFlipsInTheInputAreHarmless) {
  VINS_SIM_REQUIRE_SHARED_DATA(data);
  std::vector<PoseSample> gt = readGroundTruth(data + "/euroc_gt/V1_01_easy.csv");
  gt.resize(600);
  const CubicBSplineTrajectory a = fitSpline(gt);
  for (size_t k = 0; k < gt.size(); k += 2) gt[k].q_w_b.coeffs() *= -1.0;
  const CubicBSplineTrajectory b = fitSpline(gt);
  for (double t = 0.0; t < a.duration_s(); t += 0.05) {
    EXPECT_LT(a.orientation(t).angularDistance(b.orientation(t)), 1e-9);
  }
}

/// Moving average over 2 * half + 1 samples (centred); the ends are left out.
std::vector<Eigen::Vector3d> movingAverage(const std::vector<Eigen::Vector3d>& x, size_t half) {
  std::vector<Eigen::Vector3d> y(x.size(), Eigen::Vector3d::Constant(NAN));
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  const size_t w = 2 * half + 1;
  for (size_t i = 0; i < x.size(); ++i) {
    acc += x[i];
    if (i >= w) acc -= x[i - w];
    if (i + 1 >= w) y[i - half] = acc / static_cast<double>(w);
  }
  return y;
}

struct RealComparison {
  double rms_gyro_rad_s = 0.0;
  double rms_accel_m_s2 = 0.0;
  size_t samples = 0;
};

/// Fits @p gt, synthesizes the zero-noise IMU at the real log's stamps, removes the real biases
/// (ground-truth b_w, b_a) from the real log, low-passes both (0.2 s moving average, against rotor
/// vibration) and returns the RMS of the vector differences over the part where the MAV moves.
RealComparison compareWithRealImu(const std::vector<PoseSample>& gt,
                                  const std::vector<ImuSample>& real, double gravity) {
  const CubicBSplineTrajectory spline = fitSpline(gt);
  std::vector<ImuSample> used;
  for (const auto& s : real) {
    if (s.t_ns >= spline.startNs() && s.t_ns <= std::min(spline.endNs(), gt.back().t_ns)) {
      used.push_back(s);
    }
  }
  std::vector<int64_t> stamps;
  for (const auto& s : used) stamps.push_back(s.t_ns);
  ImuNoiseParams params;
  params.zero_noise = true;
  params.gravity_m_s2 = gravity;
  const ImuSimulation sim = synthesizeImuAtStamps(spline, stamps, params);

  std::vector<Eigen::Vector3d> rg, ra, sg, sa;
  for (size_t k = 0; k < used.size(); ++k) {
    const PoseSample b = interpolatePose(gt, used[k].t_ns);
    rg.push_back(used[k].gyro_rad_s - b.gyro_bias_rad_s);
    ra.push_back(used[k].accel_m_s2 - b.accel_bias_m_s2);
    sg.push_back(sim.ideal[k].gyro_rad_s);
    sa.push_back(sim.ideal[k].accel_m_s2);
  }
  const size_t half = 20;  // 41 samples = 0.205 s at 200 Hz
  rg = movingAverage(rg, half);
  ra = movingAverage(ra, half);
  sg = movingAverage(sg, half);
  sa = movingAverage(sa, half);
  RealComparison c;
  double eg = 0.0, ea = 0.0;
  for (size_t k = 0; k < used.size(); ++k) {
    if (!rg[k].allFinite() || !sg[k].allFinite()) continue;
    // The MAV sits still for the first ~6 s: compare where it moves.
    if (spline.toSeconds(used[k].t_ns) < 7.0) continue;
    eg += (rg[k] - sg[k]).squaredNorm();
    ea += (ra[k] - sa[k]).squaredNorm();
    ++c.samples;
  }
  c.rms_gyro_rad_s = std::sqrt(eg / c.samples);
  c.rms_accel_m_s2 = std::sqrt(ea / c.samples);
  return c;
}

// Bounds: the correct model agrees with the real ADIS16448 to ~0.005 rad/s and ~0.07 m/s^2
// (measured); each convention error below costs at least ~0.3 rad/s or ~9 m/s^2.
constexpr double kGyroRmsBound_rad_s = 0.02;
constexpr double kAccelRmsBound_m_s2 = 0.2;

TEST(SimRealWorld, SynthesizedImuMatchesTheRealV101Log) {
  VINS_SIM_REQUIRE_SHARED_DATA(data);
  const auto gt = readEurocGroundTruth(data + "/euroc_gt/V1_01_easy.csv");
  const auto real = readEurocImu(data + "/euroc_micro_v1_01/mav0/imu0/data.csv");
  const RealComparison c = compareWithRealImu(gt, real, 9.81);
  std::printf("[ metric ] real V1_01 vs synthesized IMU (0.2 s moving average, %zu samples): "
              "angular rate RMS %.4f rad/s, specific force RMS %.4f m/s^2\n",
              c.samples, c.rms_gyro_rad_s, c.rms_accel_m_s2);
  EXPECT_GT(c.samples, 20000u);
  EXPECT_LT(c.rms_gyro_rad_s, kGyroRmsBound_rad_s);
  EXPECT_LT(c.rms_accel_m_s2, kAccelRmsBound_m_s2);
}

TEST(SimRealWorld, NegativeControlsFailTheSameBounds) {
  VINS_SIM_REQUIRE_SHARED_DATA(data);
  const auto gt = readEurocGroundTruth(data + "/euroc_gt/V1_01_easy.csv");
  const auto real = readEurocImu(data + "/euroc_micro_v1_01/mav0/imu0/data.csv");

  // 1. Gravity with the wrong sign: f_b = R^T (a_w + g_w).
  const RealComparison flipped_g = compareWithRealImu(gt, real, -9.81);
  // 2. The file's w,x,y,z read as x,y,z,w.
  std::vector<PoseSample> xyzw = gt;
  for (auto& s : xyzw) {
    const Eigen::Quaterniond q = s.q_w_b;
    s.q_w_b = Eigen::Quaterniond(q.z(), q.w(), q.x(), q.y());
  }
  const RealComparison wrong_order = compareWithRealImu(xyzw, real, 9.81);
  // 3. The body-frame rotation transposed (R_b_w used as R_w_b).
  std::vector<PoseSample> transposed = gt;
  for (auto& s : transposed) s.q_w_b = s.q_w_b.conjugate();
  const RealComparison wrong_frame = compareWithRealImu(transposed, real, 9.81);

  const std::vector<std::pair<std::string, RealComparison>> cases = {
      {"gravity sign flipped", flipped_g},
      {"quaternion order xyzw", wrong_order},
      {"rotation transposed", wrong_frame}};
  for (const auto& [what, c] : cases) {
    std::printf("[ metric ] negative control (%s): angular rate RMS %.4f rad/s, specific force "
                "RMS %.4f m/s^2\n",
                what.c_str(), c.rms_gyro_rad_s, c.rms_accel_m_s2);
    EXPECT_TRUE(c.rms_gyro_rad_s > kGyroRmsBound_rad_s || c.rms_accel_m_s2 > kAccelRmsBound_m_s2)
        << what << " passes the bounds: the real-world check would not catch it";
  }
  // Flipped gravity is caught by the specific force alone.
  EXPECT_GT(flipped_g.rms_accel_m_s2, 10.0 * kAccelRmsBound_m_s2);
}

}  // namespace
}  // namespace vins::sim
