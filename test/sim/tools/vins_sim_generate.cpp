/// @file
/// @brief vins_sim_generate: writes an EuRoC-style sequence (ASL folder + vins config) for a
/// preset. See usage() for the options; the rosbag is made from the folder by
/// scripts/asl_to_rosbag.py.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <stdexcept>
#include <string>

#include "vins/sim/presets.h"
#include "vins/sim/sequence.h"

#ifndef VINS_SHARED_DATA_DIR
#define VINS_SHARED_DATA_DIR ""
#endif

namespace {

void usage(std::ostream& os) {
  os << "usage: vins_sim_generate --preset short|loop|loop_long|fast|mh01|v101 --out DIR [options]\n"
        "  --seed N              motion, scene, noise (default 1)\n"
        "  --scene-seed N        fly --seed's path through seed N's world (hall, obstacles,\n"
        "                        textures as --seed N without --duration builds them; default:\n"
        "                        --seed's own); refused when the path meets an obstacle\n"
        "  --duration S          cut the preset after S seconds\n"
        "  --lens pinhole|kb|mei camera model (default pinhole: EuRoC cam0)\n"
        "  --rate HZ             camera rate (default 20)\n"
        "  --td S                camera-IMU time offset: image stamp + td = IMU time (default 0)\n"
        "  --rolling-shutter S   readout time tr (default 0: global shutter)\n"
        "  --supersampling N     N x N samples per pixel (default 2)\n"
        "  --image-noise SIGMA   grey levels (default 1)\n"
        "  --exposure-change A   slow gain change of +-A (default 0)\n"
        "  --zero-noise          noise- and bias-free IMU\n"
        "  --gyr-noise D --acc-noise D --gyr-walk W --acc-walk W\n"
        "                        IMU noise densities and bias random walks (default EuRoC's\n"
        "                        ADIS16448: 1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3)\n"
        "  --depth               also write mav0/cam0/depth/<stamp>.png (uint16, z in mm)\n"
        "  --imu-only            no images (IMU, ground truth, config)\n"
        "  --data DIR            folder holding euroc_gt/ for the replays (default "
     << VINS_SHARED_DATA_DIR << ")\n";
}

double toDouble(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0') {
    throw std::invalid_argument(flag + ": not a number: '" + v + "'");
  }
  return d;
}

int toInt(const std::string& flag, const std::string& v, int64_t lo, int64_t hi) {
  char* end = nullptr;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (end == v.c_str() || *end != '\0' || n < lo || n > hi) {
    throw std::invalid_argument(flag + ": expected an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], got '" + v + "'");
  }
  return static_cast<int>(n);
}

}  // namespace

int main(int argc, char** argv) {
  vins::sim::SequenceOptions options;
  options.shared_data_dir = VINS_SHARED_DATA_DIR;
  std::string out_dir;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "-h" || a == "--help") {
        usage(std::cout);
        return 0;
      } else if (a == "--preset") {
        options.preset = value();
      } else if (a == "--out") {
        out_dir = value();
      } else if (a == "--seed") {
        options.seed = static_cast<uint32_t>(toInt(a, value(), 0, 2147483647));
      } else if (a == "--scene-seed") {
        options.scene_seed = static_cast<uint32_t>(toInt(a, value(), 0, 2147483647));
      } else if (a == "--duration") {
        options.max_duration_s = toDouble(a, value());
      } else if (a == "--lens") {
        options.lens = vins::sim::simLensFromName(value());
      } else if (a == "--rate") {
        options.camera_rate_hz = toDouble(a, value());
      } else if (a == "--td") {
        options.td_s = toDouble(a, value());
      } else if (a == "--rolling-shutter") {
        options.rolling_shutter_tr_s = toDouble(a, value());
      } else if (a == "--supersampling") {
        options.supersampling = toInt(a, value(), 1, 8);
      } else if (a == "--image-noise") {
        options.image_noise_sigma = toDouble(a, value());
      } else if (a == "--exposure-change") {
        options.exposure_change = toDouble(a, value());
      } else if (a == "--zero-noise") {
        options.imu.zero_noise = true;
      } else if (a == "--gyr-noise") {
        options.imu.gyroscope_noise_density = toDouble(a, value());
      } else if (a == "--acc-noise") {
        options.imu.accelerometer_noise_density = toDouble(a, value());
      } else if (a == "--gyr-walk") {
        options.imu.gyroscope_random_walk = toDouble(a, value());
      } else if (a == "--acc-walk") {
        options.imu.accelerometer_random_walk = toDouble(a, value());
      } else if (a == "--depth") {
        options.write_depth = true;
      } else if (a == "--imu-only") {
        options.render_images = false;
      } else if (a == "--data") {
        options.shared_data_dir = value();
      } else {
        throw std::invalid_argument("unknown option '" + a + "'");
      }
    }
    if (out_dir.empty()) throw std::invalid_argument("--out is required");
    const vins::sim::SequenceSummary s = vins::sim::generateSequence(options, out_dir, true);
    std::printf(
        "vins_sim_generate: %s: preset %s, %.1f s, %d images, %d IMU samples, peak %.2f m/s "
        "%.2f rad/s, %.3f s per frame\n",
        s.folder.c_str(), options.preset.c_str(), s.duration_s, s.num_images, s.num_imu,
        s.peak_speed_m_s, s.peak_rate_rad_s, s.render_s_per_frame);
  } catch (const std::invalid_argument& e) {
    std::cerr << "vins_sim_generate: " << e.what() << "\n";
    usage(std::cerr);
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "vins_sim_generate: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
