// The real EuRoC V1_01 loop pairs (../shared/data/loop_pairs_v1_01) with the shipped vocabulary
// and the EuRoC cam0 model: BoW ranking among the four images, and the 2D-2D verification
// (BRIEF matching + fundamental-matrix RANSAC) accepting both true pairs, with inliers consistent
// with the ground-truth epipolar geometry, and rejecting the wrong pairs.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "pose_graph_test_helpers.h"
#include "vins/camera_models/camera.h"
#include "vins/common/config_reader.h"
#include "vins/pose_graph/loop_detector.h"

namespace vins::pose_graph {
namespace {

namespace fs = std::filesystem;

const fs::path kDir = fs::path(VINS_SHARED_DATA_DIR) / "loop_pairs_v1_01";

struct RealPairs {
  camera_models::CameraPtr camera;
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  std::shared_ptr<const Vocabulary> voc;
  std::array<LoopKeyframe, 4> kf;          ///< left_img_0..3
  std::array<Eigen::Isometry3d, 4> T_w_b;  ///< ground truth
};

const RealPairs& realPairs() {
  static const RealPairs set = [] {
    RealPairs s;
    s.camera = camera_models::cameraFromYaml(VINS_EUROC_CONFIG);
    const ConfigReader reader(VINS_EUROC_CONFIG);
    s.T_b_c.linear() = reader.getMatrix("extrinsicRotation", 3, 3);
    s.T_b_c.translation() = reader.getMatrix("extrinsicTranslation", 3, 1);
    s.voc = std::make_shared<Vocabulary>(Vocabulary::load(VINS_POSE_GRAPH_VOCABULARY));
    std::ifstream poses(kDir / "poses.txt");
    std::string line;
    while (std::getline(poses, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream is(line);
      std::string name;
      long long t_ns = 0;
      double qw, qx, qy, qz, px, py, pz;
      is >> name >> t_ns >> qw >> qx >> qy >> qz >> px >> py >> pz;
      const int i = name[9] - '0';  // left_img_<i>.png
      s.T_w_b[i] = Eigen::Isometry3d::Identity();
      s.T_w_b[i].linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
      s.T_w_b[i].translation() = Eigen::Vector3d(px, py, pz);
      const cv::Mat img = cv::imread((kDir / name).string(), cv::IMREAD_GRAYSCALE);
      // Window features as the tracker would give them: 150 Shi-Tomasi corners, 30 px apart.
      s.kf[i] =
          makeLoopKeyframe(i, t_ns, s.T_w_b[i], img, vins_pg_test::windowCorners(img), {}, *s.voc);
    }
    return s;
  }();
  return set;
}

#define SKIP_WITHOUT_DATA()                                                          \
  do {                                                                               \
    if (!fs::exists(kDir / "poses.txt")) GTEST_SKIP() << "no real data at " << kDir; \
    if (!fs::exists(VINS_POSE_GRAPH_VOCABULARY))                                     \
      GTEST_SKIP() << "no vocabulary at " << VINS_POSE_GRAPH_VOCABULARY;             \
  } while (0)

TEST(RealLoopPairs, MatchingImageScoresHighest) {
  SKIP_WITHOUT_DATA();
  const RealPairs& s = realPairs();
  // (query, true match): (1, 0) and (3, 2).
  for (const auto& [q, m] : std::vector<std::pair<int, int>>{{1, 0}, {3, 2}}) {
    ASSERT_FALSE(s.kf[q].bow.empty());
    std::map<int, double> scores;
    for (int j = 0; j < 4; ++j) {
      if (j != q) scores[j] = Vocabulary::score(s.kf[q].bow, s.kf[j].bow);
    }
    std::printf("query img%d: score img0 %.4f img1 %.4f img2 %.4f img3 %.4f\n", q,
                scores.count(0) ? scores[0] : 1.0, scores.count(1) ? scores[1] : 1.0,
                scores.count(2) ? scores[2] : 1.0, scores.count(3) ? scores[3] : 1.0);
    for (const auto& [j, sc] : scores) {
      if (j != m) {
        EXPECT_GT(scores[m], sc) << "query " << q << ": img" << j << " beats img" << m;
      }
    }
    EXPECT_GT(scores[m], 0.05) << "the loop needs a score over 0.05";
  }
}

/// Relative motion of the query camera in the match camera from the essential matrix of the
/// normalized inlier pairs (RANSAC, 2 px at focal 460) against the ground truth: rotation error
/// [deg] and angle between the translation directions [deg].
std::pair<double, double> motionErrorVsTruth(const RealPairs& s, int q, int m,
                                             const LoopMatch& lm) {
  std::vector<cv::Point2d> a, b;
  for (size_t i = 0; i < lm.old_norm.size(); ++i) {
    const Eigen::Vector3d rq = s.camera->liftProjective(lm.query_px[i]);
    a.emplace_back(rq.x() / rq.z(), rq.y() / rq.z());
    b.emplace_back(lm.old_norm[i].x(), lm.old_norm[i].y());
  }
  cv::Mat mask;
  const cv::Mat E =
      cv::findEssentialMat(a, b, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999, 2.0 / 460.0, mask);
  cv::Mat R, t;
  cv::recoverPose(E, a, b, R, t, 1.0, cv::Point2d(0, 0), mask);
  Eigen::Matrix3d R_est;
  Eigen::Vector3d t_est;
  for (int r = 0; r < 3; ++r) {
    t_est(r) = t.at<double>(r);
    for (int c = 0; c < 3; ++c) R_est(r, c) = R.at<double>(r, c);
  }
  const Eigen::Isometry3d T_cm_cq = (s.T_w_b[m] * s.T_b_c).inverse() * (s.T_w_b[q] * s.T_b_c);
  const double rot_err =
      Eigen::AngleAxisd(T_cm_cq.linear().transpose() * R_est).angle() * 180.0 / M_PI;
  const double dir_err =
      std::acos(std::clamp(t_est.normalized().dot(T_cm_cq.translation().normalized()), -1.0, 1.0)) *
      180.0 / M_PI;
  return {rot_err, dir_err};
}

TEST(RealLoopPairs, FundamentalCheckAcceptsTruePairsAndRejectsWrongOnes) {
  SKIP_WITHOUT_DATA();
  const RealPairs& s = realPairs();
  const LoopVerifier verifier(s.camera, s.T_b_c);
  for (const auto& [q, m] : std::vector<std::pair<int, int>>{{1, 0}, {3, 2}}) {
    const LoopVerification v = verifier.verify2d(s.kf[q], s.kf[m]);
    std::printf("true pair img%d-img%d: %zu window features, %d matches, %d F inliers %s\n", q, m,
                s.kf[q].features.numWindow(), v.matched, v.fundamental_inliers,
                v.rejection.c_str());
    ASSERT_TRUE(v.accepted) << v.rejection;
    EXPECT_GT(v.fundamental_inliers, 25);
    // The inliers carry the true motion (EuRoC's ground truth orientation is good to a degree or
    // two here, so the check is on the motion, not on pixel-level epipolar distances).
    const auto [rot_err, dir_err] = motionErrorVsTruth(s, q, m, *v.match);
    std::printf(
        "  inliers' motion vs ground truth: rotation %.2f deg, translation direction "
        "%.1f deg\n",
        rot_err, dir_err);
    EXPECT_LT(rot_err, 3.0);
    EXPECT_LT(dir_err, 15.0);
  }
  for (const auto& [q, m] : std::vector<std::pair<int, int>>{{1, 2}, {3, 0}}) {
    const LoopVerification v = verifier.verify2d(s.kf[q], s.kf[m]);
    std::printf("wrong pair img%d-img%d: %d matches, %d F inliers (%s)\n", q, m, v.matched,
                v.fundamental_inliers, v.rejection.c_str());
    EXPECT_FALSE(v.accepted);
  }
}

}  // namespace
}  // namespace vins::pose_graph
