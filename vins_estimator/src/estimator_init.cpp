// Estimator: initialization from an unknown moving start (the VINS-Mono T-RO paper, section V):
// vision-only SfM over the window, PnP for the frames between keyframes, visual-inertial alignment
// (gyroscope bias, velocities, gravity, scale), and the rotation into the gravity-aligned world.
#include "vins/estimator/estimator.h"  // Eigen before OpenCV's Eigen helpers

#include <iostream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <string>
#include <utility>

#include "vins/estimator/initialization/extrinsic_rotation.h"
#include "vins/estimator/initialization/global_sfm.h"
#include "vins/estimator/initialization/relative_pose.h"
#include "vins/estimator/initialization/visual_inertial_alignment.h"

namespace vins::estimator {

namespace {

/// A reference frame for the SfM needs more than this many correspondences with the newest
/// frame (the original's 20) ...
constexpr std::size_t kInitMinCorrespondences = 20;
/// ... and more than this mean parallax [px at the virtual focal length] (the original's 30).
constexpr double kInitMinParallaxPx = 30.0;
/// PnP of a frame between keyframes needs this many triangulated points (the original's 6).
constexpr int kInitMinPnpPoints = 6;

}  // namespace

const char* initRejectionName(InitRejection reason) {
  switch (reason) {
    case InitRejection::kNoParallax:
      return "no_parallax";
    case InitRejection::kSfmFailed:
      return "sfm_failed";
    case InitRejection::kPnpFailed:
      return "pnp_failed";
    case InitRejection::kLowExcitation:
      return "low_excitation";
    case InitRejection::kGyroBiasFailed:
      return "gyro_bias_failed";
    case InitRejection::kGravityNormMismatch:
      return "gravity_norm_mismatch";
    case InitRejection::kNonPositiveScale:
      return "non_positive_scale";
    case InitRejection::kAlignmentDegenerate:
      return "alignment_degenerate";
    case InitRejection::kMissingKeyframe:
      return "missing_keyframe";
    case InitRejection::kScaleUncertain:
      return "scale_uncertain";
    case InitRejection::kExternalDeclined:
      return "external_declined";
    case InitRejection::kImuInconsistent:
      return "imu_inconsistent";
    case InitRejection::kGyroBiasImplausible:
      return "gyro_bias_implausible";
  }
  return "?";
}

bool Estimator::rejectInit(InitRejection reason, std::string detail) {
  InitializationReport& r = pending_init_;
  ++r.rejection_counts[reason];
  InitializationReport::Rejection rej;
  rej.t_ns = slots_[static_cast<std::size_t>(frame_count_)].t_ns;
  rej.reason = reason;
  rej.detail = std::move(detail);
  r.rejections.push_back(std::move(rej));
  if (r.rejections.size() > InitializationReport::kMaxStoredRejections) {
    r.rejections.erase(r.rejections.begin());
  }
  return false;
}

void Estimator::finishInitializationReport() {
  InitializationReport& r = pending_init_;
  r.index = ++init_count_;
  r.t_ns = slots_[static_cast<std::size_t>(window_size_)].t_ns;
  r.first_frame_ns = first_frame_ns_.value_or(r.initializing_since_ns);
  r.optimized.clear();
  for (int i = 0; i <= window_size_; ++i) r.optimized.push_back(windowState(i));
  last_init_ = std::move(r);
  pending_init_ = InitializationReport{};
}

std::unique_ptr<ExtrinsicRotationCalibrator> Estimator::makeRotationCalibrator(
    const EstimatorParams& params) {
  ExtrinsicRotationParams p;
  p.window_size = params.window_size;
  return std::make_unique<ExtrinsicRotationCalibrator>(p);
}

bool Estimator::calibrateRotation(
    const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& corres,
    const Eigen::Quaterniond& q_bk_bk1, Eigen::Matrix3d* R_b_c) {
  if (!rotation_calibrator_) rotation_calibrator_ = makeRotationCalibrator(params_);
  return rotation_calibrator_->addMeasurement(corres, q_bk_bk1, R_b_c);
}

void Estimator::addInitFrame(const tracker::FeatureFrame& frame) {
  const Slot& s = slots_[static_cast<std::size_t>(frame_count_)];
  InitFrame f;
  for (const tracker::FeaturePoint& p : frame.points) {
    if (tracker::isPublishable(p)) f.points[p.id] = p.xyz;
  }
  if (!pre_since_last_frame_) {
    pre_since_last_frame_ = std::make_shared<Preintegration>(acc_0_, gyr_0_, s.ba, s.bg, noise_);
  }
  f.pre = pre_since_last_frame_;
  init_frames_[frame.t_ns] = std::move(f);
  pre_since_last_frame_ = std::make_shared<Preintegration>(acc_0_, gyr_0_, s.ba, s.bg, noise_);
}

bool Estimator::tryInitialize() {
  ++pending_init_.tries;
  if (options_.external_initializer) {
    std::vector<int64_t> stamps;
    for (const Slot& s : slots_) stamps.push_back(s.t_ns);
    const std::optional<std::vector<NavState>> states = options_.external_initializer(stamps);
    if (!states || states->size() != slots_.size()) {
      return rejectInit(InitRejection::kExternalDeclined);
    }
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      Slot& s = slots_[i];
      const NavState& x = (*states)[i];
      s.R = x.q_w_b.normalized().toRotationMatrix();
      s.p = x.p_w_b;
      s.v = x.v_w;
      s.ba = x.ba;
      s.bg = x.bg;
      if (i > 0 && s.pre) s.pre->repropagate(slots_[i - 1].ba, slots_[i - 1].bg);
    }
    features_.clearDepths();
    features_.triangulate(windowRotations(), windowPositions(), R_b_c_, p_b_c_);
    pending_init_.external = true;
    pending_init_.bg = slots_.back().bg;
    pending_init_.R_b_c = R_b_c_;
    pending_init_.p_b_c = p_b_c_;
    pending_init_.td_s = td_s_;
    pending_init_.aligned.clear();
    for (int i = 0; i <= window_size_; ++i) pending_init_.aligned.push_back(windowState(i));
    return true;
  }
  return initialStructure() && visualInitialAlign();
}

bool Estimator::initialStructure() {
  const int n = window_size_;
  // The window's keyframes must hold a frame with enough parallax to the newest one.
  int l = -1;
  Eigen::Matrix3d R_l_last;
  Eigen::Vector3d t_l_last;
  for (int i = 0; i < n; ++i) {
    const auto corres = features_.correspondences(i, n);
    if (corres.size() <= kInitMinCorrespondences) continue;
    if (averageParallaxPx(corres, params_.focal_length_px) <= kInitMinParallaxPx) continue;
    if (solveRelativePose(corres, &R_l_last, &t_l_last)) {
      l = i;
      break;
    }
  }
  if (l < 0) return rejectInit(InitRejection::kNoParallax);  // not enough yet: keep sliding
  pending_init_.sfm_reference_frame = l;

  std::vector<SfmFeature> sfm_features;
  for (const FeatureTrack& t : features_.tracks()) {
    SfmFeature f;
    f.id = t.id;
    for (std::size_t k = 0; k < t.observations.size(); ++k) {
      const Eigen::Vector3d& x = t.observations[k].xyz;
      f.observations.emplace_back(t.start_frame + static_cast<int>(k), x.head<2>() / x.z());
    }
    sfm_features.push_back(std::move(f));
  }
  const SfmResult sfm = solveGlobalSfm(n + 1, l, R_l_last, t_l_last, sfm_features);
  if (!sfm.ok) {
    marginalization_ = Marginalization::kOld;
    return rejectInit(InitRejection::kSfmFailed, sfm.failure);
  }

  // Every frame seen while initializing gets a pose: the keyframes from the SfM, the others by
  // PnP against the SfM points, starting from the next keyframe's pose.
  const Eigen::Matrix3d R_c_b = R_b_c_.transpose();
  std::size_t key = 0;
  for (auto& [t_ns, f] : init_frames_) {
    while (key + 1 < slots_.size() && slots_[key].t_ns < t_ns) ++key;
    if (slots_[key].t_ns == t_ns) {
      f.is_key = true;
      f.R_c0_b = sfm.q_l_c[key].toRotationMatrix() * R_c_b;
      f.p_c0_c = sfm.p_l_c[key];
      continue;
    }
    f.is_key = false;
    std::vector<cv::Point3f> object;
    std::vector<cv::Point2f> image;
    for (const auto& [id, x] : f.points) {
      const auto it = sfm.points_l.find(id);
      if (it == sfm.points_l.end()) continue;
      object.emplace_back(static_cast<float>(it->second.x()), static_cast<float>(it->second.y()),
                          static_cast<float>(it->second.z()));
      image.emplace_back(static_cast<float>(x.x() / x.z()), static_cast<float>(x.y() / x.z()));
    }
    if (static_cast<int>(object.size()) < kInitMinPnpPoints) {
      return rejectInit(InitRejection::kPnpFailed,
                        std::to_string(object.size()) + " points with a structure");
    }
    // Initial guess: the pose of the keyframe that follows (l-frame -> camera).
    const Eigen::Matrix3d R_l_c = sfm.q_l_c[key].toRotationMatrix();
    const Eigen::Matrix3d R_c_l = R_l_c.transpose();
    const Eigen::Vector3d t_c_l = -R_c_l * sfm.p_l_c[key];
    cv::Mat R_cv, rvec, tvec;
    cv::eigen2cv(R_c_l, R_cv);
    cv::Rodrigues(R_cv, rvec);
    cv::eigen2cv(t_c_l, tvec);
    const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
    if (!cv::solvePnP(object, image, K, cv::Mat(), rvec, tvec, true)) {
      return rejectInit(InitRejection::kPnpFailed, "solvePnP failed");
    }
    cv::Rodrigues(rvec, R_cv);
    Eigen::Matrix3d R_c_l_pnp;
    Eigen::Vector3d t_c_l_pnp;
    cv::cv2eigen(R_cv, R_c_l_pnp);
    cv::cv2eigen(tvec, t_c_l_pnp);
    f.R_c0_b = R_c_l_pnp.transpose() * R_c_b;
    f.p_c0_c = -R_c_l_pnp.transpose() * t_c_l_pnp;
  }
  return true;
}

bool Estimator::visualInitialAlign() {
  std::vector<AlignmentFrame> frames;
  for (const auto& [t_ns, f] : init_frames_) {
    frames.push_back(AlignmentFrame{f.R_c0_b, f.p_c0_c, f.pre.get()});
  }
  const double excitation = imuExcitation(frames);
  if (excitation < options_.min_imu_excitation) {
    std::cerr << "vins_estimator: IMU excitation " << excitation
              << " m/s^2 too low for the initialization\n";
    return rejectInit(InitRejection::kLowExcitation, std::to_string(excitation) + " m/s^2");
  }
  Eigen::Vector3d bg;
  if (!solveGyroscopeBias(frames, &bg)) return rejectInit(InitRejection::kGyroBiasFailed);
  if (options_.max_init_gyro_bias > 0.0 && bg.norm() > options_.max_init_gyro_bias) {
    // No MEMS gyroscope is this far off: the SfM's rotations are wrong (the original goes on).
    return rejectInit(InitRejection::kGyroBiasImplausible,
                      "|bg| " + std::to_string(bg.norm()) + " rad/s");
  }
  for (auto& [t_ns, f] : init_frames_) f.pre->repropagate(Eigen::Vector3d::Zero(), bg);
  const AlignmentResult aligned =
      linearAlignment(frames, p_b_c_, params_.g_norm, options_.alignment_formulation);
  if (!aligned.ok()) {
    InitRejection reason = InitRejection::kAlignmentDegenerate;
    if (aligned.status == AlignmentStatus::kGravityNormMismatch) {
      reason = InitRejection::kGravityNormMismatch;
    } else if (aligned.status == AlignmentStatus::kNonPositiveScale) {
      reason = InitRejection::kNonPositiveScale;
    }
    return rejectInit(reason, aligned.message);
  }
  if (options_.max_scale_rel_std > 0.0 && !(aligned.scale_rel_std <= options_.max_scale_rel_std)) {
    return rejectInit(InitRejection::kScaleUncertain,
                      "scale " + std::to_string(aligned.scale) + " +- " +
                          std::to_string(100.0 * aligned.scale_rel_std) + " %");
  }

  // Window states in c0 (metric, body 0 at the origin), then rotated into the world.
  const double s = aligned.scale;
  std::vector<Eigen::Matrix3d> R_c0_b;
  std::vector<Eigen::Vector3d> p_c0_c, v_c0;
  std::size_t k = 0;
  for (const auto& [t_ns, f] : init_frames_) {
    if (f.is_key) {
      R_c0_b.push_back(f.R_c0_b);
      p_c0_c.push_back(f.p_c0_c);
      v_c0.push_back(f.R_c0_b * aligned.v_b[k]);
    }
    ++k;
  }
  if (R_c0_b.size() != slots_.size()) {
    return rejectInit(InitRejection::kMissingKeyframe,
                      std::to_string(R_c0_b.size()) + " of " + std::to_string(slots_.size()));
  }
  const Eigen::Matrix3d R_w_c0 = rotationFromGravity(aligned.g_c0, R_c0_b[0]);
  const Eigen::Vector3d p0 = s * p_c0_c[0] - R_c0_b[0] * p_b_c_;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    Slot& slot = slots_[i];
    slot.R = R_w_c0 * R_c0_b[i];
    slot.p = R_w_c0 * (s * p_c0_c[i] - R_c0_b[i] * p_b_c_ - p0);
    slot.v = R_w_c0 * v_c0[i];
    slot.ba.setZero();
    slot.bg = bg;
    if (i > 0 && slot.pre) slot.pre->repropagate(Eigen::Vector3d::Zero(), bg);
  }
  features_.clearDepths();
  features_.triangulate(windowRotations(), windowPositions(), R_b_c_, p_b_c_);

  InitializationReport& report = pending_init_;
  report.scale = s;
  report.scale_linear = aligned.scale_linear;
  report.gravity_norm_linear = aligned.g_c0_linear.norm();
  report.imu_excitation = excitation;
  report.scale_rel_std = aligned.scale_rel_std;
  report.bg = bg;
  report.R_b_c = R_b_c_;
  report.p_b_c = p_b_c_;
  report.td_s = td_s_;
  report.alignment_frames = static_cast<int>(frames.size());
  report.aligned.clear();
  for (int i = 0; i <= window_size_; ++i) report.aligned.push_back(windowState(i));
  return true;
}

}  // namespace vins::estimator
