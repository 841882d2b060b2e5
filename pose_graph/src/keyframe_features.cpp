#include "vins/pose_graph/keyframe_features.h"

namespace vins::pose_graph {

std::vector<BriefDescriptor> KeyframeFeatures::allDescriptors() const {
  std::vector<BriefDescriptor> all;
  all.reserve(window_descriptors.size() + fast_descriptors.size());
  all.insert(all.end(), window_descriptors.begin(), window_descriptors.end());
  all.insert(all.end(), fast_descriptors.begin(), fast_descriptors.end());
  return all;
}

std::vector<cv::Point2f> KeyframeFeatures::allPixels() const {
  std::vector<cv::Point2f> all;
  all.reserve(window_px.size() + fast_px.size());
  all.insert(all.end(), window_px.begin(), window_px.end());
  all.insert(all.end(), fast_px.begin(), fast_px.end());
  return all;
}

size_t KeyframeFeatures::memoryBytes() const {
  return window_px.capacity() * sizeof(cv::Point2f) + window_ids.capacity() * sizeof(int) +
         window_descriptors.capacity() * sizeof(BriefDescriptor) +
         fast_px.capacity() * sizeof(cv::Point2f) +
         fast_descriptors.capacity() * sizeof(BriefDescriptor);
}

KeyframeFeatures extractKeyframeFeatures(const cv::Mat& image,
                                         const std::vector<cv::Point2f>& window_px,
                                         const KeyframeFeatureParams& params,
                                         FastThresholdHint* fast_hint) {
  const BriefExtractor extractor(params.brief);
  const cv::Mat smoothed = extractor.smooth(image);  // validates the image
  KeyframeFeatures f;
  f.window_px.reserve(window_px.size());
  f.window_ids.reserve(window_px.size());
  f.window_descriptors.reserve(window_px.size());
  std::vector<BriefDescriptor> descriptors;
  std::vector<uint8_t> described;
  extractor.describeAll(smoothed, window_px, &descriptors, &described);
  for (size_t i = 0; i < window_px.size(); ++i) {
    if (described[i] == 0) continue;
    f.window_px.push_back(window_px[i]);
    f.window_ids.push_back(static_cast<int>(i));
    f.window_descriptors.push_back(descriptors[i]);
  }
  // FAST runs on the raw image (as the original); only the tests see the smoothed one.
  const std::vector<cv::Point2f> corners =
      detectFastCorners(image, params.fast, fast_hint, extractor.borderPx());
  f.fast_px.reserve(corners.size());
  f.fast_descriptors.reserve(corners.size());
  extractor.describeAll(smoothed, corners, &descriptors, &described);
  for (size_t i = 0; i < corners.size(); ++i) {
    if (described[i] == 0) continue;  // never: detectFastCorners checks bounds
    f.fast_px.push_back(corners[i]);
    f.fast_descriptors.push_back(descriptors[i]);
  }
  return f;
}

}  // namespace vins::pose_graph
