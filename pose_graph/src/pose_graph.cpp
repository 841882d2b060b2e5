#include "vins/pose_graph/pose_graph.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <ostream>
#include <set>
#include <stdexcept>
#include <string>
#ifdef __GLIBC__
#include <malloc.h>  // malloc_trim
#endif

namespace vins::pose_graph {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kDegToRad = M_PI / 180.0;

Eigen::Vector4d stateOf(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d p = T.translation();
  return Eigen::Vector4d(p.x(), p.y(), p.z(), yawOfRotationDeg(T.linear()));
}

/// The edge from the earlier pose i to the later pose j, both in one frame (eq. 19).
PoseGraphProblem::Edge edgeBetween(const Eigen::Isometry3d& T_w_i, const Eigen::Isometry3d& T_w_j) {
  PoseGraphProblem::Edge e;
  const double yaw_i = yawOfRotationDeg(T_w_i.linear());
  e.m_ij = yawRotation(yaw_i).transpose() * (T_w_j.translation() - T_w_i.translation());
  e.yaw_ij_deg = normalizeAngleDeg(yawOfRotationDeg(T_w_j.linear()) - yaw_i);
  return e;
}

}  // namespace

double normalizeAngleDeg(double deg) {
  if (!std::isfinite(deg)) return deg;
  double a = std::fmod(deg, 360.0);  // (-360, 360)
  if (a > 180.0) a -= 360.0;
  if (a <= -180.0) a += 360.0;
  return a;
}

double yawOfRotationDeg(const Eigen::Matrix3d& R_w_b) {
  const Eigen::Quaterniond q(R_w_b);
  // Twist about world z of q = twist * swing: the normalized (w, 0, 0, z).
  if (q.w() * q.w() + q.z() * q.z() < 1e-18) return 0.0;
  return normalizeAngleDeg(2.0 * std::atan2(q.z(), q.w()) * kRadToDeg);
}

Eigen::Matrix3d yawRotation(double yaw_deg) {
  const double a = yaw_deg * kDegToRad;
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d R;
  R << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return R;
}

Eigen::Isometry3d YawTranslation::toIsometry() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R();
  T.translation() = t;
  return T;
}

Eigen::Isometry3d YawTranslation::operator*(const Eigen::Isometry3d& T) const {
  const Eigen::Matrix3d Rz = R();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Rz * T.linear();
  out.translation() = Rz * T.translation() + t;
  return out;
}

YawTranslation YawTranslation::operator*(const YawTranslation& other) const {
  YawTranslation out;
  out.yaw_deg = normalizeAngleDeg(yaw_deg + other.yaw_deg);
  out.t = R() * other.t + t;
  return out;
}

YawTranslation YawTranslation::inverse() const {
  YawTranslation out;
  out.yaw_deg = normalizeAngleDeg(-yaw_deg);
  out.t = -(out.R() * t);
  return out;
}

YawTranslation YawTranslation::between(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
  YawTranslation X;
  X.yaw_deg = normalizeAngleDeg(yawOfRotationDeg(to.linear()) - yawOfRotationDeg(from.linear()));
  X.t = to.translation() - X.R() * from.translation();
  return X;
}

void PoseGraphOptimizerParams::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("PoseGraphOptimizerParams: " + what);
  };
  if (num_sequential_edges < 1) fail("num_sequential_edges < 1");
  if (max_num_iterations < 1) fail("max_num_iterations < 1");
  if (optimization_window < 0) fail("optimization_window < 0");
  if (!std::isfinite(loop_huber_scale)) fail("loop_huber_scale not finite");
  if (!(sequential_yaw_weight > 0.0) || !std::isfinite(sequential_yaw_weight)) {
    fail("sequential_yaw_weight must be > 0");
  }
  if (!(loop_yaw_weight > 0.0) || !std::isfinite(loop_yaw_weight)) {
    fail("loop_yaw_weight must be > 0");
  }
}

void PoseGraphSolution::print(std::ostream& os) const {
  os << "pose graph: " << num_nodes << " nodes (" << num_fixed << " fixed, " << num_anchors
     << " of them anchors), "
     << num_sequential_edges << " sequential and " << num_loop_edges << " loop edges, "
     << iterations << " iterations, cost " << initial_cost << " -> " << final_cost << ", "
     << solve_time_s * 1e3 << " ms" << (usable ? "" : " (not usable)") << "\n";
}

const char* poseGraphLinearSolverName() {
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    return "SPARSE_NORMAL_CHOLESKY (SuiteSparse)";
  }
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    return "SPARSE_NORMAL_CHOLESKY (Eigen)";
  }
  return "DENSE_QR";
}

PoseGraph::PoseGraph(const PoseGraphOptimizerParams& params) : params_(params) {
  params_.validate();
}

PoseGraph::Sequence& PoseGraph::sequenceState(int s) {
  auto it = sequences_.find(s);
  if (it == sequences_.end()) {
    Sequence seq;
    seq.component = s;
    it = sequences_.emplace(s, seq).first;
  }
  return it->second;
}

const PoseGraph::Sequence* PoseGraph::findSequence(int s) const {
  const auto it = sequences_.find(s);
  return it == sequences_.end() ? nullptr : &it->second;
}

void PoseGraph::checkNewIndex(int index) const {
  if (!keyframes_.empty() && index <= keyframes_.rbegin()->first) {
    throw std::invalid_argument("PoseGraph: keyframe index " + std::to_string(index) +
                                " not above the last one (" +
                                std::to_string(keyframes_.rbegin()->first) + ")");
  }
}

const PoseGraphKeyframe& PoseGraph::addKeyframe(int index, int64_t t_ns,
                                                const Eigen::Isometry3d& T_w_b_raw, int sequence) {
  checkNewIndex(index);
  if (sequence < 1) {
    throw std::invalid_argument("PoseGraph::addKeyframe: live sequence " +
                                std::to_string(sequence) + " < 1 (0 is the loaded map)");
  }
  if (!T_w_b_raw.matrix().allFinite()) {
    throw std::invalid_argument("PoseGraph::addKeyframe: keyframe " + std::to_string(index) +
                                " has a non-finite pose");
  }
  const Sequence& seq = sequenceState(sequence);
  PoseGraphKeyframe kf;
  kf.index = index;
  kf.t_ns = t_ns;
  kf.sequence = sequence;
  kf.T_w_b_vio = seq.alignment * T_w_b_raw;
  kf.T_w_b = seq.drift * kf.T_w_b_vio;
  return keyframes_.emplace(index, kf).first->second;
}

const PoseGraphKeyframe& PoseGraph::addLoadedKeyframe(const PoseGraphKeyframe& keyframe) {
  checkNewIndex(keyframe.index);
  if (keyframe.sequence < 0) throw std::invalid_argument("PoseGraph: negative sequence");
  if (!keyframe.T_w_b_vio.matrix().allFinite() || !keyframe.T_w_b.matrix().allFinite()) {
    throw std::invalid_argument("PoseGraph::addLoadedKeyframe: keyframe " +
                                std::to_string(keyframe.index) + " has a non-finite pose");
  }
  sequenceState(keyframe.sequence);
  if (keyframe.loop) {
    const auto old = keyframes_.find(keyframe.loop->old_index);
    if (old == keyframes_.end()) {
      throw std::invalid_argument("PoseGraph::addLoadedKeyframe: keyframe " +
                                  std::to_string(keyframe.index) + " loops to unknown keyframe " +
                                  std::to_string(keyframe.loop->old_index));
    }
    // Already in one frame (as saved): join the components without moving them.
    const int a = sequenceState(keyframe.sequence).component;
    const int b = sequenceState(old->second.sequence).component;
    if (a != b) {
      const int keep = std::min(a, b), drop = std::max(a, b);
      for (auto& [s, seq] : sequences_) {
        if (seq.component == drop) seq.component = keep;
      }
    }
    ++num_loops_;
    pending_ = true;
  }
  return keyframes_.emplace(keyframe.index, keyframe).first->second;
}

void PoseGraph::moveComponent(int component, const YawTranslation& X) {
  ++poses_revision_;
  const YawTranslation X_inv = X.inverse();
  for (auto& [s, seq] : sequences_) {
    if (seq.component != component) continue;
    seq.alignment = X * seq.alignment;
    seq.drift = X * seq.drift * X_inv;
    ++seq.epoch;
  }
  for (auto& [index, kf] : keyframes_) {
    if (sequences_.at(kf.sequence).component != component) continue;
    kf.T_w_b_vio = X * kf.T_w_b_vio;
    kf.T_w_b = X * kf.T_w_b;
  }
}

void PoseGraph::addLoop(int query_index, int old_index, const Eigen::Isometry3d& T_old_query) {
  const auto q = keyframes_.find(query_index);
  const auto o = keyframes_.find(old_index);
  if (q == keyframes_.end() || o == keyframes_.end()) {
    throw std::invalid_argument("PoseGraph::addLoop: unknown keyframe " +
                                std::to_string(q == keyframes_.end() ? query_index : old_index));
  }
  if (old_index >= query_index) {
    throw std::invalid_argument("PoseGraph::addLoop: old keyframe " + std::to_string(old_index) +
                                " not older than the query " + std::to_string(query_index));
  }
  if (!T_old_query.matrix().allFinite()) {
    throw std::invalid_argument("PoseGraph::addLoop: non-finite relative pose");
  }
  const int cq = sequences_.at(q->second.sequence).component;
  const int co = sequences_.at(o->second.sequence).component;
  if (cq != co) {
    // Section VIII-D: pull one component into the other's frame, 4-DOF, where the loop puts it.
    auto hasLoaded = [this](int component) {
      const Sequence* s0 = findSequence(0);
      return s0 != nullptr && s0->component == component;
    };
    int moved = cq, kept = co;
    YawTranslation X;
    if (hasLoaded(cq) && !hasLoaded(co)) {
      moved = co;
      kept = cq;
      X = YawTranslation::between(o->second.T_w_b, q->second.T_w_b * T_old_query.inverse());
    } else {
      X = YawTranslation::between(q->second.T_w_b, o->second.T_w_b * T_old_query);
    }
    moveComponent(moved, X);
    const int label = std::min(moved, kept);
    for (auto& [s, seq] : sequences_) {
      if (seq.component == moved || seq.component == kept) seq.component = label;
    }
  }
  LoopEdge edge;
  edge.old_index = old_index;
  edge.T_old_query = T_old_query;
  const Eigen::Matrix3d& R_q = q->second.T_w_b_vio.linear();
  edge.relative_yaw_deg = normalizeAngleDeg(
      yawOfRotationDeg(R_q) - yawOfRotationDeg(R_q * T_old_query.linear().transpose()));
  if (!q->second.loop) ++num_loops_;
  q->second.loop = edge;
  pending_ = true;
}

bool PoseGraph::refineLoop(int query_index, int old_index, const Eigen::Isometry3d& T_old_query) {
  const auto q = keyframes_.find(query_index);
  if (q == keyframes_.end() || !q->second.loop || q->second.loop->old_index != old_index ||
      !T_old_query.matrix().allFinite()) {
    return false;
  }
  LoopEdge& edge = *q->second.loop;
  edge.T_old_query = T_old_query;
  const Eigen::Matrix3d& R_q = q->second.T_w_b_vio.linear();
  edge.relative_yaw_deg = normalizeAngleDeg(
      yawOfRotationDeg(R_q) - yawOfRotationDeg(R_q * T_old_query.linear().transpose()));
  return true;
}

PoseGraphProblem PoseGraph::snapshot() {
  PoseGraphProblem problem;
  problem.params = params_;
  pending_ = false;
  for (const auto& [s, seq] : sequences_) problem.sequence_epoch[s] = seq.epoch;

  // The oldest loop keyframe of each component.
  std::map<int, int> earliest;
  for (const auto& [index, kf] : keyframes_) {
    if (!kf.loop) continue;
    const int c = sequences_.at(kf.sequence).component;
    const auto it = earliest.find(c);
    if (it == earliest.end() || kf.loop->old_index < it->second) earliest[c] = kf.loop->old_index;
  }
  if (earliest.empty()) return problem;

  // Where each component's free region starts: its oldest loop keyframe (the original), or, with
  // optimization_window W > 0, its W-th newest keyframe when that is later ("windowed").
  std::map<int, int> start = earliest;
  if (params_.optimization_window > 0) {
    std::map<int, int> count;
    for (auto it = keyframes_.rbegin(); it != keyframes_.rend(); ++it) {
      const int c = sequences_.at(it->second.sequence).component;
      const auto e = earliest.find(c);
      if (e == earliest.end() || it->first <= e->second) continue;
      if (++count[c] == params_.optimization_window) start[c] = it->first;
    }
  }
  auto componentOf = [&](const PoseGraphKeyframe& kf) {
    return sequences_.at(kf.sequence).component;
  };
  auto windowed = [&](int c) {
    const auto it = start.find(c);
    return it != start.end() && it->second != earliest.at(c);
  };
  auto inRegion = [&](const PoseGraphKeyframe& kf) {
    const auto it = start.find(componentOf(kf));
    return it != start.end() && kf.index >= it->second;
  };

  // Anchors of a windowed component (held nodes, outside the region): per sequence, the
  // num_sequential_edges keyframes before the region (its sequential edges into it), and the old
  // keyframes of the region's loops.
  std::map<int, bool> anchor_sequential;  // keyframe index -> anchor (true: also sequential)
  {
    std::map<int, int> before;  // sequence -> anchors taken before the region
    std::set<int> in_region_seq;  // sequences with keyframes in a windowed region
    for (const auto& [index, kf] : keyframes_) {
      if (windowed(componentOf(kf)) && inRegion(kf)) in_region_seq.insert(kf.sequence);
    }
    for (auto it = keyframes_.rbegin(); it != keyframes_.rend(); ++it) {
      const PoseGraphKeyframe& kf = it->second;
      if (!windowed(componentOf(kf)) || inRegion(kf) || !in_region_seq.count(kf.sequence)) {
        continue;
      }
      int& n = before[kf.sequence];
      if (n < params_.num_sequential_edges) {
        ++n;
        anchor_sequential[kf.index] = true;
      }
    }
    for (const auto& [index, kf] : keyframes_) {
      if (!kf.loop || !windowed(componentOf(kf)) || !inRegion(kf)) continue;
      const PoseGraphKeyframe& old = keyframes_.at(kf.loop->old_index);
      if (!inRegion(old)) anchor_sequential.emplace(old.index, false);
    }
  }

  std::map<int, int> node_of;                 // keyframe index -> node
  std::map<int, std::vector<int>> seq_nodes;  // sequence -> its nodes with sequential edges
  std::map<int, bool> component_fixed;        // component -> holds a fixed node
  for (const auto& [index, kf] : keyframes_) {
    const int c = componentOf(kf);
    const auto a = anchor_sequential.find(index);
    const bool anchor = a != anchor_sequential.end();
    if (!anchor && !inRegion(kf)) continue;
    PoseGraphProblem::Node node;
    node.index = index;
    node.sequence = kf.sequence;
    node.initial = stateOf(kf.T_w_b);
    node.anchor = anchor;
    node.fixed = anchor || kf.sequence == 0 || (!windowed(c) && index == earliest.at(c));
    if (node.fixed) component_fixed[c] = true;
    node_of[index] = static_cast<int>(problem.nodes.size());
    if (!anchor || a->second) {
      seq_nodes[kf.sequence].push_back(static_cast<int>(problem.nodes.size()));
    }
    problem.nodes.push_back(node);
  }
  // A component's problem must hold a node (the 4-DOF gauge). A windowed region normally reaches
  // one through its anchors (the keyframes of its oldest loop keyframe's sequence before it, or
  // the old end of the loop that merged a newer sequence in); should none be there, its oldest
  // node is held, as the original holds the oldest loop keyframe.
  for (PoseGraphProblem::Node& node : problem.nodes) {
    const int c = sequences_.at(node.sequence).component;
    if (!component_fixed[c]) {
      node.fixed = true;
      component_fixed[c] = true;
    }
  }
  // Sequential edges: each node to the previous num_sequential_edges nodes of its sequence, from
  // the VIO poses.
  for (const auto& [s, list] : seq_nodes) {
    for (size_t k = 0; k < list.size(); ++k) {
      const PoseGraphProblem::Node& nj = problem.nodes[list[k]];
      for (int d = 1; d <= params_.num_sequential_edges && static_cast<int>(k) - d >= 0; ++d) {
        const PoseGraphProblem::Node& ni = problem.nodes[list[k - d]];
        if (ni.fixed && nj.fixed) continue;
        PoseGraphProblem::Edge e =
            edgeBetween(keyframes_.at(ni.index).T_w_b_vio, keyframes_.at(nj.index).T_w_b_vio);
        e.i = list[k - d];
        e.j = list[k];
        problem.edges.push_back(e);
      }
    }
  }
  // Loop edges: the old keyframe as the PnP found it in the query's VIO frame.
  for (const auto& [index, kf] : keyframes_) {
    if (!kf.loop) continue;
    const auto jq = node_of.find(index);
    const auto io = node_of.find(kf.loop->old_index);
    if (jq == node_of.end() || io == node_of.end()) continue;
    if (problem.nodes[jq->second].fixed && problem.nodes[io->second].fixed) continue;
    const Eigen::Isometry3d T_w_old = kf.T_w_b_vio * kf.loop->T_old_query.inverse();
    PoseGraphProblem::Edge e = edgeBetween(T_w_old, kf.T_w_b_vio);
    e.yaw_ij_deg = kf.loop->relative_yaw_deg;
    e.i = io->second;
    e.j = jq->second;
    e.loop = true;
    problem.edges.push_back(e);
  }
  return problem;
}

namespace {

PoseGraphSolution solveWithCeres(const PoseGraphProblem& problem) {
  const auto t0 = std::chrono::steady_clock::now();
  PoseGraphSolution sol;
  sol.sequence_epoch = problem.sequence_epoch;
  sol.num_nodes = static_cast<int>(problem.nodes.size());
  std::vector<std::array<double, 4>> x(problem.nodes.size());
  for (size_t n = 0; n < problem.nodes.size(); ++n) {
    sol.indices.push_back(problem.nodes[n].index);
    sol.fixed.push_back(problem.nodes[n].fixed);
    sol.anchor.push_back(problem.nodes[n].anchor);
    if (problem.nodes[n].anchor) ++sol.num_anchors;
    for (int k = 0; k < 4; ++k) x[n][k] = problem.nodes[n].initial[k];
    if (problem.nodes[n].fixed) ++sol.num_fixed;
  }
  if (problem.nodes.empty()) return sol;

  // Owners first: the problem (which does not own them) must go before they do.
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  std::unique_ptr<ceres::LossFunction> loop_loss;
  if (problem.params.loop_huber_scale > 0.0) {
    loop_loss = std::make_unique<ceres::HuberLoss>(problem.params.loop_huber_scale);
  }
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem cp(po);
  for (const PoseGraphProblem::Edge& e : problem.edges) {
    FourDofEdgeResidual r;
    r.m_ij = e.m_ij;
    r.yaw_ij_deg = e.yaw_ij_deg;
    r.yaw_weight = e.loop ? problem.params.loop_yaw_weight : problem.params.sequential_yaw_weight;
    costs.push_back(std::make_unique<ceres::AutoDiffCostFunction<FourDofEdgeResidual, 4, 4, 4>>(
        std::make_unique<FourDofEdgeResidual>(r).release()));
    cp.AddResidualBlock(costs.back().get(), e.loop ? loop_loss.get() : nullptr, x[e.i].data(),
                        x[e.j].data());
    (e.loop ? sol.num_loop_edges : sol.num_sequential_edges)++;
  }
  bool any_free = false;
  for (size_t n = 0; n < problem.nodes.size(); ++n) {
    if (!cp.HasParameterBlock(x[n].data())) continue;
    if (problem.nodes[n].fixed) {
      cp.SetParameterBlockConstant(x[n].data());
    } else {
      any_free = true;
    }
  }
  if (any_free) {
    ceres::Solver::Options options;
    if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
      options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    } else if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
      options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
    } else {
      options.linear_solver_type = ceres::DENSE_QR;
    }
    options.max_num_iterations = problem.params.max_num_iterations;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &cp, &summary);
    sol.iterations = static_cast<int>(summary.iterations.size()) - 1;
    sol.initial_cost = summary.initial_cost;
    sol.final_cost = summary.final_cost;
    sol.usable = summary.IsSolutionUsable();
  } else {
    sol.usable = true;
  }
  for (const auto& xi : x) {
    Eigen::Vector4d v(xi[0], xi[1], xi[2], normalizeAngleDeg(xi[3]));
    if (!v.allFinite()) sol.usable = false;
    sol.poses.push_back(v);
  }
  sol.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sol;
}

}  // namespace

PoseGraphSolution PoseGraph::solve(const PoseGraphProblem& problem) {
  PoseGraphSolution sol = solveWithCeres(problem);
#ifdef __GLIBC__
  // The Ceres problem, its Jacobian and the Cholesky factor (megabytes for a window of 1000
  // keyframes) are freed by now, but glibc keeps freed heap memory mapped for reuse: hand its
  // free pages back to the system (about a millisecond, once per optimization), so that the
  // process's resident memory is what it holds between optimizations.
  malloc_trim(0);
#endif
  return sol;
}

void PoseGraph::apply(const PoseGraphSolution& solution) {
  if (!solution.usable || solution.indices.empty()) return;
  ++poses_revision_;
  std::map<int, int> newest_node;  // sequence -> keyframe index of its newest applied node
  for (size_t n = 0; n < solution.indices.size(); ++n) {
    const auto it = keyframes_.find(solution.indices[n]);
    if (it == keyframes_.end()) continue;
    PoseGraphKeyframe& kf = it->second;
    const auto epoch = solution.sequence_epoch.find(kf.sequence);
    if (epoch == solution.sequence_epoch.end() ||
        epoch->second != sequences_.at(kf.sequence).epoch) {
      pending_ = true;  // its frame moved since the snapshot: optimize again
      continue;
    }
    // An anchor is an older keyframe held outside a windowed region: its sequence's drift is
    // read off the region (or, with the sequence wholly outside it, left as it is).
    if (n < solution.anchor.size() && solution.anchor[n]) continue;
    newest_node[kf.sequence] = kf.index;
    if (solution.fixed[n]) continue;
    const Eigen::Vector4d& v = solution.poses[n];
    const Eigen::Matrix3d& R_vio = kf.T_w_b_vio.linear();
    kf.T_w_b.linear() = yawRotation(v[3] - yawOfRotationDeg(R_vio)) * R_vio;
    kf.T_w_b.translation() = v.head<3>();
  }
  for (const auto& [s, index] : newest_node) {
    const PoseGraphKeyframe& kf = keyframes_.at(index);
    Sequence& seq = sequences_.at(s);
    seq.drift = YawTranslation::between(kf.T_w_b_vio, kf.T_w_b);
    for (auto it = keyframes_.upper_bound(index); it != keyframes_.end(); ++it) {
      if (it->second.sequence == s) it->second.T_w_b = seq.drift * it->second.T_w_b_vio;
    }
  }
}

PoseGraphSolution PoseGraph::optimize() {
  const PoseGraphProblem problem = snapshot();
  PoseGraphSolution solution = solve(problem);
  apply(solution);
  return solution;
}

YawTranslation PoseGraph::drift(int sequence) const {
  const Sequence* s = findSequence(sequence);
  return s != nullptr ? s->drift : YawTranslation();
}

YawTranslation PoseGraph::alignment(int sequence) const {
  const Sequence* s = findSequence(sequence);
  return s != nullptr ? s->alignment : YawTranslation();
}

YawTranslation PoseGraph::vioToCorrected(int sequence) const {
  return drift(sequence) * alignment(sequence);
}

Eigen::Isometry3d PoseGraph::correct(const Eigen::Isometry3d& T_w_b_raw, int sequence) const {
  return vioToCorrected(sequence) * T_w_b_raw;
}

int PoseGraph::newestSequence() const {
  return keyframes_.empty() ? 1 : keyframes_.rbegin()->second.sequence;
}

int PoseGraph::sequenceEpoch(int sequence) const {
  const Sequence* s = findSequence(sequence);
  return s != nullptr ? s->epoch : 0;
}

bool PoseGraph::connected(int a, int b) const {
  if (a == b) return true;
  const Sequence* sa = findSequence(a);
  const Sequence* sb = findSequence(b);
  return sa != nullptr && sb != nullptr && sa->component == sb->component;
}

}  // namespace vins::pose_graph
