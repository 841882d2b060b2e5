#include "vins/feature_tracker/image_guard.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "vins/camera_models/camera.h"

namespace vins::tracker {

namespace {

std::int64_t secondsToNs(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

std::string stampText(std::int64_t t_ns) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.6f s", 1e-9 * static_cast<double>(t_ns));
  return buf;
}

std::string sizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

/// One step of a multiply-rotate mix (as in the well-known 64-bit finalizers).
std::uint64_t mix(std::uint64_t h, std::uint64_t w) {
  w *= 0x87c37b91114253d5ULL;
  w = (w << 31) | (w >> 33);
  h ^= w * 0x4cf5ad432745937fULL;
  h = (h << 27) | (h >> 37);
  return h * 5 + 0x52dce729;
}

}  // namespace

const char* imageVerdictName(ImageVerdict verdict) {
  switch (verdict) {
    case ImageVerdict::kAccepted:
      return "accepted";
    case ImageVerdict::kAcceptedClockReset:
      return "accepted_clock_reset";
    case ImageVerdict::kEmpty:
      return "empty";
    case ImageVerdict::kWrongType:
      return "wrong_type";
    case ImageVerdict::kWrongSize:
      return "wrong_size";
    case ImageVerdict::kDuplicateStamp:
      return "duplicate_stamp";
    case ImageVerdict::kOutOfOrder:
      return "out_of_order";
    case ImageVerdict::kUniform:
      return "uniform";
    case ImageVerdict::kFrozen:
      return "frozen";
  }
  return "unknown";
}

std::uint64_t imageHash(const cv::Mat& image) {
  // Four independent chains over 32-byte steps (each mix waits for its chain's previous one;
  // four of them keep the multiplier busy), combined at the end.
  std::uint64_t h[4] = {0x9e3779b97f4a7c15ULL, 0xc2b2ae3d27d4eb4fULL, 0x165667b19e3779f9ULL,
                        0x27d4eb2f165667c5ULL};
  h[0] = mix(h[0], static_cast<std::uint64_t>(image.rows));
  h[1] = mix(h[1], static_cast<std::uint64_t>(image.cols));
  h[2] = mix(h[2], static_cast<std::uint64_t>(image.type()));
  const std::size_t row_bytes = static_cast<std::size_t>(image.cols) * image.elemSize();
  for (int r = 0; r < image.rows; ++r) {
    const unsigned char* p = image.ptr<unsigned char>(r);
    std::size_t i = 0;
    for (; i + 32 <= row_bytes; i += 32) {
      std::uint64_t w[4];
      std::memcpy(w, p + i, 32);
      for (int k = 0; k < 4; ++k) h[k] = mix(h[k], w[k]);
    }
    for (; i + 8 <= row_bytes; i += 8) {
      std::uint64_t w;
      std::memcpy(&w, p + i, 8);
      h[3] = mix(h[3], w);
    }
    std::uint64_t tail = 0;
    std::memcpy(&tail, p + i, row_bytes - i);
    h[3] = mix(h[3], tail ^ (static_cast<std::uint64_t>(row_bytes - i) << 56));
  }
  std::uint64_t out = mix(mix(mix(h[0], h[1]), h[2]), h[3]);
  // Final avalanche.
  out ^= out >> 33;
  out *= 0xff51afd7ed558ccdULL;
  out ^= out >> 33;
  return out;
}

ImageGuardOptions ImageGuardOptions::forCamera(const camera_models::Camera& camera) {
  ImageGuardOptions o;
  o.image_width = camera.imageWidth();
  o.image_height = camera.imageHeight();
  return o;
}

void ImageGuardOptions::validate() const {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("ImageGuardOptions: ") + what);
  };
  require(image_width >= 0 && image_height >= 0, "image_width and image_height must be >= 0");
  require(std::isfinite(min_intensity_std) && min_intensity_std >= 0.0,
          "min_intensity_std must be >= 0");
  require(clock_reset_images == 0 || clock_reset_images >= 2,
          "clock_reset_images must be 0 (never) or >= 2");
  require(std::isfinite(log_period_s) && log_period_s >= 0.0, "log_period_s must be >= 0");
}

ImageGuard::ImageGuard(const ImageGuardOptions& options)
    : options_((options.validate(), options)),
      log_empty_(secondsToNs(options.log_period_s)),
      log_type_(secondsToNs(options.log_period_s)),
      log_size_(secondsToNs(options.log_period_s)),
      log_duplicate_(secondsToNs(options.log_period_s)),
      log_out_of_order_(secondsToNs(options.log_period_s)),
      log_uniform_(secondsToNs(options.log_period_s)),
      log_frozen_(secondsToNs(options.log_period_s)) {}

ImageVerdict ImageGuard::drop(ImageVerdict verdict, RateLimitedCounter* log, std::int64_t log_ns,
                              std::int64_t t_ns, const std::string& text, std::string* message) {
  if (log->tick(log_ns) && message != nullptr) {
    *message = "image at " + stampText(t_ns) + " dropped: " + text + " (" +
               std::to_string(log->count()) + " so far)";
  }
  return verdict;
}

ImageVerdict ImageGuard::check(std::int64_t t_ns, const cv::Mat& image, std::string* message) {
  if (message != nullptr) message->clear();
  // 1. Format.
  if (image.empty()) {
    ++counts_.empty;
    return drop(ImageVerdict::kEmpty, &log_empty_, t_ns, t_ns, "empty image", message);
  }
  if (image.type() != CV_8UC1) {
    ++counts_.wrong_type;
    return drop(ImageVerdict::kWrongType, &log_type_, t_ns, t_ns,
                "not mono8 (CV_8UC1) but OpenCV type " + std::to_string(image.type()) + " with " +
                    std::to_string(image.channels()) + " channels",
                message);
  }
  if ((options_.image_width > 0 && image.cols != options_.image_width) ||
      (options_.image_height > 0 && image.rows != options_.image_height)) {
    ++counts_.wrong_size;
    return drop(ImageVerdict::kWrongSize, &log_size_, t_ns, t_ns,
                "the image is " + sizeText(image.cols, image.rows) +
                    " but the config's image_width x image_height is " +
                    sizeText(options_.image_width, options_.image_height),
                message);
  }

  // 2, 3. Stamp.
  bool clock_reset = false;
  if (last_ns_ && t_ns == *last_ns_) {
    ++counts_.duplicate_stamp;
    return drop(ImageVerdict::kDuplicateStamp, &log_duplicate_, t_ns, t_ns,
                "the same stamp as the previous image", message);
  }
  if (last_ns_ && t_ns < *last_ns_) {
    back_run_ = back_run_ > 0 && t_ns > back_run_last_ns_ ? back_run_ + 1 : 1;
    back_run_last_ns_ = t_ns;
    if (options_.clock_reset_images == 0 || back_run_ < options_.clock_reset_images) {
      ++counts_.out_of_order;
      return drop(
          ImageVerdict::kOutOfOrder, &log_out_of_order_, *last_ns_, t_ns,
          "stamp " + stampText(t_ns) + " before the previous image's " + stampText(*last_ns_),
          message);
    }
    clock_reset = true;
  }

  // 4. Uniform.
  cv::Scalar mean, stddev;
  cv::meanStdDev(image, mean, stddev);
  // 5. Frozen.
  const std::uint64_t hash = imageHash(image);
  const bool frozen = prev_hash_ && *prev_hash_ == hash;
  prev_hash_ = hash;
  if (stddev[0] < options_.min_intensity_std) {
    ++counts_.uniform;
    char buf[128];
    std::snprintf(buf, sizeof(buf), "nearly uniform (mean %.1f, std %.2f grey levels, limit %.2f)",
                  mean[0], stddev[0], options_.min_intensity_std);
    return drop(ImageVerdict::kUniform, &log_uniform_, t_ns, t_ns, buf, message);
  }
  if (frozen) {
    ++counts_.frozen;
    return drop(ImageVerdict::kFrozen, &log_frozen_, t_ns, t_ns,
                "identical to the previous image (a frozen camera?)", message);
  }

  back_run_ = 0;
  last_ns_ = t_ns;
  ++counts_.accepted;
  if (clock_reset) {
    ++counts_.clock_resets;
    for (RateLimitedCounter* log : {&log_empty_, &log_type_, &log_size_, &log_duplicate_,
                                    &log_out_of_order_, &log_uniform_, &log_frozen_}) {
      log->rearm();
    }
    if (message != nullptr) {
      *message = "image at " + stampText(t_ns) + ": the clock went back for " +
                 std::to_string(options_.clock_reset_images) +
                 " images in a row: accepting the new clock (the tracker restarts)";
    }
    return ImageVerdict::kAcceptedClockReset;
  }
  return ImageVerdict::kAccepted;
}

}  // namespace vins::tracker
