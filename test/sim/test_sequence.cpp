// The written EuRoC-style sequence: counts, stamps, formats, the vins config, and the geometry
// of the files (ground-truth poses, T_BS and the camera) against the rendered depth maps.
#include "vins_test/temp_dir.h"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/common/config_reader.h"
#include "vins/estimator/estimator_params.h"
#include "vins/sim/io.h"
#include "vins/sim/presets.h"
#include "vins/sim/sequence.h"

namespace vins::sim {
namespace {

namespace fs = std::filesystem;

struct CamRow {
  int64_t stamp_ns;
  std::string file;
};

std::vector<CamRow> readCamCsv(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<CamRow> rows;
  std::getline(in, line);
  EXPECT_EQ(line, "#timestamp [ns],filename");
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    rows.push_back({std::stoll(line.substr(0, comma)), line.substr(comma + 1)});
  }
  return rows;
}

Eigen::Isometry3d readTBS(const fs::path& sensor_yaml) {
  cv::FileStorage fs(sensor_yaml.string(), cv::FileStorage::READ);
  std::vector<double> data;
  fs["T_BS"]["data"] >> data;
  EXPECT_EQ(data.size(), 16u);
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = data[static_cast<std::size_t>(i)];
  Eigen::Isometry3d out;
  out.matrix() = T;
  return out;
}

class GeneratedSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(vins_test::uniqueTempPath("vins_test_sequence"));
    fs::remove_all(*dir_);
    SequenceOptions options;
    options.preset = "short";
    options.max_duration_s = 1.5;
    options.supersampling = 1;
    options.write_depth = true;
    options.td_s = 0.0125;
    options.image_noise_sigma = 0.0;
    summary_ = new SequenceSummary(generateSequence(options, dir_->string()));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete summary_;
  }
  static fs::path* dir_;
  static SequenceSummary* summary_;
};
fs::path* GeneratedSequence::dir_ = nullptr;
SequenceSummary* GeneratedSequence::summary_ = nullptr;

TEST_F(GeneratedSequence, FilesCountsAndStamps) {
  const fs::path mav0 = *dir_ / "mav0";
  const std::vector<CamRow> cams = readCamCsv(mav0 / "cam0" / "data.csv");
  // 1.5 s at 20 Hz, exposures at least td = 12.5 ms inside the IMU span.
  ASSERT_EQ(static_cast<int>(cams.size()), summary_->num_images);
  EXPECT_EQ(cams.size(), 30u);
  for (std::size_t i = 1; i < cams.size(); ++i) {
    EXPECT_EQ(cams[i].stamp_ns - cams[i - 1].stamp_ns, 50'000'000);
  }
  for (const CamRow& row : cams) {
    EXPECT_EQ(row.file, std::to_string(row.stamp_ns) + ".png");
    const cv::Mat img = cv::imread((mav0 / "cam0" / "data" / row.file).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << row.file;
    EXPECT_EQ(img.type(), CV_8UC1);
    EXPECT_EQ(img.cols, 752);
    EXPECT_EQ(img.rows, 480);
    const cv::Mat depth = cv::imread((mav0 / "cam0" / "depth" / row.file).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(depth.type(), CV_16UC1) << row.file;
  }
  const std::vector<ImuSample> imu = readEurocImu((mav0 / "imu0" / "data.csv").string());
  ASSERT_EQ(static_cast<int>(imu.size()), summary_->num_imu);
  EXPECT_EQ(imu.size(), 301u);
  for (std::size_t i = 1; i < imu.size(); ++i) EXPECT_EQ(imu[i].t_ns - imu[i - 1].t_ns, 5'000'000);
  const std::vector<PoseSample> gt =
      readEurocGroundTruth((mav0 / "state_groundtruth_estimate0" / "data.csv").string());
  EXPECT_EQ(gt.size(), imu.size());
  // td: an image stamped s was exposed at s + td on the IMU clock.
  // The first exposure is the first IMU stamp at least td after the first IMU sample.
  EXPECT_EQ(cams.front().stamp_ns + 12'500'000 - imu.front().t_ns, 15'000'000);
  EXPECT_TRUE(fs::exists(*dir_ / "generator.yaml"));
}

TEST_F(GeneratedSequence, VinsConfigDescribesTheSequence) {
  const ConfigReader reader((*dir_ / "vins_config.yaml").string());
  const camera_models::CameraPtr camera = camera_models::cameraFromConfig(reader);
  const camera_models::CameraPtr truth = makeSimCamera(SimLens::kEurocPinhole);
  EXPECT_EQ(camera->parameters(), truth->parameters());
  const auto est = estimator::EstimatorParams::fromConfig(reader);
  const Eigen::Isometry3d T_BS = readTBS(*dir_ / "mav0" / "cam0" / "sensor.yaml");
  EXPECT_LT((est.R_b_c - T_BS.linear()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((est.p_b_c - T_BS.translation()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((T_BS.linear() - eurocCam0TBodyCamera().linear()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_TRUE(est.estimate_td);  // the sequence has an offset
  EXPECT_DOUBLE_EQ(est.td_s, 0.0);
  EXPECT_DOUBLE_EQ(est.acc_n, 0.08);  // the original's white noise
  EXPECT_DOUBLE_EQ(est.gyr_n, 0.004);
  // The simulated sensor's bias walks in the original's discretization: sigma / sqrt(dt), 3 digits
  // (the same as the shipped config/euroc/euroc_config.yaml).
  EXPECT_DOUBLE_EQ(est.acc_w, 0.0424);
  EXPECT_DOUBLE_EQ(est.gyr_w, 0.000274);
  EXPECT_EQ(est.output_path, (fs::absolute(*dir_) / "output/").lexically_normal().string());
}

/// The files alone (ground-truth poses at stamp + td, T_BS, the config's camera) must predict where
/// a point seen in one frame's depth map appears in a later frame, and at which depth.
TEST_F(GeneratedSequence, GroundTruthPosesAndDepthMapsAgree) {
  const fs::path mav0 = *dir_ / "mav0";
  const std::vector<CamRow> cams = readCamCsv(mav0 / "cam0" / "data.csv");
  std::map<int64_t, PoseSample> gt;
  for (const PoseSample& p :
       readEurocGroundTruth((mav0 / "state_groundtruth_estimate0" / "data.csv").string())) {
    gt[p.t_ns] = p;
  }
  const camera_models::CameraPtr camera =
      camera_models::cameraFromYaml((*dir_ / "vins_config.yaml").string());
  const Eigen::Isometry3d T_b_c = readTBS(mav0 / "cam0" / "sensor.yaml");
  const auto cameraPose = [&](int64_t stamp) {
    const auto it = gt.find(stamp + 12'500'000);
    EXPECT_NE(it, gt.end()) << "no ground truth at stamp + td";
    Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
    T_w_b.linear() = it->second.q_w_b.toRotationMatrix();
    T_w_b.translation() = it->second.p_w_b;
    return T_w_b * T_b_c;
  };
  const auto depthAt = [&](int64_t stamp) {
    cv::Mat d = cv::imread((mav0 / "cam0" / "depth" / (std::to_string(stamp) + ".png")).string(),
                           cv::IMREAD_UNCHANGED);
    cv::Mat m;
    d.convertTo(m, CV_64F, 1e-3);
    return m;
  };
  std::vector<double> depth_err;
  for (std::size_t a = 0; a + 4 < cams.size(); a += 5) {
    const std::size_t b = a + 4;  // 0.2 s later
    const cv::Mat da = depthAt(cams[a].stamp_ns), db = depthAt(cams[b].stamp_ns);
    const Eigen::Isometry3d T_w_ca = cameraPose(cams[a].stamp_ns);
    const Eigen::Isometry3d T_cb_w = cameraPose(cams[b].stamp_ns).inverse();
    for (int v = 40; v < 480; v += 40) {
      for (int u = 40; u < 752; u += 40) {
        const double z = da.at<double>(v, u);
        if (!(z > 0.0)) continue;
        const Eigen::Vector3d ray = camera->liftProjective(Eigen::Vector2d(u, v));
        const Eigen::Vector3d X_c = ray / ray.z() * z;
        const Eigen::Vector3d X_cb = T_cb_w * (T_w_ca * X_c);
        if (X_cb.z() < 0.2) continue;
        const Eigen::Vector2d p = camera->spaceToPlane(X_cb);
        const int iu = static_cast<int>(std::lround(p.x())), iv = static_cast<int>(std::lround(p.y()));
        if (iu < 1 || iv < 1 || iu >= 751 || iv >= 479) continue;
        // Depth varies smoothly on a plane: compare where the 3x3 neighbourhood is flat.
        double lo = 1e9, hi = 0;
        for (int dv = -1; dv <= 1; ++dv)
          for (int du = -1; du <= 1; ++du) {
            lo = std::min(lo, db.at<double>(iv + dv, iu + du));
            hi = std::max(hi, db.at<double>(iv + dv, iu + du));
          }
        if (hi - lo > 0.05) continue;
        depth_err.push_back(std::abs(db.at<double>(iv, iu) - X_cb.z()));
      }
    }
  }
  ASSERT_GT(depth_err.size(), 300u);
  std::sort(depth_err.begin(), depth_err.end());
  const double median = depth_err[depth_err.size() / 2];
  const double p90 = depth_err[depth_err.size() * 9 / 10];
  std::cout << "depth prediction error over " << depth_err.size() << " points: median " << median
            << " m, p90 " << p90 << " m\n";
  // Depth is quantized to 1 mm and sampled at the nearest pixel (up to ~0.7 px off).
  EXPECT_LT(median, 0.01) << "p90 " << p90;
  EXPECT_LT(p90, 0.03);
}

TEST(SequenceConfig, BiasWalksFollowTheSensorAndStayValid) {
  // acc_w = sigma / sqrt(dt) at the sequence's IMU rate; a sensor without a walk still gets a
  // config the estimator accepts (the original's values, the floor).
  const fs::path dir = vins_test::uniqueTempPath("vins_test_sequence_walks");
  fs::remove_all(dir);
  SequenceOptions options;
  options.preset = "short";
  options.max_duration_s = 0.3;
  options.render_images = false;
  options.imu.rate_hz = 400.0;
  options.imu.accelerometer_random_walk = 0.0;
  options.imu.gyroscope_random_walk = 1.0e-3;
  generateSequence(options, dir.string());
  const ConfigReader reader((dir / "vins_config.yaml").string());
  const auto est = estimator::EstimatorParams::fromConfig(reader);
  EXPECT_DOUBLE_EQ(est.acc_w, 4e-5);
  EXPECT_DOUBLE_EQ(est.gyr_w, 0.02);  // 1e-3 / sqrt(1 / 400 s)
  fs::remove_all(dir);
}

TEST(SequenceLenses, FisheyeModelsAndRollingShutterWriteConsistentFiles) {
  for (const auto& [lens, model] :
       {std::pair{SimLens::kKannalaBrandt, camera_models::ModelType::kKannalaBrandt},
        std::pair{SimLens::kMei, camera_models::ModelType::kMei}}) {
    const fs::path dir = vins_test::uniqueTempPath("vins_test_sequence_lens");
    fs::remove_all(dir);
    SequenceOptions options;
    options.preset = "fast";
    options.lens = lens;
    options.max_duration_s = 0.3;
    options.supersampling = 1;
    options.rolling_shutter_tr_s = 0.02;
    const SequenceSummary s = generateSequence(options, dir.string());
    EXPECT_EQ(s.num_images, 6);  // exposures from 10 ms to 290 ms (tr/2 inside the IMU span)
    const ConfigReader reader((dir / "vins_config.yaml").string());
    EXPECT_EQ(camera_models::cameraFromConfig(reader)->modelType(), model);
    const auto est = estimator::EstimatorParams::fromConfig(reader);
    EXPECT_TRUE(est.rolling_shutter);
    EXPECT_DOUBLE_EQ(est.rolling_shutter_tr_s, 0.02);
    EXPECT_TRUE(est.estimate_td);
    const std::vector<CamRow> cams = readCamCsv(dir / "mav0" / "cam0" / "data.csv");
    ASSERT_FALSE(cams.empty());
    const cv::Mat img = cv::imread((dir / "mav0" / "cam0" / "data" / cams.back().file).string(),
                                   cv::IMREAD_UNCHANGED);
    ASSERT_EQ(img.type(), CV_8UC1);
    cv::Scalar mean, stddev;
    cv::meanStdDev(img, mean, stddev);
    EXPECT_GT(stddev[0], 20.0) << "a textured view";
    fs::remove_all(dir);
  }
}

bool sameScene(const render::SceneParams& a, const render::SceneParams& b) {
  return a.seed == b.seed && a.hall_min_w == b.hall_min_w && a.hall_max_w == b.hall_max_w &&
         a.free_min_w == b.free_min_w && a.free_max_w == b.free_max_w;
}

// --scene-seed: another path through the world of the scene seed's whole preset; the default
// keeps the scene of the path flown (the outputs made before the option are unchanged).
TEST(SequenceSceneSeed, AnotherPathThroughTheSameWorld) {
  SequenceOptions a;
  a.preset = "loop";
  SequenceOptions b = a;
  b.seed = 2;
  b.scene_seed = 1;
  b.max_duration_s = 30.0;
  const SimTrajectory traj_a = makePreset("loop", 1);
  SimTrajectory traj_b = makePreset("loop", 2);
  traj_b.end_ns = traj_b.start_ns + 30'000'000'000;
  const render::SceneParams world_a = sequenceSceneParams(a, traj_a);
  EXPECT_TRUE(sameScene(sequenceSceneParams(b, traj_b), world_a));
  EXPECT_EQ(world_a.seed, 1u);

  SequenceOptions b_own = b;
  b_own.scene_seed.reset();
  EXPECT_EQ(b_own.sceneSeed(), 2u);
  EXPECT_FALSE(sameScene(sequenceSceneParams(b_own, traj_b), world_a));
  SequenceOptions b_same = b_own;
  b_same.scene_seed = 2;  // the seed itself: as unset
  EXPECT_TRUE(sameScene(sequenceSceneParams(b_same, traj_b), sequenceSceneParams(b_own, traj_b)));

  // The two paths start in different places of the hall.
  const Eigen::Vector3d start_a = traj_a.spline.evaluateNs(traj_a.start_ns).p_w_b;
  const Eigen::Vector3d start_b = traj_b.spline.evaluateNs(traj_b.start_ns).p_w_b;
  EXPECT_TRUE(Hall().containsWithMargin(start_b));
  const double start_gap_m = (start_a - start_b).norm();
  EXPECT_GT(start_gap_m, 0.5);
  std::printf("[ metric ] loop seed 1 and seed 2 start %.2f m apart\n", start_gap_m);

  // Written into generator.yaml (IMU only: no rendering).
  const fs::path dir = vins_test::uniqueTempPath("vins_test_scene_seed");
  fs::remove_all(dir);
  b.render_images = false;
  b.max_duration_s = 2.0;
  generateSequence(b, dir.string());
  cv::FileStorage yaml((dir / "generator.yaml").string(), cv::FileStorage::READ);
  EXPECT_EQ(static_cast<int>(yaml["seed"]), 2);
  EXPECT_EQ(static_cast<int>(yaml["scene_seed"]), 1);
  fs::remove_all(dir);
}

TEST(SequenceOptions, RejectsBadOptions) {
  SequenceOptions o;
  o.td_s = 1.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = SequenceOptions();
  o.supersampling = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_THROW(simLensFromName("fisheye"), std::invalid_argument);
  EXPECT_NO_THROW(SequenceOptions().validate());
}

}  // namespace
}  // namespace vins::sim
