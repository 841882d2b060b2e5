/// @file
/// @brief vins_run --config <yaml> --dataset <folder holding mav0/, or a .bag> --out <dir>: the
/// offline runner (tracker and estimator in one process, deterministic, as fast as the CPU allows).

#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <utility>

#include "vins/common/config_reader.h"
#include "vins/runner/offline_runner.h"

namespace {

void usage(std::ostream& os) {
  os << "usage: vins_run --config <config.yaml> --dataset <folder holding mav0/, or a .bag> "
        "[--out <dir>]\n"
        "       [--no-progress] [--solver-time-limit] [--covariance] [--vocabulary FILE]\n"
        "       [--save-map] [--opencv-threads N] [--window-solver own|ceres]\n"
        "  A bag (ROS builds only) is read on the config's image_topic and imu_topic.\n"
        "  Writes <dir>/vins_result_no_loop.csv (t_ns,p,q,v per frame), summary.json and, when the\n"
        "  extrinsic is estimated, extrinsic_parameter.csv. --out overrides output_path.\n"
        "  --solver-time-limit stops each window solve at the config's max_solver_time as the\n"
        "  nodes do (the result then depends on the machine's load).\n"
        "  --covariance also writes pose_covariance.csv (see scripts/vins_nees.py).\n"
        "  With loop_closure 1 the pose graph runs too and vins_result_loop.csv is written\n"
        "  (--vocabulary: another BRIEF vocabulary than the shipped one, ours or the\n"
        "  original's brief_k10L6.bin; it overrides the config's vocabulary_file; see\n"
        "  docs/original_files.md).\n"
        "  An original map in pose_graph_save_path (pose_graph.txt + <i>_briefdes.dat +\n"
        "  <i>_keypoints.txt) is imported; it needs the original's vocabulary and pattern.\n"
        "  With loop_closure 1 and load_previous_pose_graph 1 the map in the config's\n"
        "  pose_graph_save_path (relative: to the config's folder) is loaded first, as the\n"
        "  pose_graph node does (none there: a new one, with a note); its keyframes come first in\n"
        "  vins_result_loop.csv (summary.json: map_keyframes_loaded, loops_to_map).\n"
        "  --save-map (loop_closure 1) saves the pose graph to pose_graph_save_path at the end,\n"
        "  replacing a map there (the node's ~save_map service); without it nothing is saved.\n"
        "  --opencv-threads N: OpenCV's worker threads during the run (default 1: one core, as\n"
        "  the per-module table reports; 0: OpenCV's default, which adds CPU time).\n"
        "  --window-solver: the window's solver, ours or Ceres' DENSE_SCHUR dogleg as the\n"
        "  original (the same factors); overrides the config's window_solver and algorithm.\n";
}

}  // namespace

int main(int argc, char** argv) {
  vins::runner::RunnerOptions options;
  options.progress = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "vins_run: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      usage(std::cout);
      return 0;
    } else if (a == "--config") {
      options.config_path = value();
    } else if (a == "--dataset") {
      options.dataset_path = value();
    } else if (a == "--out") {
      options.out_dir = value();
    } else if (a == "--no-progress") {
      options.progress = false;
    } else if (a == "--solver-time-limit") {
      options.solver_time_limit = true;
    } else if (a == "--covariance") {
      options.pose_covariance = true;
    } else if (a == "--save-map") {
      options.save_map = true;
    } else if (a == "--vocabulary") {
      options.vocabulary_path = value();
    } else if (a == "--opencv-threads") {
      const std::string v = value();
      try {
        options.opencv_threads = std::stoi(v);
      } catch (const std::exception&) {
        options.opencv_threads = -1;
      }
      if (options.opencv_threads < 0) {
        std::cerr << "vins_run: --opencv-threads takes an integer >= 0, got '" << v << "'\n";
        return 2;
      }
    } else if (a == "--window-solver") {
      const std::string v = value();
      if (v != "own" && v != "ceres") {
        std::cerr << "vins_run: --window-solver takes own or ceres, got '" << v << "'\n";
        return 2;
      }
      options.window_solver = v;
    } else if (a.find(":=") != std::string::npos) {
      continue;  // ROS remappings from rosrun/roslaunch
    } else {
      std::cerr << "vins_run: unknown argument '" << a << "'\n";
      usage(std::cerr);
      return 2;
    }
  }
  if (options.config_path.empty() || options.dataset_path.empty()) {
    usage(std::cerr);
    return 2;
  }
  try {
    const vins::runner::RunSummary s = vins::runner::runOffline(options);
    std::printf("vins_run: %d frames, initialized at %s s, %d failure resets, %d tracked frames -> %s\n",
                s.frames, s.initialized_at_s ? std::to_string(*s.initialized_at_s).c_str() : "never",
                s.failure_resets, s.tracked_frames, s.result_path.c_str());
    if (s.loop_keyframes > 0) {
      std::printf(
          "vins_run: pose graph: %lld keyframes (%lld held in the loop database, %lld dropped "
          "as near a held one), %lld loops -> vins_result_loop.csv\n",
          static_cast<long long>(s.loop_keyframes), static_cast<long long>(s.loop_keyframes_held),
          static_cast<long long>(s.loop_keyframes_dropped), static_cast<long long>(s.loops));
    }
    if (s.map_keyframes_loaded > 0) {
      std::printf("vins_run: map: %lld keyframes loaded, %lld loops to them\n",
                  static_cast<long long>(s.map_keyframes_loaded),
                  static_cast<long long>(s.loops_to_map));
    }
    if (s.map_keyframes_saved > 0) {
      std::printf("vins_run: map: %lld keyframes saved\n",
                  static_cast<long long>(s.map_keyframes_saved));
    }
    std::printf("vins_run: per-module time [ms] (one thread)   median      p95    count\n");
    const std::pair<const char*, const vins::runner::TimingStat*> rows[] = {
        {"tracker (per image)", &s.tracker},
        {"preintegration (per frame)", &s.preintegration},
        {"window optimization (per frame)", &s.optimization},
        {"marginalization (per frame)", &s.marginalization},
        {"initialization (per success)", &s.initialization},
        {"loop closure (per keyframe)", &s.loop_closure}};
    for (const auto& [name, t] : rows) {
      std::printf("vins_run:   %-34s %8.2f %8.2f %8zu\n", name, t->median_ms, t->p95_ms, t->count);
    }
    std::printf("vins_run: cpu %.2f s, wall %.2f s for %.2f s of data (%.3f cpu-s per s)\n", s.cpu_s,
                s.wall_s, s.data_s, s.data_s > 0 ? s.cpu_s / s.data_s : 0.0);
  } catch (const vins::ConfigError& e) {
    std::cerr << "vins_run: config error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "vins_run: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
