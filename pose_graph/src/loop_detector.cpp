#include "vins/pose_graph/loop_detector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <stdexcept>

namespace vins::pose_graph {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

void LoopVerificationParams::validate() const {
  auto fail = [](const char* what) {
    throw std::invalid_argument(std::string("LoopVerificationParams: ") + what);
  };
  if (max_hamming < 1 || max_hamming > kBriefBits + 1) fail("max_hamming out of [1, 257]");
  if (min_loop_inliers < 0) fail("min_loop_inliers < 0");
  if (!(virtual_focal_px > 0.0)) fail("virtual_focal_px must be > 0");
  if (!(fundamental_threshold_px > 0.0)) fail("fundamental_threshold_px must be > 0");
  if (!(pnp_threshold_px > 0.0)) fail("pnp_threshold_px must be > 0");
  if (!(fundamental_confidence > 0.0 && fundamental_confidence < 1.0)) {
    fail("fundamental_confidence out of (0, 1)");
  }
  if (!(pnp_confidence > 0.0 && pnp_confidence < 1.0)) fail("pnp_confidence out of (0, 1)");
  if (pnp_iterations < 1) fail("pnp_iterations < 1");
  if (!(max_relative_yaw_deg > 0.0)) fail("max_relative_yaw_deg must be > 0");
  if (!(max_relative_translation_m > 0.0)) fail("max_relative_translation_m must be > 0");
  if (!(max_tilt_error_deg > 0.0)) fail("max_tilt_error_deg must be > 0");
}

size_t LoopKeyframe::memoryBytes() const {
  size_t bytes = features.memoryBytes() + window_points_w.capacity() * sizeof(Eigen::Vector3d) +
                 bow.capacity() * sizeof(BowVector::value_type) +
                 direct.capacity() * sizeof(FeatureVector::value_type);
  for (const auto& node : direct) bytes += node.second.capacity() * sizeof(uint32_t);
  return bytes;
}

LoopKeyframe makeLoopKeyframe(int index, int64_t t_ns, const Eigen::Isometry3d& T_w_b,
                              const cv::Mat& image, const std::vector<cv::Point2f>& window_px,
                              const std::vector<Eigen::Vector3d>& window_points_w,
                              const Vocabulary& vocabulary,
                              const KeyframeFeatureParams& feature_params, int direct_index_level,
                              FastThresholdHint* fast_hint) {
  if (!window_points_w.empty() && window_points_w.size() != window_px.size()) {
    throw std::invalid_argument("makeLoopKeyframe: " + std::to_string(window_px.size()) +
                                " window points but " + std::to_string(window_points_w.size()) +
                                " 3-D points");
  }
  LoopKeyframe kf;
  kf.index = index;
  kf.t_ns = t_ns;
  kf.T_w_b = T_w_b;
  kf.features = extractKeyframeFeatures(image, window_px, feature_params, fast_hint);
  if (!window_points_w.empty()) {
    kf.window_points_w.reserve(kf.features.window_ids.size());
    for (int id : kf.features.window_ids) kf.window_points_w.push_back(window_points_w[id]);
  }
  vocabulary.transform(kf.features.allDescriptors(), &kf.bow, &kf.direct, direct_index_level);
  return kf;
}

std::vector<DescriptorMatch> matchDescriptors(const std::vector<BriefDescriptor>& query,
                                              const std::vector<BriefDescriptor>& old,
                                              int max_hamming) {
  std::vector<DescriptorMatch> out;
  for (size_t i = 0; i < query.size(); ++i) {
    int best = -1, best_dist = kBriefBits + 1;
    for (size_t j = 0; j < old.size(); ++j) {
      const int d = hammingDistance(query[i], old[j]);
      if (d < best_dist) {
        best_dist = d;
        best = static_cast<int>(j);
      }
    }
    if (best >= 0 && best_dist < max_hamming) {
      out.push_back(DescriptorMatch{static_cast<int>(i), best, best_dist});
    }
  }
  return out;
}

std::vector<DescriptorMatch> matchDescriptorsDirect(const std::vector<BriefDescriptor>& query,
                                                    const FeatureVector& query_direct,
                                                    const std::vector<BriefDescriptor>& old,
                                                    const FeatureVector& old_direct,
                                                    int max_hamming) {
  std::vector<DescriptorMatch> out;
  auto iq = query_direct.begin();
  auto io = old_direct.begin();
  while (iq != query_direct.end() && io != old_direct.end()) {
    if (iq->first < io->first) {
      ++iq;
    } else if (io->first < iq->first) {
      ++io;
    } else {
      for (uint32_t qi : iq->second) {
        if (qi >= query.size()) continue;
        int best = -1, best_dist = kBriefBits + 1;
        for (uint32_t oj : io->second) {
          if (oj >= old.size()) continue;
          const int d = hammingDistance(query[qi], old[oj]);
          if (d < best_dist || (d == best_dist && static_cast<int>(oj) < best)) {
            best_dist = d;
            best = static_cast<int>(oj);
          }
        }
        if (best >= 0 && best_dist < max_hamming) {
          out.push_back(DescriptorMatch{static_cast<int>(qi), best, best_dist});
        }
      }
      ++iq;
      ++io;
    }
  }
  std::sort(out.begin(), out.end(),
            [](const DescriptorMatch& a, const DescriptorMatch& b) { return a.query < b.query; });
  return out;
}

std::vector<uint8_t> epipolarInliers(const std::vector<cv::Point2f>& a,
                                     const std::vector<cv::Point2f>& b, double threshold_px,
                                     double confidence) {
  constexpr int kMaxIterations = 1000;
  constexpr size_t kMinPairs = 8;
  std::vector<uint8_t> none(a.size(), 0);
  if (a.size() != b.size() || a.size() < kMinPairs) return none;
  std::vector<uint8_t> mask;
  cv::Mat F;
  try {
    F = cv::findFundamentalMat(a, b, cv::USAC_FM_8PTS, threshold_px, confidence, kMaxIterations,
                               mask);
  } catch (const cv::Exception&) {
    return none;  // e.g. all pairs on one point: no model
  }
  if (F.empty() || mask.size() != a.size()) return none;
  for (uint8_t& m : mask) m = m != 0;
  return mask;
}

double relativeYawDeg(const Eigen::Matrix3d& R_w_a, const Eigen::Matrix3d& R_w_b) {
  const Eigen::Matrix3d R = R_w_a * R_w_b.transpose();
  // ZYX yaw of the world-frame rotation; for a rotation about z alone this is its angle.
  double yaw = std::atan2(R(1, 0), R(0, 0)) * 180.0 / M_PI;
  if (yaw <= -180.0) yaw += 360.0;
  return yaw;
}

LoopVerifier::LoopVerifier(camera_models::CameraPtr camera, const Eigen::Isometry3d& T_b_c,
                           const LoopVerificationParams& params)
    : camera_(std::move(camera)), T_b_c_(T_b_c), params_(params) {
  if (!camera_) throw std::invalid_argument("LoopVerifier: null camera");
  params_.validate();
}

std::optional<Eigen::Vector2d> LoopVerifier::normalize(const cv::Point2f& px) const {
  const Eigen::Vector3d ray = camera_->liftProjective(Eigen::Vector2d(px.x, px.y));
  if (!ray.allFinite() || !(ray.z() > 1e-9)) return std::nullopt;
  return Eigen::Vector2d(ray.x() / ray.z(), ray.y() / ray.z());
}

bool LoopVerifier::matchAndFilter2d(const LoopKeyframe& query, const LoopKeyframe& old, Matched* m,
                                    LoopVerification* out) const {
  const std::vector<BriefDescriptor> old_desc = old.features.allDescriptors();
  const std::vector<cv::Point2f> old_pix = old.features.allPixels();
  const std::vector<DescriptorMatch> matches =
      matchDescriptors(query.features.window_descriptors, old_desc, params_.max_hamming);
  for (const DescriptorMatch& dm : matches) {
    const cv::Point2f& qp = query.features.window_px[dm.query];
    const cv::Point2f& op = old_pix[dm.old];
    const auto qn = normalize(qp);
    const auto on = normalize(op);
    if (!qn || !on) continue;
    m->query_window.push_back(dm.query);
    m->old_point.push_back(dm.old);
    m->query_norm.push_back(*qn);
    m->old_norm.push_back(*on);
    m->query_px.emplace_back(qp.x, qp.y);
    m->old_px.emplace_back(op.x, op.y);
  }
  out->matched = static_cast<int>(m->query_window.size());
  if (out->matched <= params_.min_loop_inliers) {
    out->rejection = "too few descriptor matches (" + std::to_string(out->matched) + ")";
    return false;
  }
  out->fundamental_inliers = out->matched;
  if (!params_.use_fundamental_check) return true;

  // Both sides on a virtual pinhole of focal f centred on the image: the threshold is in its px.
  const double f = params_.virtual_focal_px;
  const double cx = 0.5 * camera_->imageWidth(), cy = 0.5 * camera_->imageHeight();
  std::vector<cv::Point2f> a, b;
  a.reserve(m->query_norm.size());
  b.reserve(m->query_norm.size());
  for (size_t i = 0; i < m->query_norm.size(); ++i) {
    a.emplace_back(static_cast<float>(f * m->query_norm[i].x() + cx),
                   static_cast<float>(f * m->query_norm[i].y() + cy));
    b.emplace_back(static_cast<float>(f * m->old_norm[i].x() + cx),
                   static_cast<float>(f * m->old_norm[i].y() + cy));
  }
  const std::vector<uint8_t> mask =
      epipolarInliers(a, b, params_.fundamental_threshold_px, params_.fundamental_confidence);
  Matched kept;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) continue;
    kept.query_window.push_back(m->query_window[i]);
    kept.old_point.push_back(m->old_point[i]);
    kept.query_norm.push_back(m->query_norm[i]);
    kept.old_norm.push_back(m->old_norm[i]);
    kept.query_px.push_back(m->query_px[i]);
    kept.old_px.push_back(m->old_px[i]);
  }
  *m = std::move(kept);
  out->fundamental_inliers = static_cast<int>(m->query_window.size());
  if (out->fundamental_inliers <= params_.min_loop_inliers) {
    out->rejection =
        "too few fundamental-matrix inliers (" + std::to_string(out->fundamental_inliers) + ")";
    return false;
  }
  return true;
}

LoopVerification LoopVerifier::verify2d(const LoopKeyframe& query, const LoopKeyframe& old) const {
  LoopVerification out;
  Matched m;
  if (!matchAndFilter2d(query, old, &m, &out)) return out;
  LoopMatch lm;
  lm.query_index = query.index;
  lm.old_index = old.index;
  for (int qi : m.query_window) lm.query_feature_ids.push_back(query.features.window_ids[qi]);
  lm.query_px = m.query_px;
  lm.old_px = m.old_px;
  lm.old_norm = m.old_norm;
  lm.inliers = out.fundamental_inliers;
  out.accepted = true;
  out.match = std::move(lm);
  return out;
}

LoopVerification LoopVerifier::verify(const LoopKeyframe& query, const LoopKeyframe& old) const {
  LoopVerification out;
  if (query.window_points_w.size() != query.features.window_px.size()) {
    out.rejection = "the query has no 3-D window points";
    return out;
  }
  Matched m;
  if (!matchAndFilter2d(query, old, &m, &out)) return out;

  // 3D-2D: the old camera in the query's world. X_c_old = R_c_w X_w + t_c_w.
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  object.reserve(m.query_window.size());
  image.reserve(m.query_window.size());
  for (size_t i = 0; i < m.query_window.size(); ++i) {
    const Eigen::Vector3d& X = query.window_points_w[m.query_window[i]];
    object.emplace_back(X.x(), X.y(), X.z());
    image.emplace_back(m.old_norm[i].x(), m.old_norm[i].y());
  }
  const Eigen::Isometry3d T_c_w_guess = (query.T_w_b * T_b_c_).inverse();
  cv::Mat R_guess, rvec, tvec;
  const Eigen::Matrix3d R_cw = T_c_w_guess.linear();
  cv::eigen2cv(R_cw, R_guess);
  cv::Rodrigues(R_guess, rvec);
  const Eigen::Vector3d t_cw = T_c_w_guess.translation();
  cv::eigen2cv(t_cw, tvec);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  std::vector<int> inliers;
  const bool ok =
      cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, /*useExtrinsicGuess=*/true,
                         params_.pnp_iterations,
                         static_cast<float>(params_.pnp_threshold_px / params_.virtual_focal_px),
                         params_.pnp_confidence, inliers);
  out.pnp_inliers = ok ? static_cast<int>(inliers.size()) : 0;
  if (!ok || out.pnp_inliers <= params_.min_loop_inliers) {
    out.rejection = "too few PnP inliers (" + std::to_string(out.pnp_inliers) + ")";
    return out;
  }
  cv::Mat R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R_c_w;
  Eigen::Vector3d t_c_w;
  cv::cv2eigen(R_cv, R_c_w);
  cv::cv2eigen(tvec, t_c_w);
  Eigen::Isometry3d T_c_w = Eigen::Isometry3d::Identity();
  T_c_w.linear() = R_c_w;
  T_c_w.translation() = t_c_w;
  const Eigen::Isometry3d T_w_b_old = T_c_w.inverse() * T_b_c_.inverse();
  const Eigen::Isometry3d T_old_query = T_w_b_old.inverse() * query.T_w_b;
  out.relative_yaw_deg = relativeYawDeg(query.T_w_b.linear(), T_w_b_old.linear());
  out.relative_translation_m = T_old_query.translation().norm();
  if (!(std::abs(out.relative_yaw_deg) < params_.max_relative_yaw_deg) ||
      !(out.relative_translation_m < params_.max_relative_translation_m)) {
    out.rejection = "relative pose too large (yaw " + std::to_string(out.relative_yaw_deg) +
                    " deg, translation " + std::to_string(out.relative_translation_m) + " m)";
    return out;
  }
  // Gravity in the old body frame, as PnP places it and as the old keyframe's VIO had it.
  const Eigen::Vector3d up_pnp = T_w_b_old.linear().transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_old = old.T_w_b.linear().transpose() * Eigen::Vector3d::UnitZ();
  out.tilt_error_deg =
      std::atan2(up_pnp.cross(up_old).norm(), up_pnp.dot(up_old)) * 180.0 / M_PI;
  if (!(out.tilt_error_deg < params_.max_tilt_error_deg)) {
    out.rejection = "roll and pitch of the PnP pose " + std::to_string(out.tilt_error_deg) +
                    " deg from the old keyframe's";
    return out;
  }
  LoopMatch lm;
  lm.query_index = query.index;
  lm.old_index = old.index;
  std::sort(inliers.begin(), inliers.end());
  for (int i : inliers) {
    lm.query_feature_ids.push_back(query.features.window_ids[m.query_window[i]]);
    lm.query_px.push_back(m.query_px[i]);
    lm.old_px.push_back(m.old_px[i]);
    lm.old_norm.push_back(m.old_norm[i]);
  }
  lm.T_w_b_old = T_w_b_old;
  lm.T_old_query = T_old_query;
  lm.relative_yaw_deg = out.relative_yaw_deg;
  lm.inliers = out.pnp_inliers;
  out.accepted = true;
  out.match = std::move(lm);
  return out;
}

LoopDetector::LoopDetector(std::shared_ptr<const Vocabulary> vocabulary,
                           camera_models::CameraPtr camera, const Eigen::Isometry3d& T_b_c,
                           const LoopDetectorParams& params)
    : vocabulary_(vocabulary),
      params_(params),
      database_(vocabulary, params.direct_index_level),
      verifier_(std::move(camera), T_b_c, params.verification) {
  params_.candidate.validate();
}

std::optional<LoopMatch> LoopDetector::addKeyframe(
    int index, int64_t t_ns, const Eigen::Isometry3d& T_w_b, const cv::Mat& image,
    const std::vector<cv::Point2f>& window_px, const std::vector<Eigen::Vector3d>& window_points_w,
    Report* report) {
  const auto t0 = Clock::now();
  LoopKeyframe keyframe = makeLoopKeyframe(index, t_ns, T_w_b, image, window_px, window_points_w,
                                           *vocabulary_, params_.features,
                                           params_.direct_index_level, &fast_hint_);
  const double describe_ms = msSince(t0);
  std::optional<LoopMatch> result = addKeyframe(std::move(keyframe), report);
  if (report != nullptr) report->describe_ms = describe_ms;
  return result;
}

std::optional<LoopMatch> LoopDetector::addKeyframe(LoopKeyframe keyframe, Report* report) {
  std::optional<LoopMatch> result = detect(keyframe, report);
  insertKeyframe(std::move(keyframe));
  return result;
}

std::optional<LoopMatch> LoopDetector::detect(const LoopKeyframe& keyframe, Report* report) const {
  if (!keyframes_.empty() && keyframe.index <= keyframes_.rbegin()->first) {
    throw std::invalid_argument("LoopDetector::detect: index " + std::to_string(keyframe.index) +
                                " not above the last one");
  }
  auto t0 = Clock::now();
  const LoopCandidate candidate =
      findLoopCandidate(database_, keyframe.index, keyframe.bow, params_.candidate);
  const double query_ms = msSince(t0);
  t0 = Clock::now();
  std::optional<LoopMatch> result;
  std::optional<LoopVerification> verification;
  if (candidate.keyframe_index) {
    verification = verifier_.verify(keyframe, keyframes_.at(*candidate.keyframe_index));
    if (verification->accepted) {
      result = verification->match;
      for (const QueryResult& r : candidate.results) {
        if (r.keyframe_index == *candidate.keyframe_index) result->score = r.score;
      }
    }
  }
  if (report != nullptr) {
    report->candidate = candidate;
    report->verification = verification;
    report->describe_ms = 0.0;
    report->query_ms = query_ms;
    report->verify_ms = msSince(t0);
  }
  return result;
}

void LoopDetector::insertKeyframe(LoopKeyframe keyframe) {
  if (!keyframes_.empty() && keyframe.index <= keyframes_.rbegin()->first) {
    throw std::invalid_argument("LoopDetector::insertKeyframe: index " +
                                std::to_string(keyframe.index) + " not above the last one");
  }
  // The database keeps the bag of words and the direct index; the stored keyframe drops its copy.
  database_.add(keyframe.index, std::move(keyframe.bow), std::move(keyframe.direct));
  keyframe.bow = BowVector();
  keyframe.direct = FeatureVector();
  const int index = keyframe.index;
  keyframes_.emplace(index, std::move(keyframe));
}

size_t LoopDetector::memoryBytes() const {
  // A std::map node: three pointers and a colour word besides the value.
  constexpr size_t kMapNodeBytes = 4 * sizeof(void*);
  size_t bytes = 0;
  for (const auto& [index, kf] : keyframes_) {
    bytes += kMapNodeBytes + sizeof(std::pair<const int, LoopKeyframe>) + kf.memoryBytes();
  }
  for (size_t e = 0; e < database_.size(); ++e) bytes += database_.entryMemoryBytes(e);
  return bytes;
}

}  // namespace vins::pose_graph
