#pragma once
/// @file
/// @brief The described points of one keyframe: the estimator's window features plus newly
/// detected FAST corners (paper section VII-A: "in addition to the corner features that are used
/// for the monocular VIO, 500 more corners are detected and described by the BRIEF descriptor").

#include <cstddef>
#include <opencv2/core.hpp>
#include <vector>

#include "vins/pose_graph/brief.h"

namespace vins::pose_graph {

/// @brief How a keyframe's points are detected and described.
struct KeyframeFeatureParams {
  BriefParams brief;
  FastParams fast;  ///< threshold 20, 500 corners
};

/// @brief Described points of one keyframe. The raw image is not kept (as the original).
struct KeyframeFeatures {
  /// Window features that could be described (far enough from the border), in input order.
  std::vector<cv::Point2f> window_px;
  std::vector<int> window_ids;  ///< index of each kept point in the input window-point list
  std::vector<BriefDescriptor> window_descriptors;
  /// The new FAST corners (all describable by construction).
  std::vector<cv::Point2f> fast_px;
  std::vector<BriefDescriptor> fast_descriptors;

  size_t numWindow() const { return window_px.size(); }
  size_t numFast() const { return fast_px.size(); }
  /// @brief Window then FAST descriptors: what the bag of words and the candidate matching use.
  std::vector<BriefDescriptor> allDescriptors() const;
  /// @brief Window then FAST pixels, aligned with allDescriptors().
  std::vector<cv::Point2f> allPixels() const;
  /// @brief Heap bytes held (capacity of every vector).
  size_t memoryBytes() const;
};

/// @brief Describes @p window_px (dropping points within kBriefMaxOffsetPx of the border) and
/// detects and describes the FAST corners of @p image (CV_8UC1). @p fast_hint: see
/// detectFastCorners() (speed only).
KeyframeFeatures extractKeyframeFeatures(const cv::Mat& image,
                                         const std::vector<cv::Point2f>& window_px,
                                         const KeyframeFeatureParams& params = {},
                                         FastThresholdHint* fast_hint = nullptr);

}  // namespace vins::pose_graph
