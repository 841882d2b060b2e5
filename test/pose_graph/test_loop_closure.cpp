// The LoopClosure pipeline end to end on rendered keyframes (the synthetic hall, EuRoC cam0, the
// shipped vocabulary): keyframes with window features and 3-D points from the renderer's depth,
// VIO poses from the truth with injected 4-DOF drift. Checks that loops are found at the revisit
// and the drift is reduced, vins_result_loop.csv, the relocalization match, the skip rules, bad
// input, and a second session merged into the saved map.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "pose_graph_test_helpers.h"
#include "vins/pose_graph/loop_closure.h"
#include "vins_test/temp_dir.h"

namespace vins::pose_graph {
namespace {

namespace fs = std::filesystem;
using vins_render_test::eurocT_b_c;

constexpr int kPerTurn = 60;  // 6 degrees between keyframes: keyframe i + 60 revisits i
constexpr int64_t kT0 = 1403715273262142976LL;

YawTranslation driftAt(int i) {
  // 0.05 deg and (3, -2, 1) mm per keyframe: 4 deg and 0.3 m after 80 keyframes.
  return YawTranslation{0.05 * i, Eigen::Vector3d(0.003, -0.002, 0.001) * i};
}

Eigen::Isometry3d cameraPose(int i) {
  const double a = 2.0 * M_PI * i / kPerTurn;
  return vins_render_test::lookPose(Eigen::Vector3d(1.2 * std::cos(a), 1.2 * std::sin(a), 1.5), a,
                                    0.1);
}

Eigen::Isometry3d bodyPose(int i) { return cameraPose(i) * eurocT_b_c().inverse(); }

const render::Renderer& renderer() {
  static const std::unique_ptr<render::Renderer> r = [] {
    auto scene = std::make_shared<render::Scene>(vins_pg_test::variedSceneParams(31));
    render::RendererOptions ro;
    ro.supersampling = 1;
    return std::make_unique<render::Renderer>(scene, vins_render_test::eurocCam0(), ro);
  }();
  return *r;
}

std::shared_ptr<const Vocabulary> shippedVocabulary() {
  static const auto voc =
      std::make_shared<const Vocabulary>(Vocabulary::load(VINS_POSE_GRAPH_VOCABULARY));
  return voc;
}

/// The estimator's keyframe for circle keyframe @p i in a VIO world moved by @p frame (drift):
/// Shi-Tomasi corners with a valid depth, their normalized coordinates and world points; feature
/// ids 1000 i + j.
KeyframeInput renderKeyframe(int i, const YawTranslation& frame) {
  render::FrameOptions fo;
  fo.noise_sigma = 2.0;
  fo.noise_seed = static_cast<uint64_t>(i);
  cv::Mat depth;
  const Eigen::Isometry3d T_w_c = cameraPose(i);
  KeyframeInput in;
  in.image = renderer().render(T_w_c, fo, &depth);
  in.t_ns = kT0 + 100000000LL * i;
  in.T_w_b = frame * bodyPose(i);
  int j = 0;
  for (const cv::Point2f& px : vins_pg_test::windowCorners(in.image)) {
    const auto X = vins_pg_test::backProject(renderer().camera(), depth, T_w_c, px);
    ++j;
    if (!X) continue;
    KeyframePoint kp;
    kp.px = Eigen::Vector2d(px.x, px.y);
    const Eigen::Vector3d ray = renderer().camera().liftProjective(kp.px);
    kp.norm = ray.hnormalized();
    kp.p_w = frame * *X;
    kp.feature_id = 1000 * i + j;
    in.points.push_back(kp);
  }
  return in;
}

LoopClosure makePipeline(const LoopClosureParams& p = {}) {
  return LoopClosure(shippedVocabulary(), vins_render_test::eurocCam0(), eurocT_b_c(), p);
}

/// Session 1: circle keyframes 0..81 (the first 10 dropped by skip_first), optimized after every
/// loop as the node does. Returns the circle keyframe of each graph index in @p circle_of.
struct Session {
  std::unique_ptr<LoopClosure> lc;
  std::vector<int> circle_of;  ///< graph index -> circle keyframe
  std::vector<RelocalizationMatch> loops;
  std::vector<double> solve_ms;
};

Session runFirstSession() {
  Session s;
  s.lc = std::make_unique<LoopClosure>(makePipeline());
  for (int i = 0; i < 82; ++i) {
    const LoopClosure::AddResult r = s.lc->addKeyframe(renderKeyframe(i, driftAt(i)));
    if (r.status != LoopClosure::Status::kAdded) continue;
    EXPECT_EQ(r.index, static_cast<int>(s.circle_of.size()));
    s.circle_of.push_back(i);
    if (r.loop) {
      s.loops.push_back(*r.loop);
      const PoseGraphSolution sol = s.lc->optimize();
      EXPECT_TRUE(sol.usable);
      s.solve_ms.push_back(1e3 * sol.solve_time_s);
    }
  }
  return s;
}

TEST(LoopClosure, RenderedCircleLoopsReduceDrift) {
  const Session s = runFirstSession();
  const LoopClosure& lc = *s.lc;
  EXPECT_EQ(lc.stats().received, 82);
  EXPECT_EQ(lc.stats().skipped, 10);
  ASSERT_EQ(lc.graph().size(), 72u);
  ASSERT_GE(s.loops.size(), 4u) << "loops at the revisit";
  std::printf("%zu loops (%lld candidates); first %d -> %d, last %d -> %d; solve %.2f ms (last)\n",
              s.loops.size(), static_cast<long long>(lc.stats().candidates),
              s.loops.front().match.query_index, s.loops.front().match.old_index,
              s.loops.back().match.query_index, s.loops.back().match.old_index, s.solve_ms.back());
  for (const RelocalizationMatch& m : s.loops) {
    const int cq = s.circle_of[m.match.query_index], co = s.circle_of[m.match.old_index];
    EXPECT_GE(cq, kPerTurn) << "a loop before the revisit";
    // The candidate rule takes the oldest well-scoring neighbour: a few keyframes before the
    // same place, within the 30 deg of relative yaw the verification allows.
    EXPECT_LE(std::abs(cq - kPerTurn - co), 4) << "loop " << cq << " -> " << co;
    const Eigen::Isometry3d truth = bodyPose(co).inverse() * bodyPose(cq);
    EXPECT_LT(Eigen::AngleAxisd(truth.linear().transpose() * m.match.T_old_query.linear()).angle(),
              M_PI / 180.0)
        << cq;
    EXPECT_LT((truth.translation() - m.match.T_old_query.translation()).norm(), 0.05) << cq;
    // The relocalization data: tracker ids of the query's matched features, old normalized
    // points, the old keyframe's pose and stamps.
    ASSERT_EQ(m.feature_ids.size(), m.match.old_norm.size());
    for (int id : m.feature_ids) EXPECT_EQ(id / 1000, cq);
    EXPECT_EQ(m.query_t_ns, kT0 + 100000000LL * cq);
    EXPECT_EQ(m.old_t_ns, kT0 + 100000000LL * co);
  }
  ASSERT_TRUE(lc.lastLoop().has_value());
  EXPECT_EQ(lc.lastLoop()->match.query_index, s.loops.back().match.query_index);

  // Errors in the frame of the fixed keyframe (the oldest loop keyframe keeps its VIO pose).
  int fixed = s.loops.front().match.old_index;
  for (const RelocalizationMatch& m : s.loops) fixed = std::min(fixed, m.match.old_index);
  const YawTranslation map_frame = driftAt(s.circle_of[fixed]);
  double before = 0.0, after = 0.0;
  for (int k = 0; k < static_cast<int>(s.circle_of.size()); ++k) {
    const int i = s.circle_of[k];
    if (i < kPerTurn + 4) continue;  // the revisit, from its first loops on
    const Eigen::Vector3d truth = (map_frame * bodyPose(i)).translation();
    before = std::max(before, ((driftAt(i) * bodyPose(i)).translation() - truth).norm());
    after = std::max(after, (lc.graph().keyframe(k).T_w_b.translation() - truth).norm());
  }
  const YawTranslation d = lc.drift();
  std::printf(
      "revisit position error %.3f m (VIO) -> %.3f m (corrected); drift yaw %.2f deg, t "
      "(%.3f %.3f %.3f)\n",
      before, after, d.yaw_deg, d.t.x(), d.t.y(), d.t.z());
  EXPECT_GT(before, 0.15);
  EXPECT_LT(after, 0.4 * before);
  EXPECT_LT(d.yaw_deg, 0.0);  // against the injected (positive) yaw drift
  // A live pose is corrected the same way.
  const Eigen::Isometry3d live = driftAt(85) * bodyPose(85);
  EXPECT_TRUE(lc.correct(live).isApprox(d * live, 1e-12));

  // vins_result_loop.csv: one row per keyframe, t_ns then p and q, trailing comma.
  const fs::path csv = vins_test::uniqueTempPath("vins_result_loop") += ".csv";
  lc.writeResultCsv(csv.string());
  std::ifstream in(csv);
  std::string line;
  size_t rows = 0;
  const std::vector<CorrectedPose> poses = lc.correctedPoses();
  while (std::getline(in, line)) {
    ASSERT_LT(rows, poses.size());
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string tok;
    while (std::getline(ls, tok, ',')) f.push_back(tok);
    ASSERT_EQ(f.size(), 8u) << line;
    EXPECT_EQ(line.back(), ',');
    EXPECT_EQ(std::stoll(f[0]), poses[rows].t_ns);
    EXPECT_NEAR(std::stod(f[1]), poses[rows].T_w_b.translation().x(), 1e-8);
    const Eigen::Quaterniond q(poses[rows].T_w_b.linear());
    EXPECT_NEAR(std::abs(std::stod(f[4]) * q.w() + std::stod(f[5]) * q.x() +
                         std::stod(f[6]) * q.y() + std::stod(f[7]) * q.z()),
                1.0, 1e-8);
    ++rows;
  }
  EXPECT_EQ(rows, poses.size());
  fs::remove(csv);
}

TEST(LoopClosure, SecondSessionMergesIntoTheSavedMap) {
  const Session first = runFirstSession();
  ASSERT_FALSE(first.loops.empty());
  const fs::path dir = vins_test::uniqueTempPath("vins_loop_closure_map");
  fs::remove_all(dir);
  first.lc->save(dir.string());

  LoopClosureParams p;
  p.skip_first = 0;
  LoopClosure lc = makePipeline(p);
  ASSERT_EQ(lc.load(dir.string()), first.lc->graph().size());
  EXPECT_THROW(lc.load(dir.string()), std::logic_error);
  EXPECT_EQ(lc.detector()->numKeyframes(), first.lc->graph().size());
  lc.optimize();  // once after loading: the loaded keyframes are fixed
  for (const auto& [index, kf] : first.lc->graph().keyframes()) {
    EXPECT_LT((lc.graph().keyframe(index).T_w_b.translation() - kf.T_w_b.translation()).norm(),
              1e-12);
  }
  // Session 2: circle keyframes 20..45 in a VIO world turned by 50 deg and moved by (2, 1, 0.3).
  const YawTranslation frame2{50.0, Eigen::Vector3d(2.0, 1.0, 0.3)};
  int first_loop = -1, loops = 0;
  std::map<int, int> circle_of;
  for (int i = 20; i <= 45; ++i) {
    const LoopClosure::AddResult r = lc.addKeyframe(renderKeyframe(i, frame2));
    ASSERT_EQ(r.status, LoopClosure::Status::kAdded) << r.reason;
    EXPECT_GT(r.index, first.lc->graph().keyframes().rbegin()->first);
    circle_of[r.index] = i;
    if (r.loop) {
      ++loops;
      EXPECT_LT(r.loop->match.old_index, static_cast<int>(first.lc->graph().size()))
          << "a loop to the loaded map";
      if (first_loop < 0) first_loop = i;
      lc.optimize();
    }
  }
  ASSERT_GT(loops, 0);
  EXPECT_TRUE(lc.graph().connected(0, 1));
  // Where session 1 put the same places (its corrected poses): session 2 must land there.
  double err = 0.0;
  for (const auto& [index, i] : circle_of) {
    if (i < first_loop) continue;
    const int map_index = i - 10;  // session 1 dropped circle keyframes 0-9
    ASSERT_EQ(first.circle_of[map_index], i);
    err = std::max(err, (lc.graph().keyframe(index).T_w_b.translation() -
                         first.lc->graph().keyframe(map_index).T_w_b.translation())
                            .norm());
  }
  const double off = (frame2 * bodyPose(30)).translation().norm();
  std::printf(
      "second session: %d loops to the map from circle keyframe %d on; max position "
      "difference to the map %.3f m (its VIO frame is %.2f m away)\n",
      loops, first_loop, err, off);
  EXPECT_LT(err, 0.08);
  // And the merged map saves and loads again.
  lc.save(dir.string());
  EXPECT_EQ(loadMap(dir.string()).size(), lc.graph().size());
  fs::remove_all(dir);
}

TEST(LoopClosure, SkipRulesAndBadInput) {
  LoopClosureParams p;
  p.skip_first = 2;
  p.skip_cnt = 1;
  p.skip_dis_m = 0.05;
  LoopClosure lc = makePipeline(p);
  KeyframeInput in;
  in.image = cv::Mat(480, 752, CV_8UC1, cv::Scalar(128));
  std::vector<LoopClosure::Status> st;
  // Positions 0, 0.1, 0.2, ... m apart, except keyframe 7 which stays at 5's place.
  for (int k = 0; k < 10; ++k) {
    in.t_ns = kT0 + k;
    in.T_w_b.translation() = Eigen::Vector3d(0.1 * (k == 7 ? 5 : k), 0, 0);
    st.push_back(lc.addKeyframe(in).status);
  }
  using S = LoopClosure::Status;
  // 0, 1: skip_first; then skip_cnt 1 uses every second one: 2 skipped, 3 used, 4 skipped,
  // 5 used, 6 skipped, 7 not moved from 5 (skip_dis), 8 skipped, 9 used.
  const std::vector<S> expected = {S::kSkipped, S::kSkipped, S::kSkipped, S::kAdded,   S::kSkipped,
                                   S::kAdded,   S::kSkipped, S::kSkipped, S::kSkipped, S::kAdded};
  EXPECT_EQ(st, expected);
  EXPECT_EQ(lc.graph().size(), 3u);
  // Bad input is rejected with a reason, not thrown.
  KeyframeInput bad = in;
  bad.t_ns = kT0 + 100;
  bad.image = cv::Mat();
  auto r = lc.addKeyframe(bad);
  EXPECT_EQ(r.status, S::kRejected);
  EXPECT_NE(r.reason.find("image"), std::string::npos);
  bad.image = cv::Mat(480, 752, CV_8UC3);
  EXPECT_EQ(lc.addKeyframe(bad).status, S::kRejected);
  bad = in;
  bad.t_ns = kT0;  // not after the last one
  EXPECT_EQ(lc.addKeyframe(bad).status, S::kRejected);
  bad.t_ns = kT0 + 200;
  bad.T_w_b.translation().x() = std::nan("");
  EXPECT_EQ(lc.addKeyframe(bad).status, S::kRejected);
  EXPECT_EQ(lc.stats().rejected, 4);
  // A new sequence may start its stamps again.
  lc.newSequence();
  EXPECT_EQ(lc.currentSequence(), 2);
  in.t_ns = 5;
  EXPECT_NE(lc.addKeyframe(in).status, S::kRejected);
  // Without loop closure no vocabulary or image is needed.
  LoopClosureParams off;
  off.loop_closure = false;
  off.skip_first = 0;
  LoopClosure plain(nullptr, nullptr, Eigen::Isometry3d::Identity(), off);
  KeyframeInput no_image;
  no_image.t_ns = 1;
  EXPECT_EQ(plain.addKeyframe(no_image).status, S::kAdded);
  EXPECT_THROW(LoopClosure(nullptr, nullptr, Eigen::Isometry3d::Identity(), {}),
               std::invalid_argument);
}

}  // namespace
}  // namespace vins::pose_graph
