#include "vins/sim/sequence.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "vins/camera_models/kannala_brandt_camera.h"
#include "vins/camera_models/mei_camera.h"
#include "vins/camera_models/pinhole_camera.h"
#include "vins/render/renderer.h"
#include "vins/render/scene.h"
#include "vins/sim/io.h"
#include "vins/sim/presets.h"

namespace vins::sim {

namespace {

namespace fs = std::filesystem;

/// How close a path flown through another seed's world may come to its obstacles [m] (the body;
/// the camera sits 7 cm from it).
constexpr double kObstacleMargin_m = 0.25;

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::string fmt3(double v) {
  std::ostringstream os;
  os << std::setprecision(3) << v;
  return os.str();
}

const char* lensName(SimLens lens) {
  switch (lens) {
    case SimLens::kEurocPinhole:
      return "pinhole";
    case SimLens::kKannalaBrandt:
      return "kb";
    case SimLens::kMei:
      return "mei";
  }
  return "?";
}

Eigen::Isometry3d bodyPose(const TrajectoryState& s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = s.q_w_b.normalized().toRotationMatrix();
  T.translation() = s.p_w_b;
  return T;
}

/// Axis-aligned bounds of the body positions on [start_ns, end_ns].
void trajectoryBounds(const SimTrajectory& traj, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  lo->setConstant(std::numeric_limits<double>::max());
  hi->setConstant(-std::numeric_limits<double>::max());
  for (int64_t t = traj.start_ns; t <= traj.end_ns; t += 10'000'000) {
    const Eigen::Vector3d p = traj.spline.evaluateNs(t).p_w_b;
    *lo = lo->cwiseMin(p);
    *hi = hi->cwiseMax(p);
  }
}

/// The hall around the trajectory: the procedural presets fly in the standard 10 x 8 x 4 m hall;
/// replays of real motion get walls 2.5 m beyond their extent. Obstacles keep clear of the
/// trajectory's bounding box grown by 0.4 m.
render::SceneParams sceneFor(const SimTrajectory& traj, uint32_t seed) {
  Eigen::Vector3d lo, hi;
  trajectoryBounds(traj, &lo, &hi);
  render::SceneParams params;
  params.seed = seed;
  if (!traj.procedural) {
    params.hall_min_w = lo - Eigen::Vector3d(2.5, 2.5, 1.0);
    params.hall_max_w = hi + Eigen::Vector3d(2.5, 2.5, 1.5);
  } else {
    const Hall hall;
    params.hall_min_w = hall.min_m;
    params.hall_max_w = hall.max_m;
  }
  params.free_min_w = (lo - Eigen::Vector3d::Constant(0.4)).cwiseMax(params.hall_min_w);
  params.free_max_w = (hi + Eigen::Vector3d::Constant(0.4)).cwiseMin(params.hall_max_w);
  return params;
}

/// Throws std::runtime_error when the body comes within @p margin_m of an obstacle of @p scene
/// on [start_ns, end_ns] (a path flown through another seed's world).
void checkClearOfObstacles(const SimTrajectory& traj, const render::Scene& scene,
                           double margin_m, uint32_t seed, uint32_t scene_seed) {
  for (int64_t t = traj.start_ns; t <= traj.end_ns; t += 10'000'000) {
    const Eigen::Vector3d p = traj.spline.evaluateNs(t).p_w_b;
    const auto fail = [&](const char* what) {
      std::ostringstream os;
      os << "seed " << seed << "'s path comes within " << margin_m << " m of a " << what
         << " of scene seed " << scene_seed << "'s world at t = "
         << 1e-9 * static_cast<double>(t - traj.start_ns) << " s: choose another seed";
      throw std::runtime_error(os.str());
    };
    for (const render::BoxObstacle& b : scene.boxes()) {
      const Eigen::Vector3d lo = b.min_w.array() - margin_m, hi = b.max_w.array() + margin_m;
      if ((p.array() > lo.array()).all() && (p.array() < hi.array()).all()) fail("box");
    }
    for (const render::Pillar& q : scene.pillars()) {
      if ((p.head<2>() - q.center_w).norm() < q.radius_m + margin_m) fail("pillar");
    }
  }
}

void writeCameraSensorYaml(const std::string& path, const camera_models::Camera& camera,
                           const Eigen::Isometry3d& T_b_c, double rate_hz) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  const Eigen::Matrix4d T = T_b_c.matrix();
  out << "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n"
      << "comment: vins generated camera (" << camera_models::modelTypeName(camera.modelType())
      << ")\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out << fmt(T(r, c)) << (r == 3 && c == 3 ? "]\n" : ", ");
  }
  out << "\n# Camera specific definitions.\nrate_hz: " << rate_hz << "\nresolution: ["
      << camera.imageWidth() << ", " << camera.imageHeight() << "]\n";
  const std::vector<double> p = camera.parameters();
  switch (camera.modelType()) {
    case camera_models::ModelType::kPinhole:  // {k1, k2, p1, p2, fx, fy, cx, cy}
      out << "camera_model: pinhole\nintrinsics: [" << fmt(p[4]) << ", " << fmt(p[5]) << ", "
          << fmt(p[6]) << ", " << fmt(p[7]) << "] #fu, fv, cu, cv\n"
          << "distortion_model: radial-tangential\ndistortion_coefficients: [" << fmt(p[0])
          << ", " << fmt(p[1]) << ", " << fmt(p[2]) << ", " << fmt(p[3]) << "]\n";
      break;
    case camera_models::ModelType::kKannalaBrandt:  // {k2, k3, k4, k5, mu, mv, u0, v0}
      out << "camera_model: pinhole\nintrinsics: [" << fmt(p[4]) << ", " << fmt(p[5]) << ", "
          << fmt(p[6]) << ", " << fmt(p[7]) << "] #fu, fv, cu, cv\n"
          << "distortion_model: equidistant\ndistortion_coefficients: [" << fmt(p[0]) << ", "
          << fmt(p[1]) << ", " << fmt(p[2]) << ", " << fmt(p[3]) << "]\n";
      break;
    case camera_models::ModelType::kMei:  // {xi, k1, k2, p1, p2, gamma1, gamma2, u0, v0}
      out << "camera_model: omni\nintrinsics: [" << fmt(p[0]) << ", " << fmt(p[5]) << ", "
          << fmt(p[6]) << ", " << fmt(p[7]) << ", " << fmt(p[8]) << "] #xi, fu, fv, cu, cv\n"
          << "distortion_model: radial-tangential\ndistortion_coefficients: [" << fmt(p[1])
          << ", " << fmt(p[2]) << ", " << fmt(p[3]) << ", " << fmt(p[4]) << "]\n";
      break;
  }
}

/// The camera block in camodocal's layout, as Camera::writeYaml writes it (without its header).
std::string cameraBlock(const camera_models::Camera& camera, const fs::path& scratch) {
  camera.writeYaml(scratch.string());
  std::ifstream in(scratch);
  std::string line, text;
  while (std::getline(in, line)) {
    if (line.rfind("%YAML", 0) == 0 || line.rfind("---", 0) == 0) continue;
    text += line + "\n";
  }
  fs::remove(scratch);
  return text;
}

void writeVinsConfig(const fs::path& path, const camera_models::Camera& camera,
                     const SequenceOptions& o) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  const Eigen::Matrix3d R = o.T_b_c.linear();
  const Eigen::Vector3d t = o.T_b_c.translation();
  const bool time_model = o.td_s != 0.0 || o.rolling_shutter_tr_s > 0.0;
  out << "%YAML:1.0\n"
      << "# vins config for a generated sequence (preset " << o.preset << ", seed " << o.seed
      << (o.sceneSeed() != o.seed ? ", scene seed " + std::to_string(o.sceneSeed()) : "")
      << ", lens " << lensName(o.lens) << "). The parameters of config/euroc/euroc_config.yaml\n"
      << "# (VINS-Mono's EuRoC values, with the simulated sensor's bias walks).\n\n"
      << "imu_topic: \"/imu0\"\nimage_topic: \"/cam0/image_raw\"\noutput_path: \"output/\"\n\n"
      << cameraBlock(camera, path.parent_path() / ".camera_block.yaml") << "\n"
      << "estimate_extrinsic: 0\n"
      << "extrinsicRotation: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: ["
      << fmt(R(0, 0)) << ", " << fmt(R(0, 1)) << ", " << fmt(R(0, 2)) << ",\n          "
      << fmt(R(1, 0)) << ", " << fmt(R(1, 1)) << ", " << fmt(R(1, 2)) << ",\n          "
      << fmt(R(2, 0)) << ", " << fmt(R(2, 1)) << ", " << fmt(R(2, 2)) << "]\n"
      << "extrinsicTranslation: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: ["
      << fmt(t.x()) << ", " << fmt(t.y()) << ", " << fmt(t.z()) << "]\n\n"
      << "max_cnt: 150\nmin_dist: 30\nfreq: 10\nF_threshold: 1.0\nshow_track: 1\nequalize: 1\n"
      << "fisheye: 0\n\n"
      << "max_solver_time: 0.04\nmax_num_iterations: 8\nkeyframe_parallax: 10.0\n\n"
      << "acc_n: 0.08\ngyr_n: 0.004\n"
      << "# the sensor's bias walks over sqrt(dt), as config/euroc/euroc_config.yaml (never below\n"
      << "# the original's 0.00004 and 2.0e-6: a config needs positive values)\n"
      << "acc_w: " << fmt3(std::max(o.imu.vinsAccW(), 4e-5))
      << "\ngyr_w: " << fmt3(std::max(o.imu.vinsGyrW(), 2e-6))
      << "\n"
      << "g_norm: " << fmt(o.imu.gravity_m_s2) << "\n\n"
      << "loop_closure: 1\nload_previous_pose_graph: 0\nfast_relocalization: 0\n"
      << "pose_graph_save_path: \"output/pose_graph/\"\n\n"
      << "# true offset " << fmt(o.td_s) << " s: estimated from 0 when the sequence has one\n"
      << "estimate_td: " << (time_model ? 1 : 0) << "\ntd: 0.0\n\n"
      << "rolling_shutter: " << (o.rolling_shutter_tr_s > 0.0 ? 1 : 0)
      << "\nrolling_shutter_tr: " << fmt(o.rolling_shutter_tr_s) << "\n\n"
      << "save_image: 1\nvisualize_imu_forward: 0\nvisualize_camera_size: 0.4\n";
}

void writeGeneratorYaml(const fs::path& path, const SequenceOptions& o,
                        const SequenceSummary& s) {
  std::ofstream out(path);
  out << "%YAML:1.0\n# Options this sequence was generated with (vins_sim_generate).\n"
      << "preset: " << o.preset << "\nseed: " << o.seed << "\nscene_seed: " << o.sceneSeed()
      << "\nlens: " << lensName(o.lens) << "\ncamera_rate_hz: " << o.camera_rate_hz
      << "\ntd_s: " << fmt(o.td_s)
      << "\nrolling_shutter_tr_s: " << fmt(o.rolling_shutter_tr_s)
      << "\nsupersampling: " << o.supersampling << "\nimage_noise_sigma: " << o.image_noise_sigma
      << "\nexposure_change: " << o.exposure_change << "\nimu_zero_noise: " << o.imu.zero_noise
      << "\nnum_images: " << s.num_images << "\nnum_imu: " << s.num_imu
      << "\nduration_s: " << s.duration_s << "\npeak_speed_m_s: " << s.peak_speed_m_s
      << "\npeak_rate_rad_s: " << s.peak_rate_rad_s << "\n";
}

}  // namespace

SimLens simLensFromName(const std::string& name) {
  if (name == "pinhole") return SimLens::kEurocPinhole;
  if (name == "kb") return SimLens::kKannalaBrandt;
  if (name == "mei") return SimLens::kMei;
  throw std::invalid_argument("unknown lens '" + name + "' (known: pinhole, kb, mei)");
}

camera_models::CameraPtr makeSimCamera(SimLens lens) {
  switch (lens) {
    case SimLens::kEurocPinhole: {
      camera_models::PinholeParams p = camera_models::eurocCam0Params();
      return std::make_shared<camera_models::PinholeCamera>(p);
    }
    case SimLens::kKannalaBrandt: {
      camera_models::KannalaBrandtParams p;
      p.camera_name = "cam0";
      p.image_width = 752;
      p.image_height = 480;
      p.k2 = -0.0113;
      p.k3 = 0.0021;
      p.k4 = -0.0006;
      p.k5 = 0.0001;
      p.mu = 230.0;
      p.mv = 230.0;
      p.u0 = 376.0;
      p.v0 = 240.0;
      return std::make_shared<camera_models::KannalaBrandtCamera>(p);
    }
    case SimLens::kMei: {
      camera_models::MeiParams p;
      p.camera_name = "cam0";
      p.image_width = 752;
      p.image_height = 480;
      p.xi = 1.35;
      p.k1 = -0.10;
      p.k2 = 0.02;
      p.p1 = 0.0002;
      p.p2 = -0.0001;
      p.gamma1 = 540.0;
      p.gamma2 = 540.0;
      p.u0 = 376.0;
      p.v0 = 240.0;
      return std::make_shared<camera_models::MeiCamera>(p);
    }
  }
  throw std::invalid_argument("makeSimCamera: bad lens");
}

Eigen::Isometry3d eurocCam0TBodyCamera() {
  Eigen::Matrix3d R;
  R << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247,
      0.025715529948, -0.0257744366974, 0.00375618835797, 0.999660727178;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Re-orthonormalize the 12-digit rotation so the generator's frames are exact.
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949);
  return T;
}

void SequenceOptions::validate() const {
  if (!(camera_rate_hz > 0.0 && camera_rate_hz <= 200.0)) {
    throw std::invalid_argument("camera rate must be in (0, 200] Hz");
  }
  if (!(std::abs(td_s) <= 0.5)) throw std::invalid_argument("td must be within +-0.5 s");
  if (!(rolling_shutter_tr_s >= 0.0 && rolling_shutter_tr_s <= 0.2)) {
    throw std::invalid_argument("rolling-shutter readout must be in [0, 0.2] s");
  }
  if (supersampling < 1 || supersampling > 8) {
    throw std::invalid_argument("supersampling must be in [1, 8]");
  }
  if (!(image_noise_sigma >= 0.0)) throw std::invalid_argument("image noise must be >= 0");
  if (!(exposure_change >= 0.0 && exposure_change < 1.0)) {
    throw std::invalid_argument("exposure change must be in [0, 1)");
  }
  if (!(max_duration_s >= 0.0)) throw std::invalid_argument("duration must be >= 0");
  imu.validate();
}

render::SceneParams sequenceSceneParams(const SequenceOptions& options,
                                        const SimTrajectory& flown) {
  if (options.sceneSeed() == options.seed) return sceneFor(flown, options.seed);
  return sceneFor(makePreset(options.preset, options.sceneSeed(), options.shared_data_dir),
                  options.sceneSeed());
}

SequenceSummary generateSequence(const SequenceOptions& options, const std::string& out_dir,
                                 bool progress) {
  options.validate();
  SimTrajectory traj = makePreset(options.preset, options.seed, options.shared_data_dir);
  if (options.max_duration_s > 0.0) {
    traj.end_ns = std::min(traj.end_ns, traj.start_ns + static_cast<int64_t>(std::llround(
                                                            options.max_duration_s * 1e9)));
  }
  const fs::path root(out_dir);
  const fs::path cam_dir = root / "mav0" / "cam0";
  fs::create_directories(cam_dir / "data");
  if (options.write_depth) fs::create_directories(cam_dir / "depth");

  SequenceSummary summary;
  summary.folder = fs::absolute(root).lexically_normal().string();
  peakSpeedAndRate(traj, 0.01, &summary.peak_speed_m_s, &summary.peak_rate_rad_s);

  // IMU on the IMU clock over the whole span.
  ImuNoiseParams imu_params = options.imu;
  imu_params.seed = options.seed;
  const ImuSimulation imu = synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, imu_params);
  writeEurocImuFolder(root.string(), traj.spline, imu, imu_params);
  summary.num_imu = static_cast<int>(imu.measured.size());
  summary.duration_s = 1e-9 * static_cast<double>(traj.end_ns - traj.start_ns);

  // Images: exposure (middle row) at true time t on the IMU clock, stamped t - td. Rows of a
  // rolling shutter reach tr/2 either side, and the stamps must stay inside the IMU span.
  const camera_models::CameraPtr camera = makeSimCamera(options.lens);
  writeCameraSensorYaml((cam_dir / "sensor.yaml").string(), *camera, options.T_b_c,
                        options.camera_rate_hz);
  writeVinsConfig(root / "vins_config.yaml", *camera, options);

  auto scene = std::make_shared<render::Scene>(sequenceSceneParams(options, traj));
  if (options.sceneSeed() != options.seed) {
    checkClearOfObstacles(traj, *scene, kObstacleMargin_m, options.seed, options.sceneSeed());
  }
  render::RendererOptions render_options;
  render_options.supersampling = options.supersampling;
  const render::Renderer renderer(scene, camera, render_options);
  const Eigen::Isometry3d T_b_c = options.T_b_c;
  const render::PoseFunction T_w_c_at = [&](double t_s) {
    return bodyPose(traj.spline.evaluate(t_s)) * T_b_c;
  };

  const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / options.camera_rate_hz));
  const int64_t td_ns = static_cast<int64_t>(std::llround(options.td_s * 1e9));
  // Rows of a rolling shutter reach tr/2 either side of the middle row's time.
  const int64_t guard_ns =
      static_cast<int64_t>(std::llround(0.5 * options.rolling_shutter_tr_s * 1e9)) +
      std::abs(td_ns);
  std::ofstream csv(cam_dir / "data.csv");
  csv << "#timestamp [ns],filename\n";
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 1};
  const auto t_start = std::chrono::steady_clock::now();
  int k = 0;
  // Exposures on the IMU grid (when the camera period is a multiple of the IMU's), as in EuRoC.
  const int64_t imu_period_ns = imu_params.periodNs();
  const int64_t first_ns =
      traj.start_ns + (guard_ns + imu_period_ns - 1) / imu_period_ns * imu_period_ns;
  const int64_t last_ns = options.render_images ? traj.end_ns - guard_ns : traj.start_ns - 1;
  for (int64_t t_true = first_ns; t_true <= last_ns; t_true += period_ns, ++k) {
    const int64_t stamp = t_true - td_ns;
    const double t_s = traj.spline.toSeconds(t_true);
    render::FrameOptions frame;
    frame.noise_sigma = options.image_noise_sigma;
    frame.noise_seed = static_cast<uint64_t>(options.seed) * 1'000'003ULL + static_cast<uint64_t>(k);
    frame.gain = 1.0 + options.exposure_change * std::sin(2.0 * M_PI * t_s / 7.0);
    cv::Mat depth;
    cv::Mat* depth_out = options.write_depth ? &depth : nullptr;
    const cv::Mat image =
        options.rolling_shutter_tr_s > 0.0
            ? renderer.renderRollingShutter(T_w_c_at, t_s, options.rolling_shutter_tr_s, frame,
                                            depth_out)
            : renderer.render(T_w_c_at(t_s), frame, depth_out);
    const std::string name = std::to_string(stamp) + ".png";
    if (!cv::imwrite((cam_dir / "data" / name).string(), image, png_params)) {
      throw std::runtime_error("cannot write " + (cam_dir / "data" / name).string());
    }
    if (options.write_depth) {
      cv::Mat depth_mm;
      cv::Mat finite = depth == depth;  // NaN where nothing was hit -> 0
      depth.convertTo(depth_mm, CV_16U, 1000.0);
      depth_mm.setTo(0, ~finite);
      cv::imwrite((cam_dir / "depth" / name).string(), depth_mm, png_params);
    }
    csv << stamp << "," << name << "\n";
    if (progress && (k + 1) % 50 == 0) {
      std::cerr << "  rendered " << (k + 1) << " frames (t = " << std::fixed
                << std::setprecision(1) << t_s << " s)\n";
    }
  }
  summary.num_images = k;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  summary.render_s_per_frame = k > 0 ? seconds / k : 0.0;
  if (!csv) throw std::runtime_error("error writing " + (cam_dir / "data.csv").string());
  writeGeneratorYaml(root / "generator.yaml", options, summary);
  return summary;
}

}  // namespace vins::sim
