#pragma once
/// @file
/// @brief Pairs each feature frame with the IMU samples up to its state time, like the original's
/// getMeasurements + the IMU loop of its process thread: the frame at image stamp t is processed
/// with every IMU sample up to t + td, the last one linearly interpolated at t + td. It waits
/// (never drops) while the IMU lags, and discards frames older than the first IMU sample.

#include <cstdint>
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "vins/estimator/imu_types.h"
#include "vins/feature_tracker/feature_frame.h"

namespace vins::estimator {

/// @brief A frame and the IMU samples since the previous frame's state time.
struct SyncedMeasurement {
  tracker::FeatureFrame frame;
  std::vector<ImuSample> imu;  ///< increasing; the last one at the frame's state time
};

/// @brief Counters of what the synchronizer dropped, for the logs and the summary.
struct SyncStats {
  int64_t imu_out_of_order = 0;   ///< IMU samples not newer than the previous one
  int64_t frames_before_imu = 0;  ///< frames older than the first IMU sample
};

class MeasurementSynchronizer {
 public:
  /// @brief Adds an IMU sample; samples that are not newer than the previous one are dropped and
  /// counted.
  void addImu(const ImuSample& sample);
  /// @brief Adds a frame (in stamp order).
  void addFrame(const tracker::FeatureFrame& frame);
  /// @brief The next frame with its IMU, when the IMU has reached its state time (stamp + td).
  std::optional<SyncedMeasurement> next(double td_s);
  /// @brief Forgets the frames and the IMU (after a restart the IMU stream is kept).
  void clearFrames() { frames_.clear(); }
  /// @brief Forgets the frames, the IMU, the interpolation boundary and the last IMU stamp (the
  /// counters stay): after a discontinuity of the IMU stream (ImuGuard's kRestart: a long gap or
  /// a clock reset) no frame is integrated across it; frames older than the next sample are then
  /// dropped as frames_before_imu.
  void restart();
  std::size_t pendingFrames() const { return frames_.size(); }
  const SyncStats& stats() const { return stats_; }

 private:
  std::deque<ImuSample> imu_;
  std::deque<tracker::FeatureFrame> frames_;
  std::optional<ImuSample> boundary_;  ///< the (interpolated) sample at the last state time
  int64_t last_imu_t_ns_ = INT64_MIN;
  SyncStats stats_;
};

/// @brief Linear interpolation of two IMU samples at @p t_ns (a.t_ns <= t_ns <= b.t_ns).
ImuSample interpolateImu(const ImuSample& a, const ImuSample& b, int64_t t_ns);

}  // namespace vins::estimator
