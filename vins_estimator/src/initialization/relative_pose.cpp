#include "vins/estimator/initialization/relative_pose.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

namespace vins::estimator {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

/// The pose (R_b_a, t_b_a) of the refinement: X_b = R X_a + t, |t| = 1.
struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

/// Perturbation: R' = Exp(w) R, t' = normalize(t + B d) with B a basis of the plane orthogonal
/// to t; delta = [w (3), d (2)].
Pose perturb(const Pose& p, const Eigen::Matrix<double, 5, 1>& delta) {
  Eigen::Vector3d e = std::abs(p.t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d b1 = (e - p.t * p.t.dot(e)).normalized();
  const Eigen::Vector3d b2 = p.t.cross(b1);
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  Pose out;
  out.R = (angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                       : Eigen::Matrix3d::Identity()) *
          p.R;
  out.t = (p.t + delta(3) * b1 + delta(4) * b2).normalized();
  return out;
}

/// Signed Sampson distances of x_b^T E x_a = 0, E = [t]x R.
Eigen::VectorXd sampson(const Pose& p, const std::vector<Eigen::Vector3d>& xa,
                        const std::vector<Eigen::Vector3d>& xb) {
  const Eigen::Matrix3d E = skew(p.t) * p.R;
  Eigen::VectorXd r(xa.size());
  for (size_t i = 0; i < xa.size(); ++i) {
    const Eigen::Vector3d Ex = E * xa[i];
    const Eigen::Vector3d Etx = E.transpose() * xb[i];
    const double den = Ex.head<2>().squaredNorm() + Etx.head<2>().squaredNorm();
    r(i) = xb[i].dot(Ex) / std::sqrt(std::max(den, 1e-300));
  }
  return r;
}

/// Levenberg-Marquardt on the Sampson errors, numerical (central difference) Jacobians.
Pose refine(const Pose& start, const std::vector<Eigen::Vector3d>& xa,
            const std::vector<Eigen::Vector3d>& xb) {
  Pose p = start;
  Eigen::VectorXd r = sampson(p, xa, xb);
  double cost = r.squaredNorm();
  double lambda = 1e-4;
  constexpr double kStep = 1e-7;
  for (int it = 0; it < kRelativePoseRefineIterations; ++it) {
    Eigen::MatrixXd J(r.size(), 5);
    for (int j = 0; j < 5; ++j) {
      Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
      d(j) = kStep;
      J.col(j) = (sampson(perturb(p, d), xa, xb) - sampson(perturb(p, -d), xa, xb)) / (2 * kStep);
    }
    const Eigen::Matrix<double, 5, 5> H = J.transpose() * J;
    const Eigen::Matrix<double, 5, 1> g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 5, 5> A = H;
      A.diagonal() += lambda * H.diagonal().cwiseMax(1e-12);
      const Eigen::Matrix<double, 5, 1> delta = -A.ldlt().solve(g);
      if (!delta.allFinite()) return p;
      const Pose cand = perturb(p, delta);
      const Eigen::VectorXd rc = sampson(cand, xa, xb);
      const double cc = rc.squaredNorm();
      if (cc < cost) {
        p = cand;
        r = rc;
        const bool tiny = delta.norm() < 1e-12 || cost - cc < 1e-14 * cost;
        cost = cc;
        lambda = std::max(lambda * 0.1, 1e-10);
        improved = true;
        if (tiny) return p;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  return p;
}

}  // namespace

double averageParallaxPx(const Correspondences& corres, double focal_px) {
  if (corres.empty()) return 0.0;
  double sum = 0.0;
  for (const auto& c : corres) {
    sum += (c.first.head<2>() - c.second.head<2>()).norm();
  }
  return focal_px * sum / static_cast<double>(corres.size());
}

bool solveRelativePose(const Correspondences& corres, Eigen::Matrix3d* R_a_b,
                       Eigen::Vector3d* t_a_b, int* inliers, double max_depth_baselines) {
  if (inliers != nullptr) *inliers = 0;
  if (static_cast<int>(corres.size()) < kRelativePoseMinCorrespondences) return false;
  std::vector<cv::Point2d> pts_a;
  std::vector<cv::Point2d> pts_b;
  pts_a.reserve(corres.size());
  pts_b.reserve(corres.size());
  for (const auto& c : corres) {
    pts_a.emplace_back(c.first.x() / c.first.z(), c.first.y() / c.first.z());
    pts_b.emplace_back(c.second.x() / c.second.z(), c.second.y() / c.second.z());
  }
  // Normalized coordinates: unit focal length, principal point at the origin; the threshold is
  // converted from pixels at the virtual focal length.
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(pts_a, pts_b, K, cv::RANSAC, kRelativePoseRansacConfidence,
                                         kRelativePoseRansacThresholdPx / kVirtualFocalPx, mask);
  if (E.rows != 3 || E.cols != 3) return false;  // none or several stacked solutions failed
  cv::Mat R_cv;
  cv::Mat t_cv;
  cv::Mat triangulated;
  // recoverPose: X_b = R X_a + t (points of a into b); mask keeps the RANSAC inliers that pass
  // the cheirality test.
  const int n_good =
      cv::recoverPose(E, pts_a, pts_b, K, R_cv, t_cv, max_depth_baselines, mask, triangulated);
  if (inliers != nullptr) *inliers = n_good;
  if (n_good <= kRelativePoseMinInliers) return false;
  Pose pose;
  cv::cv2eigen(R_cv, pose.R);
  cv::cv2eigen(t_cv, pose.t);
  pose.t.normalize();
  // Refinement set: the correspondences within a gate of the current model, not only the
  // RANSAC inliers (the 0.3 px threshold, tuned for sub-pixel tracks, keeps only a third of the
  // points at 1 px noise). First gate kRelativePoseRefineGatePx; then 4 robust sigmas of the
  // residuals of the previous set (1.4826 median |r|), within [RANSAC threshold, first gate],
  // so that with clean tracks no outlier near its epipolar line pulls the solution.
  std::vector<Eigen::Vector3d> all_a;
  std::vector<Eigen::Vector3d> all_b;
  for (size_t i = 0; i < pts_a.size(); ++i) {
    all_a.emplace_back(pts_a[i].x, pts_a[i].y, 1.0);
    all_b.emplace_back(pts_b[i].x, pts_b[i].y, 1.0);
  }
  const double max_gate = kRelativePoseRefineGatePx / kVirtualFocalPx;
  const double min_gate = kRelativePoseRansacThresholdPx / kVirtualFocalPx;
  double gate = max_gate;
  for (int round = 0; round < 3; ++round) {
    const Eigen::VectorXd r = sampson(pose, all_a, all_b);
    std::vector<Eigen::Vector3d> xa;
    std::vector<Eigen::Vector3d> xb;
    for (size_t i = 0; i < all_a.size(); ++i) {
      if (std::abs(r(i)) > gate) continue;
      xa.push_back(all_a[i]);
      xb.push_back(all_b[i]);
    }
    if (static_cast<int>(xa.size()) <= kRelativePoseMinInliers) break;
    pose = refine(pose, xa, xb);
    std::vector<double> abs_r;
    const Eigen::VectorXd rr = sampson(pose, xa, xb);
    for (int i = 0; i < rr.size(); ++i) abs_r.push_back(std::abs(rr(i)));
    std::nth_element(abs_r.begin(), abs_r.begin() + abs_r.size() / 2, abs_r.end());
    gate = std::clamp(4.0 * 1.4826 * abs_r[abs_r.size() / 2], min_gate, max_gate);
  }
  *R_a_b = pose.R.transpose();
  *t_a_b = -(pose.R.transpose() * pose.t).normalized();
  return true;
}

}  // namespace vins::estimator
