/// @file
/// @brief `vins_config_check <config.yaml>`: reads a VINS-Mono style config the way every vins
/// node will, prints each module's parameters and the camera, and exits non-zero with one clear
/// message naming the file and the key when something is missing, malformed or out of range.

#include <iostream>
#include <string>
#include <vector>

#include "vins/camera_models/camera.h"
#include "vins/common/config_reader.h"
#include "vins/estimator/estimator_params.h"
#include "vins/feature_tracker/tracker_params.h"
#include "vins/pose_graph/pose_graph_params.h"

namespace {

void usage(std::ostream& os) {
  os << "usage: vins_config_check [--quiet] <config.yaml>\n"
        "  Reads the config as the vins nodes do and prints every parameter.\n"
        "  Exit code 0 when the config is valid, 1 when it is not, 2 on bad arguments.\n";
}

}  // namespace

int main(int argc, char** argv) {
  bool quiet = false;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      usage(std::cout);
      return 0;
    } else if (arg == "-q" || arg == "--quiet") {
      quiet = true;
    } else if (arg.find(":=") != std::string::npos) {
      continue;  // roslaunch appends __name:= and __log:= remappings
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "vins_config_check: unknown option '" << arg << "'\n";
      usage(std::cerr);
      return 2;
    } else {
      files.push_back(arg);
    }
  }
  if (files.size() != 1) {
    usage(std::cerr);
    return 2;
  }
  try {
    const vins::ConfigReader reader(files.front());
    const vins::camera_models::CameraPtr camera = vins::camera_models::cameraFromConfig(reader);
    const auto tracker = vins::tracker::TrackerParams::fromConfig(reader);
    const auto estimator = vins::estimator::EstimatorParams::fromConfig(reader);
    const auto pose_graph = vins::pose_graph::PoseGraphParams::fromConfig(reader);
    if (!quiet) {
      std::cout << "camera (" << vins::camera_models::modelTypeName(camera->modelType()) << ")\n"
                << camera->toString() << "\n";
      tracker.print(std::cout);
      estimator.print(std::cout);
      pose_graph.print(std::cout);
    }
    std::cout << "vins_config_check: " << reader.path() << " is a valid vins config\n";
  } catch (const vins::ConfigError& e) {
    std::cerr << "vins_config_check: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
