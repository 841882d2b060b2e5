// vins_tracker_bench [--images CAM_DIR] [--config YAML] [--passes N] [--shift PX]
//
// Per-frame wall time of the front-end steps on one core (cv::setNumThreads(1)), median and 95th
// percentile, on the real EuRoC cam0 images (752x480) with max_cnt 150 and every image published
// (freq 0), so that RANSAC, mask and detection run on every frame. CAM_DIR is an ASL camera folder
// (data.csv + data/); default: the shared EuRoC snippet. The snippet is nearly static, so
// --shift PX (default 4) also runs a second pass set in which image i is translated sideways by
// PX px per image (a triangle wave of +-120 px, reflected border), so that points leave the image
// and detection runs for real on most frames.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/common/sample_stats.h"
#include "vins/feature_tracker/feature_tracker.h"
#include "vins/feature_tracker/lk_flow.h"
#include "vins/feature_tracker/patch_refiner.h"
#include "vins/feature_tracker/shi_tomasi.h"
#include "vins/feature_tracker/tracker_steps.h"

namespace {

std::vector<std::pair<std::int64_t, std::string>> readCsv(const std::string& cam_dir) {
  std::vector<std::pair<std::int64_t, std::string>> out;
  std::ifstream in(cam_dir + "/data.csv");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t comma = line.find(',');
    if (comma == std::string::npos) continue;
    std::string name = line.substr(comma + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    out.emplace_back(std::stoll(line.substr(0, comma)), cam_dir + "/data/" + name);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cam_dir = std::string(VINS_SHARED_DATA_DIR) + "/euroc_micro_v1_01/mav0/cam0";
  std::string config = std::string(VINS_SOURCE_DIR) + "/config/euroc/euroc_config.yaml";
  int passes = 5;
  double shift_px = 4.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--images") == 0) {
      cam_dir = argv[i + 1];
    } else if (std::strcmp(argv[i], "--config") == 0) {
      config = argv[i + 1];
    } else if (std::strcmp(argv[i], "--shift") == 0) {
      shift_px = std::atof(argv[i + 1]);
    } else if (std::strcmp(argv[i], "--passes") == 0) {
      passes = std::max(1, std::atoi(argv[i + 1]));
    } else {
      std::cerr << "unknown option " << argv[i] << "\n";
      return 2;
    }
  }
  cv::setNumThreads(1);
  const auto list = readCsv(cam_dir);
  if (list.empty()) {
    std::cerr << "no images in " << cam_dir << "/data.csv\n";
    return 1;
  }
  std::vector<cv::Mat> images;
  for (const auto& [t, path] : list) {
    images.push_back(cv::imread(path, cv::IMREAD_GRAYSCALE));
    if (images.back().empty()) {
      std::cerr << "cannot read " << path << "\n";
      return 1;
    }
  }
  vins::tracker::TrackerParams params;
  vins::camera_models::CameraPtr camera;
  try {
    params = vins::tracker::TrackerParams::fromYaml(config);
    camera = vins::camera_models::cameraFromYaml(config);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  params.freq_hz = 0.0;  // every image published: RANSAC, mask and detection on every frame

  std::printf(
      "vins_tracker_bench: %zu images %dx%d x %d passes, max_cnt %d, min_dist %d, "
      "equalize %d, klt %dx%d / %d levels, track_refinement %d, every image published, "
      "1 thread\n",
      images.size(), images[0].cols, images[0].rows, passes, params.max_cnt, params.min_dist_px,
      params.equalize ? 1 : 0, params.klt_window_px, params.klt_window_px,
      params.klt_pyramid_levels, params.track_refinement ? 1 : 0);
  auto bench = [&](const std::vector<cv::Mat>& imgs, const char* title) {
    std::vector<double> eq, trk, ref, lift, ransac, det, det_needed, total, npts, ndet, nre, scored;
    for (int pass = 0; pass < passes; ++pass) {
      vins::tracker::FeatureTracker tracker(params, camera);
      for (std::size_t i = 0; i < imgs.size(); ++i) {
        tracker.processImage(list[i].first, imgs[i]);
        if (i == 0) continue;  // first image: detection only
        const vins::tracker::TrackerTimings& t = tracker.lastTimings();
        eq.push_back(t.equalize_ms);
        trk.push_back(t.tracking_ms);
        ref.push_back(t.refine_ms);
        nre.push_back(static_cast<double>(t.reanchored));
        lift.push_back(t.lifting_ms);
        ransac.push_back(t.ransac_ms);
        det.push_back(t.detection_ms);
        if (t.detected > 0) det_needed.push_back(t.detection_ms);
        if (t.full_step) scored.push_back(t.scored_fraction);
        total.push_back(t.total_ms);
        npts.push_back(static_cast<double>(t.tracked));
        ndet.push_back(static_cast<double>(t.detected));
      }
    }
    std::printf(
        "\n%s: %.1f points tracked, %.1f detected and %.2f re-anchored per frame, detection "
        "ran on %zu of %zu frames, scoring %.0f %% of the image\n",
        title, vins::sampleStats(npts).mean, vins::sampleStats(ndet).mean,
        vins::sampleStats(nre).mean, det_needed.size(), det.size(),
        100.0 * vins::sampleStats(scored).mean);
    std::printf("%-34s %10s %10s %10s\n", "step [ms per frame]", "median", "p95", "mean");
    const std::pair<const char*, std::vector<double>*> rows[] = {
        {"CLAHE", &eq},
        {"tracking (pyramid + LK)", &trk},
        {"refinement (track_refinement)", &ref},
        {"undistortion", &lift},
        {"RANSAC (F-test)", &ransac},
        {"detection (mask + Shi-Tomasi)", &det},
        {"  on frames that detected", &det_needed},
        {"total", &total}};
    for (const auto& [name, v] : rows) {
      const vins::SampleStats s = vins::sampleStats(*v);
      std::printf("%-34s %10.3f %10.3f %10.3f\n", name, s.median, s.p95, s.mean);
    }
  };
  bench(images, "real EuRoC images (nearly static)");

  // Shi-Tomasi alone, on each image with the detection mask the tracker's points make, the two
  // detectors alternating on the same input (the host's speed drifts; taking the fastest of 3
  // runs each, side by side, keeps the ratio honest).
  {
    vins::tracker::FeatureTracker tracker(params, camera);
    vins::tracker::ShiTomasiDetector ours;
    std::vector<double> t_cv, t_ours, frac;
    std::size_t differing = 0;
    for (std::size_t i = 0; i < images.size(); ++i) {
      const vins::tracker::FeatureFrame f = tracker.processImage(list[i].first, images[i]);
      std::vector<vins::tracker::MaskCandidate> cand;
      for (const auto& p : f.points) {
        cand.push_back({p.id, p.track_count,
                        cv::Point2f(static_cast<float>(p.uv_px.x()),
                                    static_cast<float>(p.uv_px.y()))});
      }
      cv::Mat mask;
      vins::tracker::selectWithMask(cand, cv::Mat(), images[i].size(), params.min_dist_px, &mask);
      const cv::Mat& img = tracker.lastImage();
      const int wanted = std::max(1, params.max_cnt - static_cast<int>(cand.size()));
      double best_cv = 1e30, best_ours = 1e30;
      std::vector<cv::Point2f> a, b;
      for (int rep = 0; rep < 3; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        cv::goodFeaturesToTrack(img, a, wanted, 0.01, params.min_dist_px, mask, 3, false);
        auto t1 = std::chrono::steady_clock::now();
        b = ours.detect(img, mask, wanted, params.min_dist_px);
        auto t2 = std::chrono::steady_clock::now();
        best_cv = std::min(best_cv, std::chrono::duration<double, std::milli>(t1 - t0).count());
        best_ours = std::min(best_ours, std::chrono::duration<double, std::milli>(t2 - t1).count());
      }
      if (a != b) ++differing;
      t_cv.push_back(best_cv);
      t_ours.push_back(best_ours);
      frac.push_back(ours.lastScoredFraction());
    }
    std::printf(
        "\nShi-Tomasi alone on the tracker's detection masks (%zu images, %.0f %% of the image "
        "scored, %zu with other corners)\n",
        images.size(), 100.0 * vins::sampleStats(frac).mean, differing);
    std::printf("%-34s %10s %10s %10s\n", "detector [ms per image]", "median", "p95", "mean");
    for (const auto& [name, v] : {std::pair<const char*, std::vector<double>*>{
                                      "cv::goodFeaturesToTrack", &t_cv},
                                  {"ShiTomasiDetector", &t_ours}}) {
      const vins::SampleStats st = vins::sampleStats(*v);
      std::printf("%-34s %10.3f %10.3f %10.3f\n", name, st.median, st.p95, st.mean);
    }
  }
  // CLAHE alone: cv::CLAHE (created once, as the fastest use of it) against vins::tracker::Clahe,
  // alternating on the same image, fastest of 3 each.
  {
    cv::Ptr<cv::CLAHE> cv_clahe = cv::createCLAHE(vins::tracker::kClaheClipLimit,
                                                  cv::Size(vins::tracker::kClaheTiles,
                                                           vins::tracker::kClaheTiles));
    vins::tracker::Clahe ours(vins::tracker::kClaheClipLimit, vins::tracker::kClaheTiles,
                              vins::tracker::kClaheTiles);
    std::vector<double> t_cv, t_ours;
    std::size_t differing = 0;
    cv::Mat a, b;
    for (const cv::Mat& img : images) {
      double best_cv = 1e30, best_ours = 1e30;
      for (int rep = 0; rep < 3; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        cv_clahe->apply(img, a);
        auto t1 = std::chrono::steady_clock::now();
        ours.apply(img, &b);
        auto t2 = std::chrono::steady_clock::now();
        best_cv = std::min(best_cv, std::chrono::duration<double, std::milli>(t1 - t0).count());
        best_ours = std::min(best_ours, std::chrono::duration<double, std::milli>(t2 - t1).count());
      }
      if (cv::norm(a, b, cv::NORM_INF) != 0.0) ++differing;
      t_cv.push_back(best_cv);
      t_ours.push_back(best_ours);
    }
    std::printf("\nCLAHE alone (clip 3, 8 x 8 tiles; %zu images, %zu with other bytes)\n",
                images.size(), differing);
    std::printf("%-34s %10s %10s %10s\n", "CLAHE [ms per image]", "median", "p95", "mean");
    for (const auto& [name, v] : {std::pair<const char*, std::vector<double>*>{"cv::CLAHE", &t_cv},
                                  {"vins::tracker::Clahe", &t_ours}}) {
      const vins::SampleStats st = vins::sampleStats(*v);
      std::printf("%-34s %10.3f %10.3f %10.3f\n", name, st.median, st.p95, st.mean);
    }
  }
  // track_refinement's sampling loop alone: one template per image at its centre, sampled under
  // a mild affine warp (1 % scale, 1 degree), fastest of 3 runs of 200 passes each.
  {
    std::vector<double> t_sampling;
    vins::tracker::AffineWarp warp;
    warp.A << 1.01, -0.017, 0.017, 1.01;
    for (const cv::Mat& img : images) {
      const cv::Point2f centre(img.cols * 0.5f + 0.3f, img.rows * 0.5f + 0.6f);
      const std::optional<vins::tracker::PatchTemplate> tpl =
          vins::tracker::makePatchTemplate(img, centre, params.klt_window_px / 2);
      if (!tpl) continue;
      warp.t_px = Eigen::Vector2d(centre.x + 0.4, centre.y - 0.2);
      const vins::tracker::PatchSampleInput in = vins::tracker::patchSampleInput(img, *tpl, warp);
      vins::tracker::PatchSampleSums a;
      double best = 1e30;
      for (int rep = 0; rep < 3; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        for (int k = 0; k < 200; ++k) vins::tracker::samplePatch(in, &a);
        auto t1 = std::chrono::steady_clock::now();
        best = std::min(best, std::chrono::duration<double, std::micro>(t1 - t0).count() / 200);
      }
      t_sampling.push_back(best);
    }
    std::printf("\ntrack_refinement's sampling loop alone (%d x %d patch, %zu images)\n",
                params.klt_window_px / 2 * 2 + 1, params.klt_window_px / 2 * 2 + 1,
                t_sampling.size());
    std::printf("%-34s %10s %10s %10s\n", "sampling [us per pass]", "median", "p95", "mean");
    if (!t_sampling.empty()) {
      const vins::SampleStats st = vins::sampleStats(t_sampling);
      std::printf("%-34s %10.3f %10.3f %10.3f\n", "samplePatch", st.median, st.p95, st.mean);
    }
  }
  // The pyramidal LK alone: each image's 150 corners tracked into the same image moved by
  // (3.3, -1.6) px, on kept pyramids, by cv::calcOpticalFlowPyrLK and by lk_flow.h's two
  // variants; fastest of 3 runs each.
  {
    std::vector<double> t_cv, t_portable, t_best, diff;
    std::size_t status_differs = 0, points = 0;
    const cv::Size win(params.klt_window_px, params.klt_window_px);
    for (const cv::Mat& img : images) {
      const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 3.3, 0, 1, -1.6);
      cv::Mat moved;
      cv::warpAffine(img, moved, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
      std::vector<cv::Mat> pa, pb;
      cv::buildOpticalFlowPyramid(img, pa, win, params.klt_pyramid_levels, false);
      cv::buildOpticalFlowPyramid(moved, pb, win, params.klt_pyramid_levels, false);
      const std::vector<cv::Point2f> pts =
          vins::tracker::detectCorners(img, cv::Mat(), params.max_cnt, params.min_dist_px, {});
      std::vector<cv::Point2f> out_cv, out_p, out_b;
      std::vector<std::uint8_t> s_cv, s_p, s_b;
      std::vector<float> err;
      vins::tracker::LkFlowOptions lk;
      lk.window_px = params.klt_window_px;
      lk.max_level = params.klt_pyramid_levels;
      vins::tracker::LkFlowOptions lk_portable = lk;
      lk_portable.force_portable = true;
      double best[3] = {1e30, 1e30, 1e30};
      for (int rep = 0; rep < 3; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        cv::calcOpticalFlowPyrLK(pa, pb, pts, out_cv, s_cv, err, win, params.klt_pyramid_levels);
        auto t1 = std::chrono::steady_clock::now();
        vins::tracker::trackPyramidalLk(pa, pb, pts, &out_p, &s_p, lk_portable);
        auto t2 = std::chrono::steady_clock::now();
        vins::tracker::trackPyramidalLk(pa, pb, pts, &out_b, &s_b, lk);
        auto t3 = std::chrono::steady_clock::now();
        best[0] = std::min(best[0], std::chrono::duration<double, std::milli>(t1 - t0).count());
        best[1] = std::min(best[1], std::chrono::duration<double, std::milli>(t2 - t1).count());
        best[2] = std::min(best[2], std::chrono::duration<double, std::milli>(t3 - t2).count());
      }
      t_cv.push_back(best[0]);
      t_portable.push_back(best[1]);
      t_best.push_back(best[2]);
      for (std::size_t i = 0; i < pts.size(); ++i) {
        ++points;
        status_differs += s_cv[i] != s_b[i] || s_p[i] != s_b[i];
        if (s_cv[i] && s_b[i]) {
          diff.push_back(std::hypot(out_cv[i].x - out_b[i].x, out_cv[i].y - out_b[i].y));
        }
      }
    }
    std::sort(diff.begin(), diff.end());
    std::printf("\npyramidal LK alone (%zu images, %zu points moved by (3.3, -1.6) px, %d levels; "
                "status differs on %zu; |ours - OpenCV| median %.4f, max %.4f px; this CPU: %s)\n",
                images.size(), points, params.klt_pyramid_levels, status_differs,
                diff.empty() ? 0.0 : diff[diff.size() / 2], diff.empty() ? 0.0 : diff.back(),
                vins::tracker::lkFlowVariant());
    std::printf("%-34s %10s %10s %10s\n", "LK [ms per image]", "median", "p95", "mean");
    for (const auto& [name, v] : {std::pair<const char*, std::vector<double>*>{
                                      "cv::calcOpticalFlowPyrLK", &t_cv},
                                  {"lk_flow portable", &t_portable},
                                  {"lk_flow (this CPU's variant)", &t_best}}) {
      const vins::SampleStats st = vins::sampleStats(*v);
      std::printf("%-34s %10.3f %10.3f %10.3f\n", name, st.median, st.p95, st.mean);
    }
  }
  if (shift_px > 0.0) {
    std::vector<cv::Mat> moved;
    const double amplitude = 120.0;
    for (std::size_t i = 0; i < images.size(); ++i) {
      // Triangle wave: 0 -> +A -> -A -> ..., |slope| = shift_px per image.
      const double period = 4.0 * amplitude / shift_px;
      const double phase = std::fmod(static_cast<double>(i), period) / period;
      const double dx = amplitude * (phase < 0.25   ? 4.0 * phase
                                     : phase < 0.75 ? 2.0 - 4.0 * phase
                                                    : 4.0 * phase - 4.0);
      const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, 0);
      cv::Mat out;
      cv::warpAffine(images[i], out, M, images[i].size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
      moved.push_back(out);
    }
    char title[96];
    std::snprintf(title, sizeof(title), "the same images sliding %.1f px per image", shift_px);
    bench(moved, title);
  }
  return 0;
}
