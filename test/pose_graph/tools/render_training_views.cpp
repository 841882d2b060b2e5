// vins_pg_render_views: renders random views of the synthetic hall (EuRoC cam0 model) as PNGs,
// training material for vins_train_vocabulary.
//
//   vins_pg_render_views --out DIR [--seeds 8] [--first-seed 101] [--views 40]
//                        [--jitter-m 0] [--jitter-deg 0] [--noise-offset 0]
//
// Scene seeds first-seed .. first-seed + seeds - 1, each with its own layout and texture style
// (vins_pg_test::variedSceneParams); views at random poses in the free volume, 2x2 supersampling,
// sensor noise sigma 2 and a random gain in [0.7, 1.3]. Files: DIR/seed_<s>/view_<i>.png.
// --jitter-m / --jitter-deg move every view by that much (random direction, yaw and pitch) and
// --noise-offset changes the noise: a second set of the same places, for retrieval tests.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "pose_graph_test_helpers.h"

int main(int argc, char** argv) {
  std::string out;
  int seeds = 8, first_seed = 101, views = 40, noise_offset = 0;
  double jitter_m = 0.0, jitter_deg = 0.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--out") {
      out = argv[i + 1];
    } else if (a == "--seeds") {
      seeds = std::atoi(argv[i + 1]);
    } else if (a == "--first-seed") {
      first_seed = std::atoi(argv[i + 1]);
    } else if (a == "--views") {
      views = std::atoi(argv[i + 1]);
    } else if (a == "--jitter-m") {
      jitter_m = std::atof(argv[i + 1]);
    } else if (a == "--jitter-deg") {
      jitter_deg = std::atof(argv[i + 1]);
    } else if (a == "--noise-offset") {
      noise_offset = std::atoi(argv[i + 1]);
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (out.empty() || seeds < 1 || views < 1) {
    std::fprintf(stderr,
                 "usage: vins_pg_render_views --out DIR [--seeds 8] [--first-seed 101] "
                 "[--views 40]\n");
    return 2;
  }
  try {
    const auto camera = vins_render_test::eurocCam0();
    for (int s = first_seed; s < first_seed + seeds; ++s) {
      auto scene = std::make_shared<vins::render::Scene>(
          vins_pg_test::variedSceneParams(static_cast<uint64_t>(s)));
      vins::render::RendererOptions ro;
      ro.supersampling = 2;
      ro.parallel = true;
      const vins::render::Renderer renderer(scene, camera, ro);
      const std::filesystem::path dir = std::filesystem::path(out) / ("seed_" + std::to_string(s));
      std::filesystem::create_directories(dir);
      const auto poses = vins_pg_test::randomCameraPoses(views, static_cast<uint64_t>(s) * 31 + 7);
      vins::render::SplitMix64 rng(static_cast<uint64_t>(s) + 1000);
      vins::render::SplitMix64 jitter(static_cast<uint64_t>(s) + 5000 + noise_offset);
      for (int i = 0; i < views; ++i) {
        vins::render::FrameOptions fo;
        fo.gain = rng.uniform(0.7, 1.3);
        fo.noise_sigma = 2.0;
        fo.noise_seed = static_cast<uint64_t>(s * 1000 + i + noise_offset * 1000000);
        Eigen::Isometry3d T = poses[static_cast<size_t>(i)];
        if (jitter_m > 0.0 || jitter_deg > 0.0) {
          const Eigen::Vector3d dir =
              Eigen::Vector3d(jitter.gaussian(), jitter.gaussian(), jitter.gaussian()).normalized();
          const double deg = jitter_deg * M_PI / 180.0;
          T.translation() += jitter_m * dir;
          T.linear() = Eigen::AngleAxisd(jitter.uniform(-deg, deg), Eigen::Vector3d::UnitZ()) *
                       T.linear() *
                       Eigen::AngleAxisd(jitter.uniform(-deg, deg), Eigen::Vector3d::UnitX());
        }
        const cv::Mat img = renderer.render(T, fo);
        char name[64];
        std::snprintf(name, sizeof(name), "view_%03d.png", i);
        cv::imwrite((dir / name).string(), img);
      }
      std::printf("seed %d: %d views in %s\n", s, views, dir.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vins_pg_render_views: %s\n", e.what());
    return 1;
  }
  return 0;
}
