// vins_render_bench [--out PNG]: renders the default hall through the EuRoC cam0 model from a few
// viewpoints and prints seconds per frame (single thread) for 1x1, 2x2 and 3x3 supersampling and
// the Shi-Tomasi corner count of each view (quality 0.01, min distance 30 px).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vins/camera_models/pinhole_camera.h"
#include "vins/render/renderer.h"

namespace {
/// Camera at @p p_w looking along yaw @p yaw_rad (about z) tilted down by @p pitch_rad.
Eigen::Isometry3d lookPose(const Eigen::Vector3d& p_w, double yaw_rad, double pitch_rad) {
  Eigen::Matrix3d R_level;  // camera z -> world x, camera x -> world -y, camera y -> world -z
  R_level << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).matrix() *
                            R_level *
                            Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitX()).matrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = p_w;
  return T;
}
}  // namespace

int main(int argc, char** argv) {
  std::string out = "/tmp/render_sample.png";
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0) out = argv[i + 1];
  }
  cv::setNumThreads(1);
  vins::camera_models::PinholeParams cp = vins::camera_models::eurocCam0Params();
  auto camera = std::make_shared<vins::camera_models::PinholeCamera>(cp);

  auto t0 = std::chrono::steady_clock::now();
  auto scene = std::make_shared<vins::render::Scene>(vins::render::SceneParams{});
  const double t_scene =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("scene: %d surfaces, %zu boxes, %zu pillars, built in %.3f s\n",
              scene->numSurfaces(), scene->boxes().size(), scene->pillars().size(), t_scene);

  const std::vector<Eigen::Isometry3d> views = {
      lookPose({0, 0, 1.5}, 0.0, 0.1),  lookPose({0.5, 1, 1.5}, 1.2, 0.3),
      lookPose({-1, 0, 1.2}, 3.0, 0.0), lookPose({1, -1.5, 2.0}, -1.8, 0.4),
      lookPose({2.5, 2, 1.0}, 0.6, -0.2), lookPose({-2.5, -2, 2.5}, -2.4, 0.6)};
  std::printf("%-6s %-12s %-12s %s\n", "N", "cache [s]", "frame [s]", "corners per view");
  for (int n = 1; n <= 3; ++n) {
    vins::render::RendererOptions opt;
    opt.supersampling = n;
    auto tc = std::chrono::steady_clock::now();
    vins::render::Renderer renderer(scene, camera, opt);
    const double t_cache =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
    double total = 0.0;
    std::string corners;
    for (size_t i = 0; i < views.size(); ++i) {
      vins::render::FrameOptions fo;
      fo.noise_sigma = 1.5;
      fo.noise_seed = i;
      auto ts = std::chrono::steady_clock::now();
      const cv::Mat img = renderer.render(views[i], fo);
      total += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
      std::vector<cv::Point2f> pts;
      cv::goodFeaturesToTrack(img, pts, 1000, 0.01, 30);
      corners += std::to_string(pts.size()) + " ";
      if (n == 2 && i == 0) cv::imwrite(out, img);
    }
    std::printf("%-6d %-12.3f %-12.4f %s\n", n, t_cache, total / views.size(), corners.c_str());
  }
  std::printf("sample frame written to %s\n", out.c_str());
  return 0;
}
