/// @file
/// @brief libFuzzer target `fuzz_config`: the input bytes as a YAML config file, read by every
/// reader the programs call at start-up (vins_config_check, vins_run and the three nodes), then
/// the objects the nodes build from it.
///
/// A documented error is fine: anything derived from std::exception (vins::ConfigError,
/// std::invalid_argument, cv::Exception). A crash, an abort, a hang, a sanitizer report or an
/// exception of another type (it reaches libFuzzer, which reports it) is a finding.
///
/// Nothing outside the per-process temporary folder is written: output_path and
/// pose_graph_save_path are resolved but never created, and a fisheye mask (any path the config
/// names) is not read: the tracker is built only without `fisheye`.

#include <unistd.h>

#include <Eigen/Core>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "vins/camera_models/camera.h"
#include "vins/common/config_reader.h"
#include "vins/estimator/estimator.h"
#include "vins/estimator/estimator_params.h"
#include "vins/feature_tracker/feature_tracker.h"
#include "vins/feature_tracker/image_guard.h"
#include "vins/feature_tracker/tracker_params.h"
#include "vins/pose_graph/loop_closure.h"
#include "vins/pose_graph/pose_graph_params.h"

namespace {

/// A private folder for this process (removed at exit) and the config file in it.
class TempConfig {
 public:
  TempConfig() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern =
        std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/vins_fuzz_config.XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) {
      std::perror("fuzz_config: mkdtemp");
      std::abort();
    }
    dir_ = pattern;
    path_ = dir_ + "/config.yaml";
  }
  ~TempConfig() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  TempConfig(const TempConfig&) = delete;
  TempConfig& operator=(const TempConfig&) = delete;

  const std::string& write(const uint8_t* data, size_t size) const {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out) {
      std::fprintf(stderr, "fuzz_config: cannot write %s\n", path_.c_str());
      std::abort();
    }
    return path_;
  }

 private:
  std::string dir_;
  std::string path_;
};

/// Runs @p f; a std::exception is a documented error (ignored), anything else propagates.
template <typename F>
void expectDocumented(F&& f) {
  try {
    f();
  } catch (const std::exception&) {
  }
}

/// What a node does with the camera: the image guard of its size, a few rays and projections.
void useCamera(const vins::camera_models::Camera& camera) {
  vins::tracker::ImageGuard guard(vins::tracker::ImageGuardOptions::forCamera(camera));
  const double w = camera.imageWidth(), h = camera.imageHeight();
  const Eigen::Vector2d pixels[] = {{0.0, 0.0}, {w - 1.0, h - 1.0}, {0.5 * w, 0.5 * h}};
  for (const Eigen::Vector2d& px : pixels) {
    const Eigen::Vector3d ray = camera.liftProjective(px);
    if (camera.isProjectable(ray)) {
      Eigen::Matrix<double, 2, 3> J;
      camera.spaceToPlane(ray, &J);
    }
    camera.tryLiftSphere(px);
  }
  std::ostringstream os;
  os << camera.toString();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const TempConfig temp;
  const std::string& path = temp.write(data, size);
  std::ostringstream sink;

  // vins_config_check and vins_run: one reader, every module from it.
  expectDocumented([&] {
    const vins::ConfigReader reader(path);
    expectDocumented([&] {
      const vins::camera_models::CameraPtr camera = vins::camera_models::cameraFromConfig(reader);
      useCamera(*camera);
      const auto tracker = vins::tracker::TrackerParams::fromConfig(reader);
      tracker.print(sink);
      if (!tracker.fisheye) vins::tracker::FeatureTracker built(tracker, camera);
    });
    expectDocumented([&] {
      const auto params = vins::estimator::EstimatorParams::fromConfig(reader);
      params.print(sink);
      vins::estimator::Estimator estimator(params);
    });
    expectDocumented([&] {
      auto params = vins::pose_graph::PoseGraphParams::fromConfig(reader);
      params.validate();
      params.print(sink);
      vins::pose_graph::LoopClosureParams::fromPoseGraphParams(params).validate();
      // The pose_graph node's extrinsic (optional there).
      if (reader.has("extrinsicRotation") && reader.has("extrinsicTranslation")) {
        reader.getMatrix("extrinsicRotation", 3, 3);
        reader.getMatrix("extrinsicTranslation", 3, 1);
      }
    });
  });

  // The nodes: each opens the file itself.
  expectDocumented([&] { vins::tracker::TrackerParams::fromYaml(path).print(sink); });
  expectDocumented([&] { useCamera(*vins::camera_models::cameraFromYaml(path)); });
  expectDocumented([&] { vins::estimator::EstimatorParams::fromYaml(path).print(sink); });
  expectDocumented([&] { vins::pose_graph::PoseGraphParams::fromYaml(path).print(sink); });
  return 0;
}
