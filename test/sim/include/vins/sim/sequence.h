#pragma once
/// @file
/// @brief Writes a complete EuRoC-style sequence: rendered images (cam0), IMU (imu0), ground
/// truth, a ready vins config, and optionally depth maps for front-end ground truth.
///
/// Time model (VINS-Mono's convention for td and the rolling shutter): the image whose middle row
/// is exposed at true time t (IMU clock) is stamped t - td, so that "stamp + td = IMU time". With
/// a rolling shutter of readout tr, row r of that image is exposed at t + tr (r - rows/2) / rows.
///
/// Layout of the output folder:
///   mav0/cam0/{data.csv, sensor.yaml, data/<stamp>.png[, depth/<stamp>.png]}
///   mav0/imu0/{data.csv, sensor.yaml}
///   mav0/state_groundtruth_estimate0/data.csv
///   vins_config.yaml, generator.yaml (the options used)

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>

#include "vins/camera_models/camera.h"
#include "vins/render/scene.h"
#include "vins/sim/imu.h"
#include "vins/sim/presets.h"

namespace vins::sim {

/// @brief The camera lenses the generator can simulate.
enum class SimLens {
  kEurocPinhole,   ///< EuRoC cam0: pinhole, radial-tangential (its sensor.yaml)
  kKannalaBrandt,  ///< an equidistant fisheye (the shipped fisheye_example config)
  kMei,            ///< a unified omnidirectional camera (the shipped MEI example)
};

/// @brief "pinhole", "kb" or "mei" -> SimLens; throws std::invalid_argument otherwise.
SimLens simLensFromName(const std::string& name);
/// @brief The camera model of @p lens (752x480).
camera_models::CameraPtr makeSimCamera(SimLens lens);
/// @brief EuRoC cam0's T_BS: the camera pose in the body (IMU) frame.
Eigen::Isometry3d eurocCam0TBodyCamera();

/// @brief Everything that defines a generated sequence.
struct SequenceOptions {
  std::string preset = "short";  ///< a name of presetNames()
  uint32_t seed = 1;             ///< motion, IMU and image noise; the scene too by default
  /// The world (hall, obstacles, textures) of another seed: the one `seed = *scene_seed` builds
  /// over the preset's whole length (its obstacles keep clear of that path, whatever
  /// max_duration_s), so that two sequences fly different paths through the same world. Unset or
  /// equal to seed: the scene of seed, kept clear of the path flown (cut to max_duration_s).
  std::optional<uint32_t> scene_seed;
  std::string shared_data_dir;   ///< folder holding euroc_gt/ (replay presets)
  double max_duration_s = 0.0;   ///< cut the preset after this long (0: whole preset)
  SimLens lens = SimLens::kEurocPinhole;
  double camera_rate_hz = 20.0;
  Eigen::Isometry3d T_b_c = eurocCam0TBodyCamera();
  double td_s = 0.0;                  ///< camera-IMU offset: image stamp + td = IMU time
  double rolling_shutter_tr_s = 0.0;  ///< readout time; 0 = global shutter
  int supersampling = 2;              ///< N x N samples per pixel
  double image_noise_sigma = 1.0;     ///< grey levels
  double exposure_change = 0.0;       ///< amplitude of a slow gain change (0.2 = +-20 %)
  bool write_depth = false;           ///< mav0/cam0/depth/<stamp>.png, uint16 z in mm
  bool render_images = true;          ///< false: IMU, ground truth and config only
  ImuNoiseParams imu;                 ///< rate, noise, biases, zero_noise (seed overridden)

  /// @brief Throws std::invalid_argument naming the bad option.
  void validate() const;
  /// @brief The seed of the world: scene_seed when set, else seed.
  uint32_t sceneSeed() const { return scene_seed.value_or(seed); }
};

/// @brief What was written.
struct SequenceSummary {
  std::string folder;
  int num_images = 0;
  int num_imu = 0;
  double duration_s = 0.0;
  double render_s_per_frame = 0.0;  ///< wall time of rendering + PNG writing, per frame
  double peak_speed_m_s = 0.0;
  double peak_rate_rad_s = 0.0;
};

/// @brief The parameters of the world @p options renders in, given the path @p flown (the
/// preset cut to max_duration_s): the scene of sceneSeed(), its obstacles kept clear of @p flown
/// or, with another scene seed, of that seed's path over the whole preset.
render::SceneParams sequenceSceneParams(const SequenceOptions& options, const SimTrajectory& flown);

/// @brief Generates the sequence into @p out_dir (created; existing files are overwritten).
/// @p progress, when true, prints a line every 50 frames to stderr.
SequenceSummary generateSequence(const SequenceOptions& options, const std::string& out_dir,
                                 bool progress = false);

}  // namespace vins::sim
