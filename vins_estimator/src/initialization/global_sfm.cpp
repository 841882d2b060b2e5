#include "vins/estimator/initialization/global_sfm.h"

#include <ceres/ceres.h>

#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <string>

namespace vins::estimator {
namespace {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

/// Reprojection error on the normalized image plane of a point X (reference frame l) in a camera
/// with pose (q_c_l, t_c_l):  r = [x/z - u, y/z - v] with [x y z] = R(q_c_l) X + t_c_l.
/// q_c_l is stored as Eigen coefficients (x, y, z, w).
struct ReprojectionCost {
  ReprojectionCost(double u, double v) : u_(u), v_(v) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* X, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_c_l(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_c_l(t);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> X_l(X);
    const Eigen::Matrix<T, 3, 1> X_c = q_c_l * X_l + t_c_l;
    r[0] = X_c.x() / X_c.z() - T(u_);
    r[1] = X_c.y() / X_c.z() - T(v_);
    return true;
  }
  double u_;
  double v_;
};

/// The state of the SfM while it is built.
class SfmBuilder {
 public:
  SfmBuilder(int num_frames, const std::vector<SfmFeature>& features)
      : n_(num_frames),
        features_(features),
        R_c_l_(num_frames, Eigen::Matrix3d::Identity()),
        t_c_l_(num_frames, Eigen::Vector3d::Zero()),
        known_(num_frames, false),
        triangulated_(features.size(), false),
        X_l_(features.size(), Eigen::Vector3d::Zero()) {}

  void setPose(int i, const Eigen::Matrix3d& R_c_l, const Eigen::Vector3d& t_c_l) {
    R_c_l_[i] = R_c_l;
    t_c_l_[i] = t_c_l;
    known_[i] = true;
  }
  Matrix34d projection(int i) const {
    Matrix34d P;
    P.leftCols<3>() = R_c_l_[i];
    P.col(3) = t_c_l_[i];
    return P;
  }

  /// Observation of feature f in frame i, or null.
  static const Eigen::Vector2d* observation(const SfmFeature& f, int i) {
    for (const auto& o : f.observations) {
      if (o.first == i) return &o.second;
    }
    return nullptr;
  }

  /// Triangulates the features seen in frames i and j that are not triangulated yet. A point is
  /// kept only in front of both cameras (the original keeps any; behind-camera points are noise
  /// near the epipole and only hurt the PnP that follows).
  void triangulatePair(int i, int j) {
    if (i == j) return;
    const Matrix34d Pi = projection(i);
    const Matrix34d Pj = projection(j);
    for (size_t k = 0; k < features_.size(); ++k) {
      if (triangulated_[k]) continue;
      const Eigen::Vector2d* xi = observation(features_[k], i);
      const Eigen::Vector2d* xj = observation(features_[k], j);
      if (xi == nullptr || xj == nullptr) continue;
      tryTriangulate(k, i, j, *xi, *xj, Pi, Pj);
    }
  }

  void tryTriangulate(size_t k, int i, int j, const Eigen::Vector2d& xi, const Eigen::Vector2d& xj,
                      const Matrix34d& Pi, const Matrix34d& Pj) {
    const Eigen::Vector3d X = triangulatePoint(Pi, Pj, xi, xj);
    if (!X.allFinite()) return;
    const double zi = (R_c_l_[i] * X + t_c_l_[i]).z();
    const double zj = (R_c_l_[j] * X + t_c_l_[j]).z();
    if (zi <= 0.0 || zj <= 0.0) return;
    X_l_[k] = X;
    triangulated_[k] = true;
  }

  /// Triangulates every remaining feature from its first and last observations in known frames.
  void triangulateRemaining() {
    for (size_t k = 0; k < features_.size(); ++k) {
      if (triangulated_[k]) continue;
      const auto& obs = features_[k].observations;
      int first = -1;
      int last = -1;
      for (size_t m = 0; m < obs.size(); ++m) {
        const int f = obs[m].first;
        if (f < 0 || f >= n_ || !known_[f]) continue;
        if (first < 0) first = static_cast<int>(m);
        last = static_cast<int>(m);
      }
      if (first < 0 || last == first) continue;
      const int i = obs[first].first;
      const int j = obs[last].first;
      if (i == j) continue;
      tryTriangulate(k, i, j, obs[first].second, obs[last].second, projection(i), projection(j));
    }
  }

  /// PnP for frame i from the triangulated points, starting from (R_init, t_init).
  bool solvePnp(int i, const Eigen::Matrix3d& R_init, const Eigen::Vector3d& t_init,
                std::string* why) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t k = 0; k < features_.size(); ++k) {
      if (!triangulated_[k]) continue;
      const Eigen::Vector2d* x = observation(features_[k], i);
      if (x == nullptr) continue;
      obj.emplace_back(X_l_[k].x(), X_l_[k].y(), X_l_[k].z());
      img.emplace_back(x->x(), x->y());
    }
    if (static_cast<int>(obj.size()) < kSfmMinPnpPoints) {
      *why = "PnP of frame " + std::to_string(i) + ": only " + std::to_string(obj.size()) +
             " triangulated points (need " + std::to_string(kSfmMinPnpPoints) + ")";
      return false;
    }
    cv::Mat R_cv;
    cv::Mat rvec;
    cv::Mat tvec;
    cv::eigen2cv(R_init, R_cv);
    cv::Rodrigues(R_cv, rvec);
    cv::eigen2cv(t_init, tvec);
    const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
    if (!cv::solvePnP(obj, img, K, cv::Mat(), rvec, tvec, true)) {
      *why = "PnP of frame " + std::to_string(i) + " failed";
      return false;
    }
    cv::Rodrigues(rvec, R_cv);
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    cv::cv2eigen(R_cv, R);
    cv::cv2eigen(tvec, t);
    if (!R.allFinite() || !t.allFinite()) {
      *why = "PnP of frame " + std::to_string(i) + " is not finite";
      return false;
    }
    setPose(i, R, t);
    return true;
  }

  /// Bundle adjustment; frame l's pose constant, the last frame at distance 1 from l (or, with
  /// the original gauge, at its position).
  bool bundleAdjust(int l, bool original_gauge, std::string* why) {
    std::vector<Eigen::Vector4d> q(n_);  // (x, y, z, w) of q_c_l
    std::vector<Eigen::Vector3d> t(n_);
    for (int i = 0; i < n_; ++i) {
      q[i] = Eigen::Quaterniond(R_c_l_[i]).normalized().coeffs();
      t[i] = t_c_l_[i];
    }
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    for (int i = 0; i < n_; ++i) {
      problem.AddParameterBlock(q[i].data(), 4, new ceres::EigenQuaternionManifold());
      if (i == n_ - 1 && !original_gauge) {
        // |t_c_l| = |p_l_c| (R orthonormal): the sphere keeps the distance from l at its value.
        problem.AddParameterBlock(t[i].data(), 3, new ceres::SphereManifold<3>());
      } else {
        problem.AddParameterBlock(t[i].data(), 3);
      }
    }
    problem.SetParameterBlockConstant(q[l].data());
    problem.SetParameterBlockConstant(t[l].data());
    if (original_gauge) problem.SetParameterBlockConstant(t[n_ - 1].data());
    for (size_t k = 0; k < features_.size(); ++k) {
      if (!triangulated_[k]) continue;
      for (const auto& o : features_[k].observations) {
        if (o.first < 0 || o.first >= n_) continue;
        auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 4, 3, 3>(
            new ReprojectionCost(o.second.x(), o.second.y()));
        problem.AddResidualBlock(cost, nullptr, q[o.first].data(), t[o.first].data(),
                                 X_l_[k].data());
      }
    }
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.max_num_iterations = kSfmBaMaxIterations;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (summary.termination_type != ceres::CONVERGENCE &&
        !(summary.final_cost < kSfmBaMaxAcceptedCost)) {
      *why = "bundle adjustment did not converge (final cost " +
             std::to_string(summary.final_cost) + ")";
      return false;
    }
    for (int i = 0; i < n_; ++i) {
      const Eigen::Quaterniond qi(q[i](3), q[i](0), q[i](1), q[i](2));
      R_c_l_[i] = qi.normalized().toRotationMatrix();
      t_c_l_[i] = t[i];
    }
    return true;
  }

  void output(SfmResult* result) const {
    result->q_l_c.resize(n_);
    result->p_l_c.resize(n_);
    for (int i = 0; i < n_; ++i) {
      result->q_l_c[i] = Eigen::Quaterniond(R_c_l_[i].transpose()).normalized();
      result->p_l_c[i] = -R_c_l_[i].transpose() * t_c_l_[i];
    }
    result->points_l.clear();
    for (size_t k = 0; k < features_.size(); ++k) {
      if (triangulated_[k]) result->points_l[features_[k].id] = X_l_[k];
    }
  }

  const Eigen::Matrix3d& R(int i) const { return R_c_l_[i]; }
  const Eigen::Vector3d& t(int i) const { return t_c_l_[i]; }

 private:
  int n_;
  const std::vector<SfmFeature>& features_;
  std::vector<Eigen::Matrix3d> R_c_l_;  // reference l into camera i
  std::vector<Eigen::Vector3d> t_c_l_;
  std::vector<bool> known_;
  std::vector<bool> triangulated_;
  std::vector<Eigen::Vector3d> X_l_;
};

}  // namespace

Eigen::Vector3d triangulatePoint(const Eigen::Matrix<double, 3, 4>& P0,
                                 const Eigen::Matrix<double, 3, 4>& P1, const Eigen::Vector2d& x0,
                                 const Eigen::Vector2d& x1) {
  // x ~ P X for each view gives two linear equations: u P.row(2) - P.row(0), v P.row(2) - P.row(1).
  Eigen::Matrix4d A;
  A.row(0) = x0.x() * P0.row(2) - P0.row(0);
  A.row(1) = x0.y() * P0.row(2) - P0.row(1);
  A.row(2) = x1.x() * P1.row(2) - P1.row(0);
  A.row(3) = x1.y() * P1.row(2) - P1.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  return X.head<3>() / X(3);
}

SfmResult solveGlobalSfm(int num_frames, int l, const Eigen::Matrix3d& R_l_last,
                         const Eigen::Vector3d& t_l_last, const std::vector<SfmFeature>& features,
                         const SfmOptions& options) {
  SfmResult result;
  if (num_frames < 2 || l < 0 || l >= num_frames - 1) {
    result.failure =
        "invalid window: " + std::to_string(num_frames) + " frames, reference " + std::to_string(l);
    return result;
  }
  const int last = num_frames - 1;
  SfmBuilder sfm(num_frames, features);
  sfm.setPose(l, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  sfm.setPose(last, R_l_last.transpose(), -R_l_last.transpose() * t_l_last.normalized());

  sfm.triangulatePair(l, last);
  std::string why;
  for (int i = l + 1; i < last; ++i) {
    if (!sfm.solvePnp(i, sfm.R(i - 1), sfm.t(i - 1), &why)) {
      result.failure = why;
      return result;
    }
    sfm.triangulatePair(i, last);
  }
  for (int i = l + 1; i < last; ++i) sfm.triangulatePair(l, i);
  for (int i = l - 1; i >= 0; --i) {
    if (!sfm.solvePnp(i, sfm.R(i + 1), sfm.t(i + 1), &why)) {
      result.failure = why;
      return result;
    }
    sfm.triangulatePair(i, l);
  }
  sfm.triangulateRemaining();
  if (!sfm.bundleAdjust(l, options.original_gauge, &why)) {
    result.failure = why;
    return result;
  }
  sfm.output(&result);
  result.ok = true;
  return result;
}

}  // namespace vins::estimator
