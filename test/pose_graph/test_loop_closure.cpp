// The LoopClosure pipeline end to end on rendered keyframes (the synthetic hall, EuRoC cam0, the
// shipped vocabulary): keyframes with window features and 3-D points from the renderer's depth,
// VIO poses from the truth with injected 4-DOF drift. Checks that loops are found at the revisit
// and the drift is reduced, vins_result_loop.csv, the relocalization match, the skip rules, bad
// input, and a second session merged into the saved map.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <sstream>
#include <utility>

#include "pose_graph_test_helpers.h"
#include "vins/common/config_reader.h"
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

/// The estimator's keyframe for circle keyframe @p i in a VIO world moved by @p frame (drift),
/// from its rendered @p image and @p depth: Shi-Tomasi corners with a valid depth, their
/// normalized coordinates and world points; feature ids 1000 i + j.
KeyframeInput keyframeFromView(int i, const YawTranslation& frame, const cv::Mat& image,
                               const cv::Mat& depth) {
  const Eigen::Isometry3d T_w_c = cameraPose(i);
  KeyframeInput in;
  in.image = image;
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

/// The same, rendered with sensor noise (sigma 2, seed i).
KeyframeInput renderKeyframe(int i, const YawTranslation& frame) {
  render::FrameOptions fo;
  fo.noise_sigma = 2.0;
  fo.noise_seed = static_cast<uint64_t>(i);
  cv::Mat depth;
  const cv::Mat image = renderer().render(cameraPose(i), fo, &depth);
  return keyframeFromView(i, frame, image, depth);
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

/// Largest position error of the keyframes from circle keyframe @p from_circle on, before (the
/// injected VIO drift) and after the loop correction, in the frame of the oldest loop keyframe
/// (the optimization holds it at its VIO pose).
std::pair<double, double> positionErrors(const LoopClosure& lc, const std::vector<int>& circle_of,
                                         const std::vector<RelocalizationMatch>& loops,
                                         int from_circle) {
  int fixed = loops.front().match.old_index;
  for (const RelocalizationMatch& m : loops) fixed = std::min(fixed, m.match.old_index);
  const YawTranslation map_frame = driftAt(circle_of[fixed]);
  double before = 0.0, after = 0.0;
  for (int k = 0; k < static_cast<int>(circle_of.size()); ++k) {
    const int i = circle_of[k];
    if (i < from_circle) continue;
    const Eigen::Vector3d truth = (map_frame * bodyPose(i)).translation();
    before = std::max(before, ((driftAt(i) * bodyPose(i)).translation() - truth).norm());
    after = std::max(after, (lc.graph().keyframe(k).T_w_b.translation() - truth).norm());
  }
  return {before, after};
}

std::string fileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The node's vins_result_loop.csv after every keyframe and optimization: appended while no stored
// pose changes, rewritten after an optimization or merge, and always the bytes writeResultCsv()
// would write.
TEST(LoopClosure, ResultCsvUpdatesAppendUntilPosesChange) {
  const fs::path dir = vins_test::uniqueTempPath("vins_result_update");
  fs::create_directories(dir);
  const std::string live = (dir / "vins_result_loop.csv").string();
  const std::string full = (dir / "full.csv").string();
  LoopClosure lc = makePipeline();
  int appends = 0, rewrites = 0, optimizations = 0;
  auto check = [&](const char* when, int i) {
    (lc.updateResultCsv(live) ? rewrites : appends)++;
    lc.writeResultCsv(full);
    ASSERT_EQ(fileBytes(live), fileBytes(full)) << when << " keyframe " << i;
  };
  check("start", -1);  // an empty graph: an empty file
  for (int i = 0; i < 82; ++i) {
    const uint64_t revision = lc.graph().posesRevision();
    const LoopClosure::AddResult r = lc.addKeyframe(renderKeyframe(i, driftAt(i)));
    const bool moved = lc.graph().posesRevision() != revision;  // the first loop may merge
    const int before = rewrites;
    check("added", i);
    EXPECT_EQ(rewrites - before, moved ? 1 : 0) << i;
    if (r.loop) {
      ASSERT_TRUE(lc.optimize().usable);
      ++optimizations;
      const int before_opt = rewrites;
      check("optimized", i);
      EXPECT_EQ(rewrites - before_opt, 1) << i;
    }
  }
  std::printf("%d appends, %d rewrites (%d optimizations)\n", appends, rewrites, optimizations);
  EXPECT_GE(optimizations, 4);
  EXPECT_GE(appends, 60);
  // Another path starts with a rewrite; an unwritable one throws.
  EXPECT_TRUE(lc.updateResultCsv(full));
  EXPECT_FALSE(lc.updateResultCsv(full));  // nothing new
  EXPECT_THROW(lc.updateResultCsv((dir / "missing" / "x.csv").string()), std::runtime_error);
  fs::remove_all(dir);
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

  const auto [before, after] = positionErrors(lc, s.circle_of, s.loops, kPerTurn + 4);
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
  // The database as session 1 left it: its held keyframes, the dropped ones as vertices only.
  ASSERT_GT(first.lc->stats().dropped, 0);
  EXPECT_EQ(lc.detector()->numKeyframes(), static_cast<size_t>(first.lc->stats().held));
  EXPECT_EQ(lc.stats().held, first.lc->stats().held);
  EXPECT_EQ(lc.stats().dropped, first.lc->stats().dropped);
  for (const auto& [index, kf] : first.lc->graph().keyframes()) {
    EXPECT_EQ(lc.isHeld(index), first.lc->isHeld(index)) << index;
  }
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
      EXPECT_TRUE(lc.isHeld(r.loop->match.old_index));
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

/// The same circle keyframe @p i as renderKeyframe(), from a cache of one turn's noise-free
/// images and depths (circle keyframe i and i + kPerTurn are the same view): sensor noise of its
/// own (sigma 2, seed i) on top, then the window corners and their points. For sessions that go
/// round many times.
KeyframeInput revisitKeyframe(int i, const YawTranslation& frame) {
  struct View {
    cv::Mat image, depth;
  };
  static std::map<int, View> cache;
  const int place = i % kPerTurn;
  auto it = cache.find(place);
  if (it == cache.end()) {
    View v;
    v.image = renderer().render(cameraPose(place), render::FrameOptions{}, &v.depth);
    it = cache.emplace(place, v).first;
  }
  cv::Mat noise(it->second.image.size(), CV_32F);
  cv::RNG rng(static_cast<uint64_t>(i) + 1);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.0);
  cv::Mat image;
  it->second.image.convertTo(image, CV_32F);
  image += noise;
  image.convertTo(image, CV_8U);  // rounds and saturates
  return keyframeFromView(i, frame, image, it->second.depth);
}

/// kLaps turns of the circle with the drift of driftAt(), optimized after every loop, with the
/// default database downsampling (0.3 m, 15 deg; the circle's keyframes are 0.126 m and 6 deg
/// apart). Built once, shared by the tests below.
constexpr int kLaps = 4;
struct LapSession {
  std::unique_ptr<LoopClosure> lc;
  std::vector<int> circle_of;              ///< graph index -> circle keyframe
  std::vector<RelocalizationMatch> loops;  ///< every verified loop, in order
  std::vector<int64_t> held_after_lap;     ///< stats().held at the end of each turn
};
const LapSession& lapSession() {
  static const LapSession s = [] {
    LapSession out;
    out.lc = std::make_unique<LoopClosure>(makePipeline());
    for (int i = 0; i < kLaps * kPerTurn; ++i) {
      const LoopClosure::AddResult r = out.lc->addKeyframe(revisitKeyframe(i, driftAt(i)));
      if (r.status == LoopClosure::Status::kAdded) out.circle_of.push_back(i);
      if (r.loop) {
        out.loops.push_back(*r.loop);
        out.lc->optimize();
      }
      if ((i + 1) % kPerTurn == 0) out.held_after_lap.push_back(out.lc->stats().held);
    }
    return out;
  }();
  return s;
}

TEST(LoopClosure, RevisitedPlacesKeepTheDatabaseBounded) {
  const LapSession& s = lapSession();
  const LoopClosure& lc = *s.lc;
  const LoopClosure::Stats& st = lc.stats();
  std::printf("%d laps: %lld keyframes, %lld held (after each lap:", kLaps,
              static_cast<long long>(st.added), static_cast<long long>(st.held));
  for (int64_t h : s.held_after_lap) std::printf(" %lld", static_cast<long long>(h));
  std::printf("), %lld dropped, %zu loops, %zu bytes held\n", static_cast<long long>(st.dropped),
              s.loops.size(), lc.detectionMemoryBytes());
  ASSERT_EQ(st.added, kLaps * kPerTurn - 10);
  EXPECT_EQ(st.held + st.dropped, st.added);
  EXPECT_EQ(lc.detector()->numKeyframes(), static_cast<size_t>(st.held));
  EXPECT_EQ(static_cast<int64_t>(lc.detector()->database().size()), st.held);
  // One turn holds about every third keyframe (a turn is 60); without the downsampling all 230
  // keyframes would be held, and each further turn would add 60.
  EXPECT_LE(s.held_after_lap[0], 25);
  EXPECT_LE(st.held, 35);
  // The turns after the second add (almost) nothing: the places are known by then.
  EXPECT_LE(s.held_after_lap[kLaps - 1] - s.held_after_lap[1], 2);
  // What is held is what matters for memory: every dropped keyframe's points are gone.
  for (const auto& [index, kf] : lc.graph().keyframes()) {
    EXPECT_EQ(lc.detector()->database().entryOf(index).has_value(), lc.isHeld(index)) << index;
  }
}

TEST(LoopClosure, LoopsAreFoundAgainstTheHeldKeyframes) {
  const LapSession& s = lapSession();
  const LoopClosure& lc = *s.lc;
  std::vector<int> loops_per_lap(kLaps, 0);
  for (const RelocalizationMatch& m : s.loops) {
    const int cq = s.circle_of[m.match.query_index], co = s.circle_of[m.match.old_index];
    ++loops_per_lap[cq / kPerTurn];
    EXPECT_TRUE(lc.isHeld(m.match.old_index)) << "loop " << cq << " -> " << co;
    EXPECT_GE(cq - co, kPerTurn - 4) << "a loop before the revisit";
    // The relative pose of every loop against the truth (the same place, a lap apart).
    const Eigen::Isometry3d truth = bodyPose(co).inverse() * bodyPose(cq);
    EXPECT_LT(Eigen::AngleAxisd(truth.linear().transpose() * m.match.T_old_query.linear()).angle(),
              M_PI / 180.0)
        << cq << " -> " << co;
    EXPECT_LT((truth.translation() - m.match.T_old_query.translation()).norm(), 0.05)
        << cq << " -> " << co;
  }
  std::printf("loops per lap:");
  for (int n : loops_per_lap) std::printf(" %d", n);
  std::printf("\n");
  EXPECT_EQ(loops_per_lap[0], 0);
  for (int lap = 1; lap < kLaps; ++lap) EXPECT_GE(loops_per_lap[lap], kPerTurn / 3) << lap;
  // And they still correct the drift: the last turn against the injected VIO drift.
  const auto [before, after] = positionErrors(lc, s.circle_of, s.loops, (kLaps - 1) * kPerTurn);
  std::printf("last lap position error %.3f m (VIO) -> %.3f m (corrected)\n", before, after);
  EXPECT_GT(before, 0.5);
  EXPECT_LT(after, 0.2 * before);
}

TEST(LoopClosure, MapWithDroppedKeyframesSavesAndLoads) {
  const LapSession& s = lapSession();
  const LoopClosure& first = *s.lc;
  const fs::path dir = vins_test::uniqueTempPath("vins_loop_closure_dropped");
  const fs::path dir2 = vins_test::uniqueTempPath("vins_loop_closure_dropped_again");
  fs::remove_all(dir);
  fs::remove_all(dir2);
  first.save(dir.string());
  // Every keyframe is in the map; a dropped one as a vertex (pose, loop edge) without points.
  const std::vector<MapKeyframe> saved = loadMap(dir.string());
  ASSERT_EQ(saved.size(), first.graph().size());
  int64_t with_points = 0, loops = 0;
  for (const MapKeyframe& m : saved) {
    const bool held = first.isHeld(m.pose.index);
    EXPECT_EQ(m.features.numWindow() + m.features.numFast() > 0, held) << m.pose.index;
    EXPECT_EQ(m.window_points_w.empty(), !held) << m.pose.index;
    with_points += held ? 1 : 0;
    loops += m.pose.loop ? 1 : 0;
  }
  EXPECT_EQ(with_points, first.stats().held);
  EXPECT_EQ(loops, first.graph().numLoops());
  // Loaded: the same keyframes held, the same vertices and loops, and it saves the same files.
  LoopClosureParams p;
  p.skip_first = 0;
  LoopClosure lc = makePipeline(p);
  ASSERT_EQ(lc.load(dir.string()), saved.size());
  EXPECT_EQ(lc.stats().held, first.stats().held);
  EXPECT_EQ(lc.stats().dropped, first.stats().dropped);
  EXPECT_EQ(lc.graph().numLoops(), first.graph().numLoops());
  EXPECT_EQ(lc.detectionMemoryBytes() > 0, true);
  // Saved again: the same features file byte for byte, the same index but for the sequence
  // column (a loaded map is sequence 0).
  lc.save(dir2.string());
  auto bytes = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_TRUE(bytes(mapFeaturesPath(dir.string())) == bytes(mapFeaturesPath(dir2.string())));
  const std::vector<MapKeyframe> again = loadMap(dir2.string());
  ASSERT_EQ(again.size(), saved.size());
  for (size_t k = 0; k < saved.size(); ++k) {
    const PoseGraphKeyframe &a = saved[k].pose, &b = again[k].pose;
    EXPECT_EQ(b.sequence, 0);
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.t_ns, b.t_ns);
    EXPECT_TRUE(a.T_w_b.isApprox(b.T_w_b, 1e-15)) << a.index;
    EXPECT_TRUE(a.T_w_b_vio.isApprox(b.T_w_b_vio, 1e-15)) << a.index;
    ASSERT_EQ(a.loop.has_value(), b.loop.has_value()) << a.index;
    if (a.loop) {
      EXPECT_EQ(a.loop->old_index, b.loop->old_index);
    }
  }
  // A live session revisiting the map holds nothing new once merged: its places are known.
  const YawTranslation frame2{-30.0, Eigen::Vector3d(-1.0, 0.5, 0.2)};
  int loops2 = 0;
  for (int i = 10; i < 10 + kPerTurn; ++i) {
    const LoopClosure::AddResult r = lc.addKeyframe(revisitKeyframe(i, frame2));
    ASSERT_EQ(r.status, LoopClosure::Status::kAdded) << r.reason;
    if (r.loop) {
      ++loops2;
      EXPECT_TRUE(lc.isHeld(r.loop->match.old_index));
      EXPECT_LT(r.loop->match.old_index, static_cast<int>(saved.size()));
      lc.optimize();
    }
  }
  const int64_t new_held = lc.stats().held - first.stats().held;
  std::printf("live lap over the loaded map: %d loops, %lld of %d keyframes held\n", loops2,
              static_cast<long long>(new_held), kPerTurn);
  EXPECT_GT(loops2, kPerTurn / 3);
  EXPECT_TRUE(lc.graph().connected(0, 1));
  EXPECT_LE(new_held, 3);  // before the first loop merges it the session is in its own frame
  fs::remove_all(dir);
  fs::remove_all(dir2);
}

TEST(LoopClosure, DatabaseDownsamplingByDistanceAndAngle) {
  // Keyframes without texture (nothing to describe, so no loops): the rule alone, by pose.
  LoopClosureParams p;
  p.skip_first = 0;
  ASSERT_DOUBLE_EQ(p.database_min_dis_m, 0.3);
  ASSERT_DOUBLE_EQ(p.database_min_angle_deg, 15.0);
  LoopClosureParams off = p;
  off.database_min_dis_m = 0.0;
  LoopClosure lc = makePipeline(p), all = makePipeline(off);
  KeyframeInput in;
  in.image = cv::Mat(480, 752, CV_8UC1, cv::Scalar(128));
  int64_t t = kT0;
  auto add = [&](const Eigen::Vector3d& pos, double yaw_deg) {
    in.t_ns = ++t;
    in.T_w_b = Eigen::Isometry3d::Identity();
    in.T_w_b.linear() = yawRotation(yaw_deg);
    in.T_w_b.translation() = pos;
    ASSERT_EQ(lc.addKeyframe(in).status, LoopClosure::Status::kAdded);
    ASSERT_EQ(all.addKeyframe(in).status, LoopClosure::Status::kAdded);
  };
  // Six passes back and forth along 2.03 m in 0.07 m steps: the first pass holds 0, 0.35, ...,
  // 1.75 m (each the first at 0.3 m or more from those held); later passes hold nothing.
  std::vector<int64_t> held_after_pass;
  for (int pass = 0; pass < 6; ++pass) {
    for (int k = 0; k <= 29; ++k) add(Eigen::Vector3d(0.07 * (pass % 2 ? 29 - k : k), 0, 1), 0.0);
    held_after_pass.push_back(lc.stats().held);
  }
  EXPECT_EQ(held_after_pass.front(), 6);
  EXPECT_EQ(held_after_pass.back(), 6);
  EXPECT_EQ(all.stats().held, 180);
  EXPECT_EQ(lc.stats().dropped, 174);
  // Turning on the spot, 6 deg per keyframe, three times round: the first turn holds 18, 36, ...
  // 342 deg (yaw 0 is held there already, by the line's first keyframe); the next turns nothing.
  const int64_t before_turns = lc.stats().held;
  for (int k = 1; k <= 3 * 60; ++k) {
    add(Eigen::Vector3d(0, 0, 1), 6.0 * k);
    if (k == 60) {
      EXPECT_EQ(lc.stats().held - before_turns, 19);
    }
  }
  EXPECT_EQ(lc.stats().held - before_turns, 19);
  // A new sequence has its own frame until a loop merges it: its places are held again.
  lc.newSequence();
  all.newSequence();
  const int64_t before_new = lc.stats().held;
  for (int k = 0; k <= 29; ++k) add(Eigen::Vector3d(0.07 * k, 0, 1), 0.0);
  EXPECT_EQ(lc.stats().held - before_new, 6);
  EXPECT_EQ(lc.stats().held + lc.stats().dropped, static_cast<int64_t>(lc.graph().size()));
  // Negative thresholds are refused.
  LoopClosureParams bad = p;
  bad.database_min_dis_m = -0.1;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = p;
  bad.database_min_angle_deg = 200.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(LoopClosure, DatabaseKeysFromTheConfig) {
  const fs::path dir = vins_test::uniqueTempPath("vins_pg_params");
  fs::create_directories(dir);
  auto write = [&](const std::string& extra) {
    std::ofstream(dir / "config.yaml")
        << "%YAML:1.0\nimage_topic: \"/cam0/image_raw\"\noutput_path: \"out/\"\n"
           "loop_closure: 1\nload_previous_pose_graph: 0\nfast_relocalization: 0\n"
           "pose_graph_save_path: \"pg/\"\nsave_image: 0\nvisualize_camera_size: 0.4\n"
        << extra;
    return (dir / "config.yaml").string();
  };
  // Optional: absent, the defaults.
  const PoseGraphParams d = PoseGraphParams::fromYaml(write(""));
  EXPECT_DOUBLE_EQ(d.database_min_dis_m, LoopClosureParams{}.database_min_dis_m);
  EXPECT_DOUBLE_EQ(d.database_min_angle_deg, LoopClosureParams{}.database_min_angle_deg);
  const LoopClosureParams lp = LoopClosureParams::fromPoseGraphParams(
      PoseGraphParams::fromYaml(write("database_min_dis: 0.5\ndatabase_min_angle: 20\n")));
  EXPECT_DOUBLE_EQ(lp.database_min_dis_m, 0.5);
  EXPECT_DOUBLE_EQ(lp.database_min_angle_deg, 20.0);
  EXPECT_EQ(d.pose_graph_window, LoopClosureParams{}.optimizer.optimization_window);
  EXPECT_EQ(LoopClosureParams::fromPoseGraphParams(d).optimizer.optimization_window,
            d.pose_graph_window);
  EXPECT_EQ(LoopClosureParams::fromPoseGraphParams(
                PoseGraphParams::fromYaml(write("pose_graph_window: 0\n")))
                .optimizer.optimization_window,
            0);
  try {
    PoseGraphParams::fromYaml(write("pose_graph_window: -1\n"));
    ADD_FAILURE() << "a negative window was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pose_graph_window"), std::string::npos) << e.what();
  }
  try {
    PoseGraphParams::fromYaml(write("database_min_angle: -5\n"));
    ADD_FAILURE() << "a negative angle was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("database_min_angle"), std::string::npos) << e.what();
  }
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
