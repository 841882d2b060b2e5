#pragma once
/// @file
/// @brief The estimator node's queue between the ROS callbacks and its worker thread.

#include <condition_variable>
#include <deque>
#include <mutex>
#include <utility>
#include <variant>
#include <vector>

#include "vins/estimator/imu_types.h"
#include "vins/estimator/relocalization.h"
#include "vins/feature_tracker/feature_frame.h"

namespace vins::estimator::ros_node {

/// @brief A restart of the tracker (/feature_tracker/restart), or of the IMU stream (a gap too
/// long to bridge, a clock reset: ImuGuard's kRestart): reset the estimator here, in order.
struct RestartRequest {
  bool imu_discontinuity = false;  ///< the synchronizer forgets its IMU too
};

/// @brief One input of the worker, kept in arrival order so a restart falls between the right
/// frames.
/// A verified loop from the pose graph (/pose_graph/match_points) for the next window solve.
using Measurement =
    std::variant<ImuSample, tracker::FeatureFrame, RestartRequest, RelocalizationRequest>;

/// @brief A FIFO of measurements: the callbacks push(), the worker waitAndTake()s everything
/// queued. shutdown() wakes the worker, which then stops; later pushes are ignored.
class MeasurementBuffer {
 public:
  void push(Measurement m) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (shutdown_) return;
      queue_.push_back(std::move(m));
    }
    cv_.notify_one();
  }

  /// @brief Blocks until something is queued or shutdown(); moves everything queued into @p out
  /// (appended). Returns false, leaving @p out alone, once shut down.
  bool waitAndTake(std::vector<Measurement>* out) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return shutdown_ || !queue_.empty(); });
    if (shutdown_) return false;
    while (!queue_.empty()) {
      out->push_back(std::move(queue_.front()));
      queue_.pop_front();
    }
    return true;
  }

  void shutdown() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      shutdown_ = true;
      queue_.clear();
    }
    cv_.notify_all();
  }

  bool isShutdown() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return shutdown_;
  }

  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Measurement> queue_;
  bool shutdown_ = false;
};

}  // namespace vins::estimator::ros_node
