// The tracker on rendered image sequences with exact front-end ground truth: each new corner is
// lifted with the rendered depth to a world point, whose true projection in every later image
// (Renderer::projectPoint, with occlusion) is compared with the tracked pixel.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "render_test_helpers.h"
#include "vins/feature_tracker/feature_tracker.h"
#include "vins/render/renderer.h"
#include "vins/sim/presets.h"

namespace vt = vins::tracker;

namespace {

constexpr std::int64_t kFramePeriodNs = 50'000'000;  // 20 Hz, as EuRoC
/// An error above this (or a point that is no longer visible) counts as an outlier [px].
constexpr double kOutlierPx = 2.0;

struct RenderedSequence {
  std::vector<std::int64_t> t_ns;
  std::vector<Eigen::Isometry3d> T_w_c;
  std::vector<cv::Mat> images;
  std::vector<cv::Mat> range;  ///< CV_32FC1, distance along each pixel's centre ray
};

/// Renders @p frames images at 20 Hz of @p traj from its start in the default hall (seed 1),
/// the camera mounted as EuRoC's cam0, Gaussian noise of 1 grey level.
RenderedSequence renderSequence(const vins::render::Renderer& renderer,
                                const vins::sim::SimTrajectory& traj, int frames) {
  const Eigen::Isometry3d T_b_c = vins_render_test::eurocT_b_c();
  RenderedSequence seq;
  for (int i = 0; i < frames; ++i) {
    const std::int64_t t = traj.start_ns + i * kFramePeriodNs;
    const vins::sim::TrajectoryState s = traj.spline.evaluateNs(t);
    Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
    T_w_b.linear() = s.q_w_b.toRotationMatrix();
    T_w_b.translation() = s.p_w_b;
    const Eigen::Isometry3d T_w_c = T_w_b * T_b_c;
    vins::render::FrameOptions opt;
    opt.noise_sigma = 1.0;
    opt.noise_seed = static_cast<std::uint64_t>(i + 1);
    opt.depth_kind = vins::render::DepthKind::kRange;
    cv::Mat range;
    seq.images.push_back(renderer.render(T_w_c, opt, &range));
    seq.range.push_back(range);
    seq.t_ns.push_back(t);
    seq.T_w_c.push_back(T_w_c);
  }
  return seq;
}

/// True when the range map has a discontinuity within 2 px of (u, v): a second difference along
/// a row, a column or a diagonal above 1 % of the range (a smooth surface, even at grazing
/// incidence, stays far below). Such a corner has no unique 3-D point.
bool nearDepthEdge(const cv::Mat& range, int u, int v) {
  const float r0 = range.at<float>(v, u);
  if (!std::isfinite(r0) || r0 <= 0.0f) return true;
  const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  for (const auto& d : dirs) {
    for (int k = 1; k <= 2; ++k) {
      const int ua = u - k * d[0], va = v - k * d[1], ub = u + k * d[0], vb = v + k * d[1];
      if (ua < 0 || ub < 0 || va < 0 || vb < 0 || ua >= range.cols || ub >= range.cols ||
          va >= range.rows || vb >= range.rows) {
        return true;
      }
      const float ra = range.at<float>(va, ua), rb = range.at<float>(vb, ub);
      if (!std::isfinite(ra) || !std::isfinite(rb) || std::abs(ra + rb - 2.0f * r0) > 0.01f * r0) {
        return true;
      }
    }
  }
  return false;
}

struct Metrics {
  std::vector<double> errors;  ///< published observations (track count >= 2), inf if not visible
  int observations = 0;
  int outliers = 0;
  int edge_observations = 0;  ///< points born on a depth edge (no unique truth), not in errors
  int tracks = 0;
  double mean_track_length = 0.0;  ///< images per track (the last ones cut by the sequence end)
  double mean_published_points = 0.0;
  int ransac_rejected = 0;
  int hidden = 0;                               ///< outliers whose point is occluded or out of view
  std::map<int, std::vector<double>> by_count;  ///< errors by track count (40 = 40 or more)

  double quantile(double q) const {
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    if (e.empty()) return 0.0;
    return e[std::min(e.size() - 1, static_cast<std::size_t>(q * static_cast<double>(e.size())))];
  }
  double outlierRate() const {
    return observations > 0 ? static_cast<double>(outliers) / observations : 0.0;
  }
};

Metrics evaluate(const vins::render::Renderer& renderer, const RenderedSequence& seq,
                 const vt::TrackerParams& params) {
  const auto& camera = renderer.camera();
  vt::FeatureTracker tracker(params, std::shared_ptr<const vins::camera_models::Camera>(
                                         &camera, [](const vins::camera_models::Camera*) {}));
  struct Truth {
    Eigen::Vector3d X_w;
    bool edge = false;
  };
  std::map<std::int64_t, Truth> truth;
  std::map<std::int64_t, int> length;
  Metrics m;
  int published_frames = 0;
  for (std::size_t i = 0; i < seq.images.size(); ++i) {
    const vt::FeatureFrame f = tracker.processImage(seq.t_ns[i], seq.images[i]);
    m.ransac_rejected += tracker.lastTimings().ransac_rejected;
    int published_points = 0;
    for (const vt::FeaturePoint& p : f.points) {
      length[p.id] = p.track_count;
      if (p.track_count == 1) {
        // Corners are detected at pixel centres, where the range map is exact.
        const int u = static_cast<int>(std::lround(p.uv_px.x()));
        const int v = static_cast<int>(std::lround(p.uv_px.y()));
        const cv::Mat& r = seq.range[i];
        Truth t;
        t.edge = nearDepthEdge(r, u, v);
        const double range = r.at<float>(v, u);
        t.X_w = seq.T_w_c[i] * (camera.liftSphere(Eigen::Vector2d(u, v)) * range);
        truth[p.id] = t;
        continue;
      }
      if (!f.publish) continue;
      ++published_points;
      const Truth& t = truth.at(p.id);
      if (t.edge) {
        ++m.edge_observations;
        continue;
      }
      const vins::render::PointProjection proj = renderer.projectPoint(seq.T_w_c[i], t.X_w);
      const double err = proj.visibility == vins::render::Visibility::kVisible
                             ? (proj.px - p.uv_px).norm()
                             : std::numeric_limits<double>::infinity();
      ++m.observations;
      if (!std::isfinite(err)) ++m.hidden;
      m.by_count[std::min(p.track_count, 40)].push_back(err);
      if (!(err <= kOutlierPx)) ++m.outliers;
      m.errors.push_back(err);
    }
    if (f.publish) {
      ++published_frames;
      m.mean_published_points += published_points;
    }
  }
  m.tracks = static_cast<int>(length.size());
  for (const auto& [id, n] : length) m.mean_track_length += n;
  m.mean_track_length /= std::max(1, m.tracks);
  m.mean_published_points /= std::max(1, published_frames);
  return m;
}

void print(const char* name, const Metrics& m) {
  std::printf(
      "[ metric ] %s: %d published observations, tracking error median %.3f px, "
      "95th %.3f px, outliers (> %.0f px or hidden) %.2f %% (%d, %d hidden), %d RANSAC "
      "rejections, %d observations of depth-edge corners left out, %d tracks, mean track "
      "length %.1f images, %.1f published points per published image\n",
      name, m.observations, m.quantile(0.5), m.quantile(0.95), kOutlierPx, 100.0 * m.outlierRate(),
      m.outliers, m.hidden, m.ransac_rejected, m.edge_observations, m.tracks, m.mean_track_length,
      m.mean_published_points);
  std::printf("[ metric ]   median error by track count:");
  for (int c : {2, 5, 10, 20, 40}) {
    auto it = m.by_count.find(c);
    if (it == m.by_count.end() || it->second.empty()) continue;
    std::vector<double> v = it->second;
    std::sort(v.begin(), v.end());
    std::printf(" %s%d: %.3f px", c == 40 ? ">=" : "", c, v[v.size() / 2]);
  }
  std::printf("\n");
}

}  // namespace

// EuRoC-like motion: the real V1_01_easy ground-truth trajectory replayed in the hall (from
// 0.3 s before it first exceeds 0.3 m/s), EuRoC cam0, 2x2 supersampling, the EuRoC config.
TEST(RenderedSequence, EurocLikeMotionMeetsTheAccuracyTargets) {
  const std::string gt = std::string(VINS_SHARED_DATA_DIR) + "/euroc_gt/V1_01_easy.csv";
  if (!std::filesystem::exists(gt)) {
    GTEST_SKIP() << "the V1_01 ground truth " << gt << " (VINS_SHARED_DATA_DIR) is absent";
  }
  const vins::sim::SimTrajectory traj = vins::sim::makePreset("v101", 1, VINS_SHARED_DATA_DIR);
  auto scene = std::make_shared<vins::render::Scene>(vins::render::SceneParams{});
  vins::render::RendererOptions ropt;
  ropt.supersampling = 2;
  const vins::render::Renderer renderer(scene, vins_render_test::eurocCam0(), ropt);
  const RenderedSequence seq = renderSequence(renderer, traj, 60);

  vt::TrackerParams params;  // the EuRoC config: max_cnt 150, min_dist 30, freq 10, F 1 px
  const Metrics m = evaluate(renderer, seq, params);
  print("rendered V1_01 replay, EuRoC cam0, 60 images at 20 Hz, freq 10", m);
  EXPECT_GT(m.observations, 3000);
  EXPECT_LT(m.quantile(0.5), 0.3);
  EXPECT_LT(m.quantile(0.95), 1.0);
  EXPECT_LT(m.outlierRate(), 0.01);
  EXPECT_GT(m.mean_published_points, 120.0);

  vt::TrackerParams no_f = params;  // for comparison only
  no_f.f_threshold_px = 1e6;
  print("same without the F-test", evaluate(renderer, seq, no_f));
}

/// Median error of the published observations of tracks at least @p min_count images old [px].
double medianFromCount(const Metrics& m, int min_count) {
  std::vector<double> v;
  for (const auto& [count, errors] : m.by_count) {
    if (count >= min_count) v.insert(v.end(), errors.begin(), errors.end());
  }
  if (v.empty()) return std::numeric_limits<double>::infinity();
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Faster procedural motion ("short": peak 1.2 m/s and 1 rad/s, about twice EuRoC's easy
// sequences). Frame-to-frame KLT alone drifts with the appearance change (its error grows about
// linearly with the track age: 0.05 px after one image, 0.8 px after 40); the refinement against
// each point's first appearance (track_refinement, on by default) removes that drift.
TEST(RenderedSequence, FasterProceduralMotionMeetsTheAccuracyTargets) {
  const vins::sim::SimTrajectory traj = vins::sim::makePreset("short", 1);
  auto scene = std::make_shared<vins::render::Scene>(vins::render::SceneParams{});
  vins::render::RendererOptions ropt;
  ropt.supersampling = 2;
  const vins::render::Renderer renderer(scene, vins_render_test::eurocCam0(), ropt);
  const RenderedSequence seq = renderSequence(renderer, traj, 60);
  vt::TrackerParams params;
  ASSERT_TRUE(params.track_refinement);
  const Metrics m = evaluate(renderer, seq, params);
  print("rendered short preset, EuRoC cam0, 60 images at 20 Hz, freq 10", m);
  EXPECT_GT(m.observations, 3000);
  EXPECT_LT(m.quantile(0.5), 0.3);
  EXPECT_LT(m.quantile(0.95), 1.0);
  EXPECT_LT(m.outlierRate(), 0.01);
  EXPECT_GT(m.mean_published_points, 120.0);
  // No drift: tracks of 20 images and more are as accurate as young ones.
  EXPECT_LT(medianFromCount(m, 20), 0.15);

  vt::TrackerParams klt_only = params;  // the original's tracker
  klt_only.track_refinement = false;
  const Metrics o = evaluate(renderer, seq, klt_only);
  print("same with track_refinement 0 (frame-to-frame KLT only, as the original)", o);
  EXPECT_GT(medianFromCount(o, 20), 2.0 * medianFromCount(m, 20));
}

TEST(RenderedSequence, FisheyeModelTracksToo) {
  // A Kannala-Brandt camera, 1x1 supersampling, the faster motion: same pipeline.
  const vins::sim::SimTrajectory traj = vins::sim::makePreset("short", 1);
  auto scene = std::make_shared<vins::render::Scene>(vins::render::SceneParams{});
  vins::render::RendererOptions ropt;
  ropt.supersampling = 1;
  const vins::render::Renderer renderer(scene, vins_render_test::fisheyeCam(), ropt);
  const RenderedSequence seq = renderSequence(renderer, traj, 30);
  vt::TrackerParams params;
  const Metrics m = evaluate(renderer, seq, params);
  print("rendered short preset, Kannala-Brandt fisheye, 30 images, 1x1 supersampling", m);
  EXPECT_GT(m.observations, 800);
  EXPECT_LT(m.quantile(0.5), 0.3);
  EXPECT_LT(m.quantile(0.95), 1.0);
  EXPECT_LT(m.outlierRate(), 0.01);
}
