#pragma once
/// @file
/// @brief Gate of a new frame against the window before it is added: the window's solved points
/// projected into the IMU-predicted pose of the new frame must land near the new observations.
///
/// The original has no such check: a frame whose tracked points are garbage (a tracker that lost
/// its lock but kept its ids) enters the window, and since every point is wrong together the
/// robust loss cannot reject them: on generated data three such frames took the window to 0.72 m
/// of error with no failure detected. Between two frames 0.1 s apart the IMU prediction is good to
/// millimetres and a fraction of a degree, so a healthy frame has nearly every point within a few
/// pixels of its prediction, while a garbage frame has almost none.

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>

#include "vins/feature_tracker/feature_frame.h"

namespace vins::estimator {

struct FrameConsistencyParams {
  bool enabled = true;
  /// A point agrees when its prediction is within this on a virtual camera of
  /// `focal_px` focal length [px] (the F-test's convention).
  double gate_px = 20.0;
  double focal_px = 460.0;
  /// Points used: solved with at least this many observations in the window.
  int min_observations = 4;
  /// No verdict below this many checked points.
  int min_checked = 15;
  /// The frame is inconsistent when fewer than this fraction of the checked points agree.
  double min_agreeing_fraction = 0.25;
};

struct FrameConsistency {
  int checked = 0;   ///< points of the frame with a usable world point
  int agreeing = 0;  ///< of those, within gate_px of the prediction
  double median_error_px = 0.0;
  bool consistent = true;  ///< false only with at least min_checked points
};

/// @brief Compares @p frame's points with @p points_w (world points by feature id), projected
/// with the camera pose @p R_w_c, @p p_w_c (the IMU prediction). A point behind the camera
/// disagrees.
FrameConsistency checkFrameConsistency(const tracker::FeatureFrame& frame,
                                       const std::unordered_map<std::int64_t, Eigen::Vector3d>& points_w,
                                       const Eigen::Matrix3d& R_w_c, const Eigen::Vector3d& p_w_c,
                                       const FrameConsistencyParams& params);

}  // namespace vins::estimator
