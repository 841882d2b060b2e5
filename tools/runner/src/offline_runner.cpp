#include "vins/runner/offline_runner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <unistd.h>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/common/config_reader.h"
#include "vins/estimator/estimator.h"
#include "vins/estimator/measurement_sync.h"
#include "vins/feature_tracker/feature_tracker.h"
#include "vins/runner/euroc_dataset.h"

namespace vins::runner {

namespace {

namespace fs = std::filesystem;

TimingStat stat(std::vector<double> v) {
  TimingStat s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median_ms = v[v.size() / 2];
  s.p95_ms = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(v.size())))];
  double sum = 0.0;
  for (double x : v) sum += x;
  s.mean_ms = sum / static_cast<double>(v.size());
  return s;
}

double cpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

/// VINS-Mono's vins_result_no_loop.csv row, with an exact integer stamp.
void writeResultRow(std::ostream& out, const estimator::NavState& s, int64_t t_ns) {
  out << t_ns << std::setprecision(9) << std::fixed << "," << s.p_w_b.x() << "," << s.p_w_b.y()
      << "," << s.p_w_b.z() << "," << s.q_w_b.w() << "," << s.q_w_b.x() << "," << s.q_w_b.y()
      << "," << s.q_w_b.z() << "," << s.v_w.x() << "," << s.v_w.y() << "," << s.v_w.z() << ",\n";
  out.unsetf(std::ios::fixed);
}

void writeExtrinsic(const std::string& path, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  cv::Mat Rm(3, 3, CV_64F), tm(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Rm.at<double>(r, c) = R(r, c);
    tm.at<double>(r, 0) = t(r);
  }
  fs << "extrinsicRotation" << Rm << "extrinsicTranslation" << tm;
}

void progressBar(double fraction, double data_t_s) {
  const int width = 40;
  const int filled = static_cast<int>(fraction * width);
  std::fprintf(stderr, "\r[%s%s] %5.1f%%  t = %.1f s", std::string(static_cast<std::size_t>(filled), '#').c_str(),
               std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), 100.0 * fraction,
               data_t_s);
}

}  // namespace

RunSummary runOffline(const RunnerOptions& options) {
  const auto wall0 = std::chrono::steady_clock::now();
  const double cpu0 = cpuSeconds();
  const ConfigReader reader(options.config_path);
  const camera_models::CameraPtr camera = camera_models::cameraFromConfig(reader);
  const tracker::TrackerParams tracker_params = tracker::TrackerParams::fromConfig(reader);
  estimator::EstimatorParams est_params = estimator::EstimatorParams::fromConfig(reader);
  if (!options.out_dir.empty()) est_params.output_path = fs::absolute(options.out_dir).string();
  fs::create_directories(est_params.output_path);

  const EurocDataset data = EurocDataset::load(options.dataset_path);
  tracker::FeatureTracker tracker(tracker_params, camera);
  estimator::EstimatorOptions est_options;
  est_options.use_solver_time_limit = false;  // deterministic: iterations only, not wall time
  estimator::Estimator estimator(est_params, est_options);
  estimator::MeasurementSynchronizer sync;

  RunSummary summary;
  summary.result_path = est_params.resultNoLoopPath();
  summary.skipped_imu_rows = data.skipped_imu_rows;
  std::ofstream result(summary.result_path);
  if (!result) throw std::runtime_error(summary.result_path + ": cannot be written");

  std::vector<double> t_tracker, t_pre, t_opt, t_marg, t_init;
  std::size_t imu_next = 0;
  const int64_t t_first = data.images.front().t_ns;
  const bool tty = options.progress && isatty(STDERR_FILENO);
  for (std::size_t k = 0; k < data.images.size(); ++k) {
    const ImageEntry& entry = data.images[k];
    const cv::Mat image = cv::imread(entry.path, cv::IMREAD_GRAYSCALE);
    ++summary.images;
    if (image.empty()) {
      ++summary.unreadable_images;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const tracker::FeatureFrame frame = tracker.processImage(entry.t_ns, image);
    t_tracker.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (frame.restart) {
      ++summary.restarts;
      sync.clearFrames();
      estimator.reset();
    }
    if (frame.publish) sync.addFrame(frame);
    // Feed the IMU up to a little past the frame's state time (td may be estimated).
    const int64_t horizon = entry.t_ns + static_cast<int64_t>(std::llround((estimator.td_s() + 0.05) * 1e9));
    while (imu_next < data.imu.size() && data.imu[imu_next].t_ns <= horizon) sync.addImu(data.imu[imu_next++]);
    const bool last_image = k + 1 == data.images.size();
    if (last_image) {
      while (imu_next < data.imu.size()) sync.addImu(data.imu[imu_next++]);
    }
    while (auto m = sync.next(estimator.td_s())) {
      estimator.processFrame(m->frame, m->imu);
      ++summary.frames;
      const estimator::FrameTimings& ft = estimator.timings();
      t_pre.push_back(ft.preintegration_ms);
      if (ft.initialization_ms > 0.0) t_init.push_back(ft.initialization_ms);
      if (estimator.tracking()) {
        t_opt.push_back(ft.optimization_ms);
        t_marg.push_back(ft.marginalization_ms);
        writeResultRow(result, estimator.newestState(), m->frame.t_ns);
        ++summary.tracked_frames;
      }
    }
    if (tty && (k % 10 == 0 || last_image)) {
      progressBar(static_cast<double>(k + 1) / static_cast<double>(data.images.size()),
                  1e-9 * static_cast<double>(entry.t_ns - t_first));
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  result.close();

  summary.data_s = 1e-9 * static_cast<double>(data.images.back().t_ns - t_first);
  if (const auto t = estimator.firstInitializedNs()) {
    summary.initialized_at_s = 1e-9 * static_cast<double>(*t - t_first);
  }
  summary.failure_resets = estimator.failureCount();
  summary.td_s = estimator.td_s();
  summary.R_b_c = estimator.R_b_c();
  summary.p_b_c = estimator.p_b_c();
  summary.imu_out_of_order = sync.stats().imu_out_of_order;
  summary.frames_before_imu = sync.stats().frames_before_imu;
  summary.tracker = stat(t_tracker);
  summary.preintegration = stat(t_pre);
  summary.optimization = stat(t_opt);
  summary.marginalization = stat(t_marg);
  summary.initialization = stat(t_init);
  if (est_params.extrinsic_mode != estimator::ExtrinsicMode::kFixed) {
    writeExtrinsic(est_params.extrinsicResultPath(), summary.R_b_c, summary.p_b_c);
  }
  summary.cpu_s = cpuSeconds() - cpu0;
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::ofstream(fs::path(est_params.output_path) / "summary.json") << summaryJson(summary);
  return summary;
}

std::string summaryJson(const RunSummary& s) {
  std::ostringstream o;
  o << std::setprecision(10);
  const auto timing = [&](const char* name, const TimingStat& t, bool last = false) {
    o << "    \"" << name << "\": {\"median_ms\": " << t.median_ms << ", \"p95_ms\": " << t.p95_ms
      << ", \"mean_ms\": " << t.mean_ms << ", \"count\": " << t.count << "}" << (last ? "\n" : ",\n");
  };
  o << "{\n  \"frames\": " << s.frames << ",\n  \"images\": " << s.images
    << ",\n  \"tracked_frames\": " << s.tracked_frames << ",\n  \"initialized_at_s\": ";
  if (s.initialized_at_s) {
    o << *s.initialized_at_s;
  } else {
    o << "null";
  }
  o << ",\n  \"failure_resets\": " << s.failure_resets << ",\n  \"restarts\": " << s.restarts
    << ",\n  \"td_s\": " << s.td_s << ",\n  \"R_b_c\": [";
  for (int i = 0; i < 9; ++i) o << s.R_b_c(i / 3, i % 3) << (i < 8 ? ", " : "]");
  o << ",\n  \"p_b_c\": [" << s.p_b_c.x() << ", " << s.p_b_c.y() << ", " << s.p_b_c.z() << "]"
    << ",\n  \"cpu_s\": " << s.cpu_s << ",\n  \"wall_s\": " << s.wall_s << ",\n  \"data_s\": " << s.data_s
    << ",\n  \"skipped_imu_rows\": " << s.skipped_imu_rows
    << ",\n  \"unreadable_images\": " << s.unreadable_images
    << ",\n  \"imu_out_of_order\": " << s.imu_out_of_order
    << ",\n  \"frames_before_imu\": " << s.frames_before_imu << ",\n  \"timing\": {\n";
  timing("tracker", s.tracker);
  timing("preintegration", s.preintegration);
  timing("initialization", s.initialization);
  timing("optimization", s.optimization);
  timing("marginalization", s.marginalization, true);
  o << "  }\n}\n";
  return o.str();
}

}  // namespace vins::runner
