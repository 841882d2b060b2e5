#pragma once
/// @file
/// @brief The image stream guard: every image passes here before FeatureTracker::processImage(),
/// so an image the tracker cannot use is dropped and counted instead of costing the estimator
/// its tracks (a black or a repeated image loses every track or gives zero parallax).
///
/// Per image, in this order (the first that applies decides):
///  1. empty (kEmpty), not mono8 (kWrongType), or not the size of the config's image_width x
///     image_height (kWrongSize);
///  2. a stamp equal to the previous accepted one (kDuplicateStamp);
///  3. a stamp before it (kOutOfOrder), unless clock_reset_images such images in a row form a
///     stream of their own (increasing): then the clock went back for good (a bag played again)
///     and the image is accepted with kAcceptedClockReset; the tracker sees the stamp go back and
///     restarts itself (FeatureTracker's stamp check, which also handles jumps forward);
///  4. nearly uniform: the standard deviation of its intensities under min_intensity_std grey
///     levels (kUniform: a lens cap, a black or saturated exposure);
///  5. identical to the previous image that reached this check, byte for byte (kFrozen: a camera
///     driver sending its last buffer again with a new stamp). Compared by a 64-bit hash, so no
///     copy of the image is kept. A real sensor's noise never repeats an image; a noise-free
///     rendering of a camera at rest would (the generator adds noise by default).
///
/// Messages: one line per kind when due (the first occurrence, then at most once per
/// log_period_s of data time, with the count); every clock reset gets its line.

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "vins/common/rate_limited_log.h"

namespace vins::camera_models {
class Camera;
}

namespace vins::tracker {

/// @brief What the guard decided about one image (see the file comment).
enum class ImageVerdict {
  kAccepted,
  kAcceptedClockReset,  ///< accepted: the clock went back for good (the tracker restarts)
  kEmpty,
  kWrongType,
  kWrongSize,
  kDuplicateStamp,
  kOutOfOrder,
  kUniform,
  kFrozen,
};

/// @brief A short name ("accepted", "wrong_size", ...).
const char* imageVerdictName(ImageVerdict verdict);

inline bool isAccepted(ImageVerdict v) {
  return v == ImageVerdict::kAccepted || v == ImageVerdict::kAcceptedClockReset;
}

struct ImageGuardOptions {
  int image_width = 0;   ///< expected width [px] (the config's image_width); 0: any
  int image_height = 0;  ///< expected height [px]; 0: any
  /// Below this standard deviation of the intensities [grey levels] the image is dropped as
  /// uniform. Sensor noise alone gives about 1; the real EuRoC V1_01 images give 53, the
  /// generated ones 41-73: a threshold far below any usable scene.
  double min_intensity_std = 2.0;
  /// Images in a row with a stamp before the last accepted one before the guard believes the
  /// clock went back (0: never).
  int clock_reset_images = 3;
  /// At most one line per kind per this much data time [s].
  double log_period_s = 5.0;

  /// @brief The size of @p camera (its image_width and image_height), defaults otherwise.
  static ImageGuardOptions forCamera(const camera_models::Camera& camera);
  /// @brief Throws std::invalid_argument naming the bad field.
  void validate() const;
};

struct ImageGuardCounts {
  std::int64_t accepted = 0;
  std::int64_t empty = 0;
  std::int64_t wrong_type = 0;
  std::int64_t wrong_size = 0;
  std::int64_t duplicate_stamp = 0;
  std::int64_t out_of_order = 0;
  std::int64_t uniform = 0;
  std::int64_t frozen = 0;
  std::int64_t clock_resets = 0;  ///< accepted with kAcceptedClockReset

  std::int64_t dropped() const {
    return empty + wrong_type + wrong_size + duplicate_stamp + out_of_order + uniform + frozen;
  }
};

class ImageGuard {
 public:
  /// @brief Throws std::invalid_argument on invalid @p options.
  explicit ImageGuard(const ImageGuardOptions& options);

  /// @brief Decides about @p image stamped @p t_ns. When @p message is given it is set to one
  /// line describing the drop when a line is due for its kind (cleared otherwise).
  ImageVerdict check(std::int64_t t_ns, const cv::Mat& image, std::string* message = nullptr);

  const ImageGuardCounts& counts() const { return counts_; }
  const ImageGuardOptions& options() const { return options_; }
  std::optional<std::int64_t> lastAcceptedNs() const { return last_ns_; }

 private:
  ImageVerdict drop(ImageVerdict verdict, RateLimitedCounter* log, std::int64_t log_ns,
                    std::int64_t t_ns, const std::string& text, std::string* message);

  ImageGuardOptions options_;
  ImageGuardCounts counts_;
  std::optional<std::int64_t> last_ns_;
  std::optional<std::uint64_t> prev_hash_;
  int back_run_ = 0;
  std::int64_t back_run_last_ns_ = 0;
  RateLimitedCounter log_empty_, log_type_, log_size_, log_duplicate_, log_out_of_order_,
      log_uniform_, log_frozen_;
};

/// @brief A 64-bit hash of the pixels of @p image (any type; rows hashed without padding) and
/// its size and type: equal images give equal hashes.
std::uint64_t imageHash(const cv::Mat& image);

}  // namespace vins::tracker
