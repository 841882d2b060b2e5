#pragma once
/// @file
/// @brief Loop detection and geometric verification (paper section VII-A/B, "feature retrieval").
///
/// A verified loop between the newest keyframe (query) and an old one:
///  1. descriptor matching: every described window feature of the query is matched to its nearest
///     old descriptor (window and FAST points of the old keyframe) by Hamming distance, kept when
///     the distance is below max_hamming (80); no ratio or cross check (as the original);
///  2. 2D-2D: fundamental-matrix RANSAC on the matched points, both undistorted through the
///     camera model to normalized coordinates and put on a virtual pinhole of focal 460 px
///     centred on the image (so the 3 px threshold means the same for every camera); see
///     epipolarInliers();
///  3. 3D-2D: PnP RANSAC of the old camera from the query's 3-D window points (in the query's
///     world, from the estimator) and the old normalized points, starting from the query's pose,
///     reprojection threshold 10 px at the virtual focal, 100 iterations;
///  4. the old body pose T_w_b_old so found must be within max_relative_yaw_deg (30) of yaw and
///     max_relative_translation_m (20) of the query's pose, and its roll and pitch within
///     max_tilt_error_deg (10) of the old keyframe's own (from VIO: gravity makes them observable,
///     so the two agree to a degree or so for a true loop; a PnP that converged to a wrong pose
///     from a few dozen inliers is off by tens of degrees).
/// Each of steps 1-3 needs more than min_loop_inliers (25) surviving points.
///
/// The original's code matches against the old keyframe's FAST points only and, to our reading of
/// the released code, has step 2 compiled out; here the old window points are matched too and step
/// 2 can be switched off with use_fundamental_check.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/pose_graph/keyframe_database.h"
#include "vins/pose_graph/keyframe_features.h"

namespace vins::pose_graph {

/// @brief Thresholds of the verification (defaults: the original's).
struct LoopVerificationParams {
  int max_hamming = 80;       ///< a match needs a Hamming distance below this
  int min_loop_inliers = 25;  ///< every stage needs more than this many points (MIN_LOOP_NUM)
  bool use_fundamental_check = true;
  double virtual_focal_px = 460.0;        ///< focal of the virtual pinhole for the thresholds
  double fundamental_threshold_px = 3.0;  ///< F-RANSAC Sampson distance [px at the focal]
  double fundamental_confidence = 0.99;
  double pnp_threshold_px = 10.0;  ///< PnP reprojection threshold [px at the focal]
  int pnp_iterations = 100;
  double pnp_confidence = 0.99;
  double max_relative_yaw_deg = 30.0;
  double max_relative_translation_m = 20.0;
  /// Angle between the gravity directions in the old body frame of the PnP pose and of the old
  /// keyframe's pose [deg]; ours (the original has no such check).
  double max_tilt_error_deg = 10.0;
  /// @brief Throws std::invalid_argument on a non-positive threshold or focal, a confidence
  /// outside (0, 1), or a negative count.
  void validate() const;
};

/// @brief A keyframe as the loop detector keeps it (the image itself is not kept).
struct LoopKeyframe {
  int index = -1;
  int64_t t_ns = 0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();  ///< VIO body pose
  KeyframeFeatures features;
  /// 3-D points of features.window_px in the world (empty: only 2D-2D verification possible).
  std::vector<Eigen::Vector3d> window_points_w;
  BowVector bow;         ///< of features.allDescriptors()
  FeatureVector direct;  ///< direct index of the same
  /// @brief Heap bytes held (features, points, BoW vector and direct index).
  size_t memoryBytes() const;
};

/// @brief Describes @p image at @p window_px (the estimator's window features, with their 3-D
/// points @p window_points_w, same length or empty) plus the FAST corners, and fills the bag of
/// words; window points dropped at the border drop their 3-D point too. Throws
/// std::invalid_argument on mismatched lengths. @p fast_hint: see detectFastCorners() (speed
/// only).
LoopKeyframe makeLoopKeyframe(int index, int64_t t_ns, const Eigen::Isometry3d& T_w_b,
                              const cv::Mat& image, const std::vector<cv::Point2f>& window_px,
                              const std::vector<Eigen::Vector3d>& window_points_w,
                              const Vocabulary& vocabulary,
                              const KeyframeFeatureParams& feature_params = {},
                              int direct_index_level = 2, FastThresholdHint* fast_hint = nullptr);

/// @brief One descriptor match.
struct DescriptorMatch {
  int query = -1;  ///< index into the query descriptors
  int old = -1;    ///< index into the old descriptors
  int distance = 0;
};

/// @brief Brute force: for each query descriptor the nearest old one (lowest index on ties), kept
/// when its distance is below @p max_hamming.
std::vector<DescriptorMatch> matchDescriptors(const std::vector<BriefDescriptor>& query,
                                              const std::vector<BriefDescriptor>& old,
                                              int max_hamming);
/// @brief Same, comparing only descriptors filed under the same node of the direct indices
/// (@p query_direct indexes @p query, @p old_direct indexes @p old; query indices not below
/// query.size() are ignored). Faster, may miss matches whose descents part above the level.
std::vector<DescriptorMatch> matchDescriptorsDirect(const std::vector<BriefDescriptor>& query,
                                                    const FeatureVector& query_direct,
                                                    const std::vector<BriefDescriptor>& old,
                                                    const FeatureVector& old_direct,
                                                    int max_hamming);

/// @brief A verified loop (the plain struct sent to the estimator for relocalization).
struct LoopMatch {
  int query_index = -1;
  int old_index = -1;
  double score = 0.0;  ///< BoW score of the pair (0 when verified without the database)
  /// Per surviving point: the query window feature (index into the caller's window-point list),
  /// its pixel, and the matched old pixel and old normalized coordinates (x/z, y/z).
  std::vector<int> query_feature_ids;
  std::vector<Eigen::Vector2d> query_px;
  std::vector<Eigen::Vector2d> old_px;
  std::vector<Eigen::Vector2d> old_norm;
  /// Old body pose found by PnP, in the query's (drifting) world.
  Eigen::Isometry3d T_w_b_old = Eigen::Isometry3d::Identity();
  /// Query body pose in the old body frame: T_w_b_old^-1 T_w_b_query (VINS' relative_t/q).
  Eigen::Isometry3d T_old_query = Eigen::Isometry3d::Identity();
  double relative_yaw_deg = 0.0;  ///< yaw of R_w_b_query R_w_b_old^T, in (-180, 180]
  int inliers = 0;
};

/// @brief Outcome of a verification, with the count after each stage.
struct LoopVerification {
  int matched = 0;              ///< descriptor matches
  int fundamental_inliers = 0;  ///< after 2D-2D (= matched when the check is off)
  int pnp_inliers = 0;          ///< after 3D-2D
  double relative_yaw_deg = 0.0;
  double relative_translation_m = 0.0;
  double tilt_error_deg = 0.0;  ///< of the PnP old pose against the old keyframe's (step 4)
  bool accepted = false;
  std::string rejection;  ///< why not accepted (empty when accepted)
  std::optional<LoopMatch> match;
};

/// @brief Yaw [deg] of the world-frame rotation R_a R_b^T, in (-180, 180]: the heading change
/// about the world z axis from b to a. Unlike the difference of ZYX yaws of R_a and R_b (the
/// original's R2ypr), it stays defined when a body axis used for the ZYX angles points up, as
/// EuRoC's IMU x axis does (pitch -90 deg, gimbal lock).
/// @brief The 2D-2D check: the inlier mask (1 = inlier, same length as @p a) of a fundamental
/// matrix between the point pairs @p a[i] <-> @p b[i] [px], from OpenCV's USAC with 8-point
/// minimal samples (cv::USAC_FM_8PTS: uniform sampling, MSAC score, local optimization, at most
/// 1000 iterations, stopping when @p confidence is reached). A pair is an inlier when its Sampson
/// distance to the model is below @p threshold_px. All zeros when there are fewer than 8 pairs,
/// no model is found, or OpenCV rejects the input.
///
/// The classic cv::FM_RANSAC (7-point samples, no local optimization) runs all 1000 iterations
/// on loop candidates, whose descriptor matches are only 10-55 % inliers: 13 ms per candidate;
/// the loop verification took 14 % of all CPU time on the V1_01 replay. USAC stops after
/// 1.1-1.3 ms on the same point sets and, from the better model its local optimization finds,
/// keeps a few more inliers.
std::vector<uint8_t> epipolarInliers(const std::vector<cv::Point2f>& a,
                                     const std::vector<cv::Point2f>& b, double threshold_px,
                                     double confidence);

double relativeYawDeg(const Eigen::Matrix3d& R_w_a, const Eigen::Matrix3d& R_w_b);

/// @brief Steps 1-4 for one candidate.
class LoopVerifier {
 public:
  /// @brief @p T_b_c: camera pose in the body frame. Throws std::invalid_argument on a null
  /// camera or invalid params.
  LoopVerifier(camera_models::CameraPtr camera, const Eigen::Isometry3d& T_b_c,
               const LoopVerificationParams& params = {});

  /// @brief Steps 1 and 2 only (no 3-D points needed); match holds the 2D-2D inliers with
  /// identity poses.
  LoopVerification verify2d(const LoopKeyframe& query, const LoopKeyframe& old) const;
  /// @brief Steps 1-4; needs query.window_points_w.
  LoopVerification verify(const LoopKeyframe& query, const LoopKeyframe& old) const;

  const LoopVerificationParams& params() const { return params_; }
  /// @brief Replaces the camera pose in the body frame (e.g. an estimated extrinsic).
  void setBodyCamera(const Eigen::Isometry3d& T_b_c) { T_b_c_ = T_b_c; }
  const Eigen::Isometry3d& bodyCamera() const { return T_b_c_; }

 private:
  struct Matched {
    std::vector<int> query_window;  ///< index into query.features.window_*
    std::vector<int> old_point;     ///< index into old.features.allPixels()
    std::vector<Eigen::Vector2d> query_norm, old_norm;
    std::vector<Eigen::Vector2d> query_px, old_px;
  };
  /// Steps 1 and 2; fills @p m with the survivors; false with the rejection set on failure.
  bool matchAndFilter2d(const LoopKeyframe& query, const LoopKeyframe& old, Matched* m,
                        LoopVerification* out) const;
  std::optional<Eigen::Vector2d> normalize(const cv::Point2f& px) const;

  camera_models::CameraPtr camera_;
  Eigen::Isometry3d T_b_c_;
  LoopVerificationParams params_;
};

/// @brief Everything the loop detector is configured with.
struct LoopDetectorParams {
  KeyframeFeatureParams features;
  LoopCandidateParams candidate;
  LoopVerificationParams verification;
  int direct_index_level = 2;
};

/// @brief The database, the keyframes and the verifier together: addKeyframe() queries the
/// database with the new keyframe (before adding it, as the original), verifies the candidate and
/// adds the keyframe. detect() and insertKeyframe() are the two halves, for a caller that keeps
/// only some keyframes (LoopClosure's downsampling by place).
class LoopDetector {
 public:
  LoopDetector(std::shared_ptr<const Vocabulary> vocabulary, camera_models::CameraPtr camera,
               const Eigen::Isometry3d& T_b_c, const LoopDetectorParams& params = {});

  /// @brief What one detection saw (optional output): the candidate, the verification and the
  /// wall time of each stage [ms] (for logs and benchmarks; never part of a result).
  struct Report {
    LoopCandidate candidate;
    std::optional<LoopVerification> verification;
    double describe_ms = 0.0;  ///< makeLoopKeyframe() (0 when given a described keyframe)
    double query_ms = 0.0;     ///< database query and candidate rule
    double verify_ms = 0.0;    ///< geometric verification of the candidate
  };
  /// @brief Describes and adds a keyframe (see makeLoopKeyframe()); returns a verified loop when
  /// one is found.
  std::optional<LoopMatch> addKeyframe(int index, int64_t t_ns, const Eigen::Isometry3d& T_w_b,
                                       const cv::Mat& image,
                                       const std::vector<cv::Point2f>& window_px,
                                       const std::vector<Eigen::Vector3d>& window_points_w,
                                       Report* report = nullptr);
  /// @brief Same for a keyframe already described (its bow/direct filled): detect(), then
  /// insertKeyframe().
  std::optional<LoopMatch> addKeyframe(LoopKeyframe keyframe, Report* report = nullptr);
  /// @brief Queries the database with a described keyframe and verifies the candidate, without
  /// adding it. Throws std::invalid_argument when its index is not above the last one added.
  std::optional<LoopMatch> detect(const LoopKeyframe& keyframe, Report* report = nullptr) const;
  /// @brief Adds a described keyframe (bow/direct filled) without querying the database first,
  /// e.g. the keyframes of a loaded map. Same index rule as addKeyframe().
  void insertKeyframe(LoopKeyframe keyframe);

  const KeyframeDatabase& database() const { return database_; }
  /// @brief The stored keyframe @p index (throws std::out_of_range when absent). Its bow and
  /// direct are empty: the database holds them (database().entryOf(index)).
  const LoopKeyframe& keyframe(int index) const { return keyframes_.at(index); }
  /// @brief True when keyframe @p index was added (it can be a loop's old keyframe).
  bool hasKeyframe(int index) const { return keyframes_.count(index) != 0; }
  size_t numKeyframes() const { return keyframes_.size(); }
  /// @brief Heap bytes of everything held: the keyframes' features and 3-D points, the database's
  /// entries and postings (LoopKeyframe::memoryBytes(), KeyframeDatabase::entryMemoryBytes()), and
  /// the map nodes.
  size_t memoryBytes() const;
  const LoopDetectorParams& params() const { return params_; }
  /// @brief Replaces the camera pose in the body frame used by the verification.
  void setBodyCamera(const Eigen::Isometry3d& T_b_c) { verifier_.setBodyCamera(T_b_c); }
  const Eigen::Isometry3d& bodyCamera() const { return verifier_.bodyCamera(); }

 private:
  std::shared_ptr<const Vocabulary> vocabulary_;
  LoopDetectorParams params_;
  KeyframeDatabase database_;
  LoopVerifier verifier_;
  FastThresholdHint fast_hint_;  ///< the last keyframe's FAST threshold (speed only)
  std::map<int, LoopKeyframe> keyframes_;
};

}  // namespace vins::pose_graph
