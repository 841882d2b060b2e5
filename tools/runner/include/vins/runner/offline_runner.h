#pragma once
/// @file
/// @brief The offline runner: tracker -> synchronizer -> estimator in one process, as fast as the
/// CPU allows and deterministic (same input, same output), writing the original's result files.

#include <Eigen/Core>
#include <optional>
#include <string>

namespace vins::runner {

struct RunnerOptions {
  std::string config_path;   ///< a VINS-Mono style config
  std::string dataset_path;  ///< a folder holding mav0/ (EuRoC ASL)
  std::string out_dir;       ///< overrides the config's output_path when not empty
  bool progress = false;     ///< a progress bar on stderr
};

/// @brief Median and 95th percentile of a per-frame time [ms].
struct TimingStat {
  double median_ms = 0.0;
  double p95_ms = 0.0;
  double mean_ms = 0.0;
  std::size_t count = 0;
};

struct RunSummary {
  int images = 0;                          ///< images given to the tracker
  int frames = 0;                          ///< frames processed by the estimator
  int tracked_frames = 0;                  ///< frames written to the result (after init)
  std::optional<double> initialized_at_s;  ///< data time from the first image
  int failure_resets = 0;
  int restarts = 0;                        ///< tracker restarts (stamp jumps)
  double td_s = 0.0;
  Eigen::Matrix3d R_b_c = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_b_c = Eigen::Vector3d::Zero();
  double cpu_s = 0.0;
  double wall_s = 0.0;
  double data_s = 0.0;  ///< duration of the image stream
  TimingStat tracker, preintegration, optimization, marginalization, initialization;
  int64_t skipped_imu_rows = 0, unreadable_images = 0, imu_out_of_order = 0, frames_before_imu = 0;
  std::string result_path;
};

/// @brief Runs the whole sequence; writes <out>/vins_result_no_loop.csv, summary.json and, when
/// the extrinsic is estimated, extrinsic_parameter.csv. Throws std::runtime_error or
/// vins::ConfigError with a clear message on a bad config or dataset.
RunSummary runOffline(const RunnerOptions& options);

/// @brief summary.json's text.
std::string summaryJson(const RunSummary& s);

}  // namespace vins::runner
