#pragma once
/// @file
/// @brief The loop-closure pipeline shared by the offline runner and the pose_graph node: keyframes
/// from the estimator -> skip rules -> loop detection (section VII-A/B) -> loop edges -> 4-DOF pose
/// graph (section VIII) -> corrected keyframe poses, drift, relocalization matches, map I/O.
///
/// Single-threaded and deterministic; the caller decides when to optimize (optimize(), or
/// snapshot() / PoseGraph::solve() / apply() to solve outside its lock).
///
/// Keyframe handling, as the original's pose_graph node:
///  - the first skip_first (10) keyframes received are dropped;
///  - then only every (skip_cnt + 1)-th keyframe is used, and only when the body moved more than
///    skip_dis since the last used one (both 0 by default: every keyframe);
///  - a used keyframe gets the next index (after a loaded map's), is described and, with
///    loop_closure on, queried against the database (candidates at least 50 keyframes older) and
///    verified; a verified loop becomes a loop edge (and may merge a new sequence into the map);
///  - then the database is downsampled by place: the keyframe's descriptors, 2-D and 3-D points
///    are added to the database (the keyframe is "held") unless a held keyframe of the same
///    component lies within database_min_dis and database_min_angle of it; otherwise they are
///    freed ("dropped"). The relative pose is the loop's measurement (T_old_query) when the
///    keyframe closed a loop, else the difference of the two loop-corrected poses. A dropped
///    keyframe stays a pose-graph vertex with its sequential and loop edges (and is saved as one,
///    without points); it can no longer be a loop's old keyframe, a held one nearby is. So the
///    database grows with the space explored, not with the time spent in it.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/pose_graph/loop_detector.h"
#include "vins/pose_graph/map_io.h"
#include "vins/pose_graph/pose_graph.h"
#include "vins/pose_graph/pose_graph_params.h"

namespace vins::pose_graph {

/// @brief Everything the pipeline is configured with.
struct LoopClosureParams {
  bool loop_closure = true;  ///< `loop_closure`: false keeps the graph without detection
  int skip_first = 10;       ///< keyframes dropped at the start (the original's SKIP_FIRST_CNT)
  int skip_cnt = 0;          ///< `skip_cnt`: keyframes skipped between two used ones
  double skip_dis_m = 0.0;   ///< `skip_dis`: minimum travel between two used keyframes [m]
  /// `database_min_dis`: a keyframe closer than this to a held one (and within the angle) is
  /// dropped from the database [m]; 0 holds every keyframe.
  double database_min_dis_m = 0.3;
  /// `database_min_angle`: ... and whose orientation differs by less than this [deg]; 0 holds
  /// every keyframe.
  double database_min_angle_deg = 15.0;
  LoopDetectorParams detector;
  PoseGraphOptimizerParams optimizer;

  /// @brief loop_closure, skip_cnt, skip_dis, database_min_dis and database_min_angle from the
  /// config; the rest at defaults.
  static LoopClosureParams fromPoseGraphParams(const PoseGraphParams& p);
  /// @brief Throws std::invalid_argument on a negative count, distance or angle (and the parts'
  /// own).
  void validate() const;
};

/// @brief One feature of the estimator's keyframe (VINS-Mono's keyframe_point entry).
struct KeyframePoint {
  Eigen::Vector2d px = Eigen::Vector2d::Zero();    ///< pixel in the (distorted) image
  Eigen::Vector2d norm = Eigen::Vector2d::Zero();  ///< normalized coordinates (x/z, y/z)
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();   ///< 3-D point in the VIO world
  int feature_id = -1;                             ///< the tracker's feature id
};

/// @brief A keyframe as the estimator hands it over.
struct KeyframeInput {
  int64_t t_ns = 0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();  ///< VIO body pose
  cv::Mat image;                                            ///< CV_8UC1
  std::vector<KeyframePoint> points;
};

/// @brief A verified loop as the estimator's relocalization needs it.
struct RelocalizationMatch {
  LoopMatch match;               ///< from the detector (query_feature_ids index `points`)
  std::vector<int> feature_ids;  ///< the tracker's feature id of each matched point
  int64_t query_t_ns = 0;
  int64_t old_t_ns = 0;
  /// The old keyframe's loop-corrected pose (the pose graph's frame) when the loop was found.
  Eigen::Isometry3d T_w_b_old = Eigen::Isometry3d::Identity();
};

/// @brief A corrected keyframe pose (a vins_result_loop.csv row).
struct CorrectedPose {
  int index = -1;
  int64_t t_ns = 0;
  int sequence = 1;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
};

/// @brief The pipeline.
class LoopClosure {
 public:
  /// @brief @p vocabulary may be null only with loop_closure off. Throws std::invalid_argument.
  LoopClosure(std::shared_ptr<const Vocabulary> vocabulary, camera_models::CameraPtr camera,
              const Eigen::Isometry3d& T_b_c, const LoopClosureParams& params = {});

  enum class Status { kAdded, kSkipped, kRejected };
  struct AddResult {
    Status status = Status::kSkipped;
    int index = -1;                           ///< the keyframe's index when added
    std::string reason;                       ///< why skipped or rejected
    std::optional<RelocalizationMatch> loop;  ///< a verified loop of this keyframe
  };
  /// @brief Applies the skip rules, adds the keyframe, detects and adds its loop. Bad input (empty
  /// or non-grayscale image, non-finite pose or points, stamps not increasing) is rejected with a
  /// reason, never thrown.
  AddResult addKeyframe(const KeyframeInput& keyframe);
  /// @brief Starts a new live sequence (the estimator re-initialized in a new frame): later
  /// keyframes form their own chain until a loop merges it.
  void newSequence();
  int currentSequence() const { return sequence_; }

  bool needsOptimization() const { return graph_.needsOptimization(); }
  /// @brief One 4-DOF optimization (PoseGraph::optimize()).
  PoseGraphSolution optimize();
  PoseGraphProblem snapshot() { return graph_.snapshot(); }
  void apply(const PoseGraphSolution& solution) { graph_.apply(solution); }

  /// @brief Raw VIO -> corrected for the current sequence.
  YawTranslation drift() const { return graph_.vioToCorrected(sequence_); }
  /// @brief A live VIO pose of the current sequence, corrected.
  Eigen::Isometry3d correct(const Eigen::Isometry3d& T_w_b_vio) const {
    return graph_.correct(T_w_b_vio, sequence_);
  }
  const std::optional<RelocalizationMatch>& lastLoop() const { return last_loop_; }
  /// @brief The estimator's relocalization of the loop of keyframe @p query_index (stamped
  /// @p query_t_ns), as relo_relative_pose carries it: its refined query-in-old pose replaces the
  /// loop edge's PnP value when plausible (the original's bounds: relative yaw under 30 degrees,
  /// translation under 20 m). Returns false (counted in stats().refinements_rejected) otherwise,
  /// or when that keyframe does not exist, has another stamp or has no loop.
  bool refineLoop(int64_t query_t_ns, int query_index, const Eigen::Isometry3d& T_old_query,
                  double relative_yaw_deg);
  /// @brief Updates the camera pose in the body frame (the estimator's extrinsic); ignored when
  /// not finite or without loop detection.
  void setBodyCamera(const Eigen::Isometry3d& T_b_c);

  /// @brief Every keyframe's corrected pose, in index order.
  std::vector<CorrectedPose> correctedPoses() const;
  /// @brief Rewrites @p path (vins_result_loop.csv): one `t_ns,px,py,pz,qw,qx,qy,qz,` row per
  /// keyframe (the column order of vins_result_no_loop.csv, trailing comma, integer stamp).
  /// Throws std::runtime_error when it cannot be written.
  void writeResultCsv(const std::string& path) const;
  /// @brief Brings @p path up to date for a caller that writes it after every keyframe (the
  /// node): when no stored pose changed since the last call for this path
  /// (PoseGraph::posesRevision()), appends the rows of the keyframes added since; otherwise (or
  /// on the first call, or another path) rewrites it with writeResultCsv(). The file is the same
  /// either way; a flight of N keyframes costs O(N) rows between optimizations instead of O(N^2).
  /// Returns true when it rewrote the file. Throws std::runtime_error when it cannot write.
  bool updateResultCsv(const std::string& path);

  /// @brief Saves the graph and the keyframes' features (saveMap(), stamped with
  /// patternChecksum()).
  void save(const std::string& folder) const;
  /// @brief briefPatternChecksum() of the tests keyframes are described with: the vocabulary's
  /// (the built-in ones without a vocabulary). Pass it to saveMap() when saving mapKeyframes().
  uint64_t patternChecksum() const;
  /// @brief The map to save (what save() writes).
  std::vector<MapKeyframe> mapKeyframes() const;
  /// @brief Loads a saved map as sequence 0 (fixed) into the graph and the database; only before
  /// the first live keyframe. The keyframes saved with points are held (put in the database) and
  /// those saved without (dropped when saved) are vertices only. A map saved by the original
  /// (detectMapFormat()) is imported; its descriptors are the original's pattern's, so with loop
  /// detection on it needs a vocabulary with a pattern other than the built-in one (the original's
  /// vocabulary and brief_pattern.yml), else MapIoError. Throws MapIoError or std::logic_error.
  /// Returns the keyframe count.
  size_t load(const std::string& folder);
  /// @brief True when keyframe @p index is held in the loop-detection database (false without
  /// loop detection).
  bool isHeld(int index) const { return detector_ && detector_->hasKeyframe(index); }
  /// @brief Heap bytes held by loop detection (LoopDetector::memoryBytes(); 0 without it).
  size_t detectionMemoryBytes() const { return detector_ ? detector_->memoryBytes() : 0; }

  const PoseGraph& graph() const { return graph_; }
  const LoopDetector* detector() const { return detector_.get(); }
  const LoopClosureParams& params() const { return params_; }

  /// @brief Counters (for logs and tests). With loop detection every added or loaded keyframe is
  /// either held or dropped (held + dropped = graph().size()).
  struct Stats {
    int64_t received = 0, skipped = 0, rejected = 0, added = 0, loaded = 0;
    int64_t candidates = 0, loops = 0, optimizations = 0;
    int64_t refinements = 0, refinements_rejected = 0;
    int64_t held = 0, dropped = 0;  ///< keyframes put in / kept out of the database
    /// Wall time spent [s]: describing keyframes, querying the database, verifying candidates,
    /// and in optimize() (not in snapshot()/apply() around an outside solve).
    double describe_s = 0.0, query_s = 0.0, verify_s = 0.0, optimize_s = 0.0;
  };
  const Stats& stats() const { return stats_; }

 private:
  LoopClosureParams params_;
  std::shared_ptr<const Vocabulary> vocabulary_;
  std::unique_ptr<LoopDetector> detector_;
  PoseGraph graph_;
  int sequence_ = 1;
  int next_index_ = 0;
  int skip_counter_ = 0;
  int64_t last_t_ns_ = INT64_MIN;
  std::optional<Eigen::Vector3d> last_used_p_;
  std::vector<int> held_;  ///< indices of the held keyframes, increasing
  std::optional<RelocalizationMatch> last_loop_;
  Stats stats_;
  FastThresholdHint fast_hint_;  ///< the last keyframe's FAST threshold (speed only)
  /// What updateResultCsv() last wrote: its path, the graph's poses revision then and the
  /// newest keyframe index in the file (nullopt: nothing written yet).
  struct ResultFileState {
    std::string path;
    uint64_t revision = 0;
    int last_index = 0;
  };
  std::optional<ResultFileState> result_file_;

  /// True when keyframe @p index (in the graph, not held) is within the database thresholds of a
  /// held keyframe; @p loop: the loop it closed, if any.
  bool nearHeldKeyframe(int index, const std::optional<LoopMatch>& loop) const;
};

}  // namespace vins::pose_graph
