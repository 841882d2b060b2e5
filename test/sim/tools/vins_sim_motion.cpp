/// @file
/// @brief vins_sim_motion: writes the motion + IMU half of an EuRoC-style sequence for a preset.
///
///   vins_sim_motion --preset short|loop|fast|mh01|v101 --out DIR [--seed N] [--zero-noise]
///                   [--data SHARED_DATA_DIR]
///
/// Writes DIR/mav0/imu0/data.csv, DIR/mav0/imu0/sensor.yaml and
/// DIR/mav0/state_groundtruth_estimate0/data.csv (200 Hz, integer nanosecond stamps).

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "vins/sim/imu.h"
#include "vins/sim/io.h"
#include "vins/sim/presets.h"

#ifndef VINS_SHARED_DATA_DIR
#define VINS_SHARED_DATA_DIR ""
#endif

namespace {

void usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s --preset short|loop|fast|mh01|v101 --out DIR [--seed N] [--zero-noise] "
               "[--data SHARED_DATA_DIR]\n"
               "  --data defaults to %s (needed by mh01 and v101)\n",
               argv0, VINS_SHARED_DATA_DIR);
}

}  // namespace

int main(int argc, char** argv) {
  std::string preset, out_dir, data_dir = VINS_SHARED_DATA_DIR;
  unsigned long seed = 1;
  bool zero_noise = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--preset") {
      preset = value();
    } else if (a == "--out") {
      out_dir = value();
    } else if (a == "--seed") {
      const std::string v = value();
      char* end = nullptr;
      seed = std::strtoul(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0') {
        std::fprintf(stderr, "--seed: not a non-negative integer: %s\n", v.c_str());
        return 2;
      }
    } else if (a == "--zero-noise") {
      zero_noise = true;
    } else if (a == "--data") {
      data_dir = value();
    } else if (a == "-h" || a == "--help") {
      usage(argv[0]);
      return 0;
    } else {
      std::fprintf(stderr, "unknown argument: %s\n", a.c_str());
      usage(argv[0]);
      return 2;
    }
  }
  if (preset.empty() || out_dir.empty()) {
    usage(argv[0]);
    return 2;
  }
  try {
    const auto t_begin = std::chrono::steady_clock::now();
    const vins::sim::SimTrajectory traj =
        vins::sim::makePreset(preset, static_cast<uint32_t>(seed), data_dir);
    vins::sim::ImuNoiseParams params;
    params.zero_noise = zero_noise;
    params.seed = static_cast<uint32_t>(seed);
    const vins::sim::ImuSimulation imu =
        vins::sim::synthesizeImu(traj.spline, traj.start_ns, traj.end_ns, params);
    vins::sim::writeEurocImuFolder(out_dir, traj.spline, imu, params);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
    double vmax = 0.0, wmax = 0.0;
    vins::sim::peakSpeedAndRate(traj, 0.01, &vmax, &wmax);
    std::printf(
        "vins_sim_motion: preset %s seed %lu%s: %zu IMU samples over %.2f s (peak %.2f m/s, "
        "%.2f rad/s) written to %s/mav0 in %.3f s\n",
        preset.c_str(), seed, zero_noise ? " (zero noise)" : "", imu.measured.size(),
        1e-9 * static_cast<double>(traj.end_ns - traj.start_ns), vmax, wmax, out_dir.c_str(),
        secs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vins_sim_motion: %s\n", e.what());
    return 1;
  }
  return 0;
}
