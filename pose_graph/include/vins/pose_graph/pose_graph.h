#pragma once
/// @file
/// @brief The 4-DOF pose graph (paper section VIII-A..D, eqs. 19-21): keyframes as vertices,
/// sequential edges to the previous keyframes and loop edges, optimized in position and yaw with
/// roll and pitch held from VIO; the drift correction of the live VIO and map merging.
///
/// Yaw. A rotation is split as R_w_b = Rz(yaw) * R_tilt, where Rz(yaw) is the twist of R_w_b
/// about the WORLD z axis and R_tilt the remaining swing, a rotation about a horizontal axis (the
/// swing-twist decomposition of the quaternion: the twist is (w, 0, 0, z) normalized). Unlike the
/// ZYX yaw of the original's R2ypr it is defined for every attitude short of upside down, in
/// particular for EuRoC's IMU whose x axis points up (ZYX pitch -90 deg, gimbal lock). The 4-DOF
/// state of keyframe i is (p_i, yaw_i) with R_tilt,i held from VIO: R_i = Rz(yaw_i) R_tilt,i.
///
/// Edges (eq. 19-20). An edge from an earlier keyframe i to a later keyframe j measures
/// m_ij = Rz(yaw_i)^T (p_j - p_i), the position of j in i's yaw-only frame (= R_tilt,i p_ij^i
/// with the eq. 19 p_ij^i = R_i^T (p_j - p_i); the cost is the same since R_tilt,i is held and
/// orthonormal), and yaw_ij = yaw_j - yaw_i. Residual:
///   r = [Rz(yaw_i)^T (p_j - p_i) - m_ij ;  w_yaw * normalize(yaw_j - yaw_i - yaw_ij)],
/// angles in degrees (as the original, so its weights mean the same). Sequential edges (from VIO)
/// have w_yaw = 1 and no robust loss; loop edges (query j, old keyframe i, measured by the loop
/// detector's PnP as T_old_query) have w_yaw = 1/10 and a Huber loss of scale 0.1 (eq. 21).
///
/// Sequences and merging (section VIII-D). Keyframes carry a sequence number: 0 for keyframes
/// loaded from a saved map (held fixed), 1, 2, ... for live sessions (a new one after the tracking
/// was lost). Sequences connected by loops form a component sharing one frame. When a loop joins
/// two components, the query's component is moved into the old keyframe's by the 4-DOF transform
/// that puts the query where the loop says (unless the query's component holds sequence 0, in
/// which case the other one moves); afterwards sequential and loop edges do the rest.
///
/// Optimization (as the original): per component with loops, the keyframes from the oldest loop
/// keyframe on (earlier ones are not touched), with that oldest loop keyframe and every sequence-0
/// keyframe fixed. After it, the drift of each optimized sequence is read off its newest optimized
/// keyframe, corrected = drift * vio, and applied to its keyframes added later (and by correct()).
/// Bounded (optimization_window W > 0, not in the original): when a component holds more than W
/// keyframes after its oldest loop keyframe, only its W newest are free (the region); its older
/// keyframes keep the poses earlier optimizations gave them, and those the region's edges reach
/// (per sequence the num_sequential_edges keyframes before the region, and the old keyframes of
/// the region's loops) enter the problem held, as anchors. The problem, its time and its memory
/// then stay bounded however long the flight; a loop to a place seen long ago still pulls the
/// recent trajectory onto the (held) map there.
///
/// Single-threaded and deterministic. For a node that optimizes in a thread: snapshot() under the
/// caller's lock, solve() without it, apply() under it again (keyframes and loops added in between
/// are kept; see apply()).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <vector>

namespace vins::pose_graph {

/// @brief @p deg wrapped to (-180, 180].
double normalizeAngleDeg(double deg);
/// @brief Yaw [deg] of @p R_w_b about the world z axis (the twist of the swing-twist split, see
/// the file comment), in (-180, 180]. For R = Rz(a) R_swing (R_swing about a horizontal axis) it
/// returns a; finite for every rotation (0 for a half turn about a horizontal axis).
double yawOfRotationDeg(const Eigen::Matrix3d& R_w_b);
/// @brief The rotation by @p yaw_deg about z.
Eigen::Matrix3d yawRotation(double yaw_deg);

/// @brief A 4-DOF transform of the world: rotation by yaw about z, then translation. Acts on poses
/// from the left: (yaw, t) * T = (Rz R_T, Rz p_T + t).
struct YawTranslation {
  double yaw_deg = 0.0;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Matrix3d R() const { return yawRotation(yaw_deg); }
  Eigen::Isometry3d toIsometry() const;
  Eigen::Isometry3d operator*(const Eigen::Isometry3d& T) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R() * p + t; }
  YawTranslation operator*(const YawTranslation& other) const;
  YawTranslation inverse() const;
  /// @brief The 4-DOF transform X with yaw(X * from) = yaw(to) and X * p_from = p_to.
  static YawTranslation between(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to);
};

/// @brief The residual of one edge (eq. 20, see the file comment), for Ceres' AutoDiffCostFunction
/// <FourDofEdgeResidual, 4, 4, 4>: parameter blocks (x, y, z, yaw [deg]) of the earlier keyframe i
/// and the later keyframe j. The yaw difference is wrapped to [-180, 180).
struct FourDofEdgeResidual {
  Eigen::Vector3d m_ij = Eigen::Vector3d::Zero();  ///< j's position in i's yaw-only frame
  double yaw_ij_deg = 0.0;
  double yaw_weight = 1.0;

  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, T* residual) const {
    using std::cos;
    using std::floor;
    using std::sin;
    const T yaw_i = pose_i[3] * T(M_PI / 180.0);
    const T c = cos(yaw_i), s = sin(yaw_i);
    const T dx = pose_j[0] - pose_i[0], dy = pose_j[1] - pose_i[1], dz = pose_j[2] - pose_i[2];
    residual[0] = c * dx + s * dy - T(m_ij.x());  // Rz(yaw_i)^T (p_j - p_i) - m_ij
    residual[1] = -s * dx + c * dy - T(m_ij.y());
    residual[2] = dz - T(m_ij.z());
    const T e = pose_j[3] - pose_i[3] - T(yaw_ij_deg);
    residual[3] = T(yaw_weight) * (e - T(360.0) * floor((e + T(180.0)) / T(360.0)));
    return true;
  }
};

/// @brief A loop edge stored with its query keyframe (eq. 22's v, p_iv, psi_iv).
struct LoopEdge {
  int old_index = -1;
  /// Query body pose in the old body frame (LoopMatch::T_old_query); its translation is eq. 19's
  /// p_iv with i the old keyframe.
  Eigen::Isometry3d T_old_query = Eigen::Isometry3d::Identity();
  /// yaw(R_query) - yaw(R_query R_old_query^T) [deg], (-180, 180]: the loop's yaw_ij in the split
  /// above. Equals LoopMatch::relative_yaw_deg when the two views have the same roll and pitch.
  double relative_yaw_deg = 0.0;
};

/// @brief One vertex.
struct PoseGraphKeyframe {
  int index = -1;
  int64_t t_ns = 0;
  int sequence = 1;  ///< 0: loaded from a map (fixed); >= 1: live sessions
  /// The VIO pose, moved into its component's frame by the merges so far (identity moves until
  /// its sequence first loops to another one). The sequential edges come from these.
  Eigen::Isometry3d T_w_b_vio = Eigen::Isometry3d::Identity();
  /// The loop-corrected pose (the vertex's state, same roll and pitch as T_w_b_vio).
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  std::optional<LoopEdge> loop;
};

/// @brief Parameters of the optimization (defaults: the original's, but for optimization_window).
struct PoseGraphOptimizerParams {
  int num_sequential_edges = 4;        ///< edges from a keyframe to this many previous ones
  int max_num_iterations = 5;          ///< Ceres iterations per optimize()
  double loop_huber_scale = 0.1;       ///< Huber scale on loop edges; <= 0: no robust loss
  double sequential_yaw_weight = 1.0;  ///< residual per degree of yaw, sequential edges
  double loop_yaw_weight = 0.1;  ///< residual per degree of yaw, loop edges (the original's /10)
  /// At most this many of a component's newest keyframes are optimized; the older ones are held
  /// where the last optimizations put them (see the file comment). 0: every keyframe from the
  /// oldest loop keyframe on, as the original, whose problem grows with the time flown.
  int optimization_window = kDefaultOptimizationWindow;
  static constexpr int kDefaultOptimizationWindow = 1000;
  /// @brief Throws std::invalid_argument on a count below 1 or a non-positive weight.
  void validate() const;
};

/// @brief A frozen copy of what one optimization needs (see PoseGraph::snapshot()).
struct PoseGraphProblem {
  struct Node {
    int index = -1;
    int sequence = 0;
    Eigen::Vector4d initial = Eigen::Vector4d::Zero();  ///< x, y, z, yaw [deg] (corrected pose)
    bool fixed = false;
    /// Held, outside a windowed region: an end of the region's sequential or loop edges.
    bool anchor = false;
  };
  struct Edge {
    int i = -1, j = -1;  ///< into nodes: the earlier (i) and later (j) keyframe
    Eigen::Vector3d m_ij = Eigen::Vector3d::Zero();  ///< j's position in i's yaw-only frame
    double yaw_ij_deg = 0.0;
    bool loop = false;
  };
  std::vector<Node> nodes;  ///< increasing index
  std::vector<Edge> edges;
  std::map<int, int> sequence_epoch;  ///< per sequence, its merge count at the snapshot
  PoseGraphOptimizerParams params;
  bool empty() const { return nodes.empty(); }
};

/// @brief What solve() found.
struct PoseGraphSolution {
  std::vector<int> indices;            ///< node keyframe indices (as the problem)
  std::vector<Eigen::Vector4d> poses;  ///< x, y, z, yaw [deg] per node
  std::vector<bool> fixed;             ///< per node: held (apply() leaves it as it is)
  std::vector<bool> anchor;            ///< per node: an anchor (see PoseGraphProblem::Node)
  std::map<int, int> sequence_epoch;   ///< copied from the problem
  int num_nodes = 0, num_fixed = 0, num_anchors = 0, num_sequential_edges = 0, num_loop_edges = 0;
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  double solve_time_s = 0.0;
  bool usable = false;  ///< Ceres returned a finite solution
  void print(std::ostream& os) const;
};

/// @brief Which sparse linear solver solve() uses: SPARSE_NORMAL_CHOLESKY with SuiteSparse (as the
/// original) when Ceres has it, else with Eigen's sparse Cholesky, else DENSE_QR. A string for
/// logs and tests.
const char* poseGraphLinearSolverName();

/// @brief The pose graph. Keyframe indices are the caller's, strictly increasing as added.
class PoseGraph {
 public:
  explicit PoseGraph(const PoseGraphOptimizerParams& params = {});

  /// @brief Adds a live keyframe with its raw VIO pose in sequence @p sequence (>= 1): stored
  /// T_w_b_vio = (the sequence's merge transform) * raw, T_w_b = drift(sequence) * T_w_b_vio.
  /// Throws std::invalid_argument on an index not above the last one or a sequence < 1.
  const PoseGraphKeyframe& addKeyframe(int index, int64_t t_ns, const Eigen::Isometry3d& T_w_b_raw,
                                       int sequence = 1);
  /// @brief Adds a keyframe as given (a loaded map's, normally sequence 0); its loop, if any, must
  /// point to a keyframe already added. Same index rule. Throws std::invalid_argument.
  const PoseGraphKeyframe& addLoadedKeyframe(const PoseGraphKeyframe& keyframe);
  /// @brief Adds (or replaces) the loop edge of @p query_index to the older @p old_index with the
  /// relative pose of a verified loop (LoopMatch::T_old_query). When the two are in different
  /// components, they are merged first (see the file comment). Throws std::invalid_argument on an
  /// unknown index or old_index >= query_index.
  void addLoop(int query_index, int old_index, const Eigen::Isometry3d& T_old_query);

  /// @brief Replaces the measured relative pose of @p query_index's existing loop edge to
  /// @p old_index (the estimator's relocalization refines the PnP value: relo_relative_pose, as the
  /// original's updateKeyFrameLoop). Used from the next optimization on; does not request one.
  /// Returns false when there is no such edge or the value is not finite.
  bool refineLoop(int query_index, int old_index, const Eigen::Isometry3d& T_old_query);
  /// @brief True when a loop was added since the last snapshot().
  bool needsOptimization() const { return pending_; }
  /// @brief The problem for the current graph (empty when no component has a loop).
  PoseGraphProblem snapshot();
  /// @brief Solves @p problem (Ceres, sparse normal Cholesky, params.max_num_iterations).
  static PoseGraphSolution solve(const PoseGraphProblem& problem);
  /// @brief Writes @p solution back: the nodes' corrected poses (roll and pitch from VIO), each
  /// optimized sequence's drift from its newest node, and drift * vio for its keyframes added after
  /// the snapshot. Nodes of a sequence merged since the snapshot are skipped (their frame moved)
  /// and the graph is marked as needing another optimization. Unusable solutions change nothing.
  void apply(const PoseGraphSolution& solution);
  /// @brief snapshot(), solve(), apply(); returns the solution (empty when nothing to optimize).
  PoseGraphSolution optimize();

  /// @brief corrected = drift(s) * T_w_b_vio for sequence @p s (identity before its first
  /// optimization).
  YawTranslation drift(int sequence) const;
  /// @brief The merge transform of sequence @p s: T_w_b_vio = alignment(s) * raw VIO.
  YawTranslation alignment(int sequence) const;
  /// @brief Raw VIO -> corrected for sequence @p s: drift(s) * alignment(s).
  YawTranslation vioToCorrected(int sequence) const;
  /// @brief A live raw VIO pose of sequence @p sequence, corrected: vioToCorrected(sequence) * T.
  Eigen::Isometry3d correct(const Eigen::Isometry3d& T_w_b_raw, int sequence) const;
  /// @brief The same for the newest keyframe's sequence.
  Eigen::Isometry3d correct(const Eigen::Isometry3d& T_w_b_raw) const {
    return correct(T_w_b_raw, newestSequence());
  }
  /// @brief The sequence of the newest keyframe (1 when empty).
  int newestSequence() const;
  /// @brief Merge count of sequence @p s (how often its frame moved).
  int sequenceEpoch(int sequence) const;
  /// @brief True when sequences @p a and @p b are in one component.
  bool connected(int a, int b) const;

  const std::map<int, PoseGraphKeyframe>& keyframes() const { return keyframes_; }
  /// @brief Throws std::out_of_range when absent.
  const PoseGraphKeyframe& keyframe(int index) const { return keyframes_.at(index); }
  bool has(int index) const { return keyframes_.count(index) != 0; }
  size_t size() const { return keyframes_.size(); }
  int numLoops() const { return num_loops_; }
  /// @brief Changes whenever a stored keyframe's pose may have changed (a merge moved a component,
  /// apply() wrote a solution); adding keyframes or loops alone leaves it.
  uint64_t posesRevision() const { return poses_revision_; }
  const PoseGraphOptimizerParams& params() const { return params_; }

 private:
  struct Sequence {
    YawTranslation alignment;  ///< raw VIO -> component frame
    YawTranslation drift;      ///< component-frame VIO -> corrected
    int component = 0;         ///< lowest sequence of its component
    int epoch = 0;
  };
  Sequence& sequenceState(int s);
  const Sequence* findSequence(int s) const;
  /// Moves every keyframe of component @p component by @p X (vio, corrected, alignment, drift).
  void moveComponent(int component, const YawTranslation& X);
  void checkNewIndex(int index) const;

  PoseGraphOptimizerParams params_;
  std::map<int, PoseGraphKeyframe> keyframes_;
  std::map<int, Sequence> sequences_;
  int num_loops_ = 0;
  uint64_t poses_revision_ = 0;
  bool pending_ = false;  ///< a loop added (or a merge skipped nodes) since the last snapshot
};

}  // namespace vins::pose_graph
