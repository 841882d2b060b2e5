#pragma once
/// @file
/// @brief Per-feature observations across the sliding window: keyframe decision by parallax,
/// triangulation, inverse-depth bookkeeping when frames leave the window, outlier removal.
///
/// Window frames are indexed 0 (oldest) .. window_size (newest). A track starts in the frame of
/// its first observation in the window (start_frame) and has one observation per consecutive
/// frame after it. Its depth is the depth along z in the camera of start_frame; the optimizer
/// estimates its inverse.

#include <Eigen/Core>
#include <cstdint>
#include <list>
#include <unordered_map>
#include <utility>
#include <vector>

#include "vins/feature_tracker/feature_frame.h"

namespace vins::estimator {

/// @brief One observation of a feature in one window frame.
struct FeatureObservation {
  Eigen::Vector3d xyz;                 ///< normalized (x, y, 1)
  Eigen::Vector2d uv_px;               ///< pixel (the row gives the rolling-shutter time)
  Eigen::Vector2d velocity_per_s;      ///< normalized units per second
  double td_s = 0.0;                   ///< the time offset in use when it was added
};

/// @brief A feature tracked across the window.
struct FeatureTrack {
  enum class State { kNotSolved, kSolved, kFailed };
  std::int64_t id = -1;
  int start_frame = 0;
  std::vector<FeatureObservation> observations;  ///< frames start_frame, start_frame + 1, ...
  double depth_m = -1.0;                         ///< in start_frame's camera; <= 0: unknown
  State state = State::kNotSolved;

  int endFrame() const { return start_frame + static_cast<int>(observations.size()) - 1; }
};

/// @brief Tunables of the feature manager (VINS-Mono's values by default).
struct FeatureManagerParams {
  int window_size = 10;              ///< frames in the window besides the newest
  double min_parallax = 10.0 / 460;  ///< keyframe_parallax over the virtual focal length
  int min_tracked_for_keyframe = 20;  ///< fewer tracked features: always a keyframe
  double init_depth_m = 5.0;         ///< depth for a point whose triangulation failed
  double min_depth_m = 0.1;          ///< triangulated depth below this counts as failed
};

/// @brief The window's features.
class FeatureManager {
 public:
  explicit FeatureManager(const FeatureManagerParams& params = {});

  /// @brief Adds the publishable points of @p frame as window frame @p frame_index; returns true
  /// when the second newest frame should be kept as a keyframe (too few tracked features, or
  /// mean parallax between the second and third newest frames >= min_parallax), false when it
  /// should be dropped (MARGIN_SECOND_NEW).
  bool addFrame(int frame_index, const tracker::FeatureFrame& frame, double td_s);

  /// @brief Pairs of normalized points of the features seen in both frames @p a and @p b.
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> correspondences(int a, int b) const;

  /// @brief Features usable by the optimizer: seen at least twice and starting early enough
  /// (start_frame < window_size - 2) to be constrained.
  bool isUsable(const FeatureTrack& track) const;
  /// @brief Number of usable features.
  int usableCount() const;

  /// @brief Triangulates every usable feature without a depth from all its observations (linear
  /// SVD), given body poses of the window and the extrinsic. Depth below min_depth_m becomes
  /// init_depth_m.
  void triangulate(const std::vector<Eigen::Matrix3d>& R_w_b, const std::vector<Eigen::Vector3d>& p_w_b,
                   const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c);

  /// @brief Inverse depths of the usable features, in list order (the optimizer's blocks).
  std::vector<double> inverseDepths() const;
  /// @brief Writes back optimized inverse depths (same order as inverseDepths()); a negative
  /// depth marks the feature failed.
  void setInverseDepths(const std::vector<double>& inverse_depths);
  /// @brief Forgets every depth (before a re-triangulation).
  void clearDepths();
  /// @brief Drops failed features.
  void removeFailures();
  /// @brief Drops the features with these ids.
  void removeIds(const std::vector<std::int64_t>& ids);

  /// @brief The oldest frame leaves the window before initialization: observations shift.
  void removeOldest();
  /// @brief The oldest frame leaves after initialization: a feature starting there moves its
  /// depth to its new start frame through the two camera poses (R_w_c, p_w_c of the old and the
  /// new start frame).
  void removeOldestShiftDepth(const Eigen::Matrix3d& R_w_c_old, const Eigen::Vector3d& p_w_c_old,
                              const Eigen::Matrix3d& R_w_c_new, const Eigen::Vector3d& p_w_c_new);
  /// @brief The second newest frame (index @p newest - 1) leaves: its observations are removed
  /// and the newest frame takes its index.
  void removeSecondNewest(int newest);

  /// @brief Every feature, in a stable order (first seen first).
  const std::list<FeatureTrack>& tracks() const { return tracks_; }
  std::list<FeatureTrack>& tracks() { return tracks_; }
  /// @brief Features of the newest frame that were already tracked (for the keyframe rule and
  /// the failure check).
  int lastTrackedCount() const { return last_tracked_; }
  void clear();
  const FeatureManagerParams& params() const { return params_; }

 private:
  void erase(std::list<FeatureTrack>::iterator it);

  FeatureManagerParams params_;
  std::list<FeatureTrack> tracks_;
  std::unordered_map<std::int64_t, std::list<FeatureTrack>::iterator> by_id_;
  int last_tracked_ = 0;
};

}  // namespace vins::estimator
