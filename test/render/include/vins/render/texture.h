#pragma once
/// @file
/// @brief Mip-mapped grey textures and the procedural, corner-rich texture generator of the
/// synthetic hall.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace vins::render {

/// @brief Deterministic 64-bit generator (SplitMix64). Used instead of the standard
/// distributions, whose output is implementation defined, so that a seed gives the same scene on
/// every standard library.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  /// @brief The next 64 random bits.
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// @brief Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  /// @brief Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// @brief Standard normal (Box-Muller, one value per call).
  double gaussian();

 private:
  uint64_t state_;
};

/// @brief Parameters of the procedural texture: layered random polygons and discs of random grey
/// levels at several scales over a low-frequency gradient. No periodic pattern anywhere, so KLT
/// cannot lock onto a wrong period.
struct TextureParams {
  double texel_size_m = 0.004;  ///< edge of a level-0 texel [m]
  double largest_shape_m = 1.2;  ///< size of the shapes of the coarsest layer [m]
  int num_scales = 6;            ///< layers; each is half the size of the previous one
  /// Mean number of shapes covering a point, per layer (coarsest first; the last value repeats).
  std::vector<double> coverage = {1.6, 1.0, 0.7, 0.45, 0.3, 0.2};
  /// Shape greys are uniform in mean +- spread; mean and spread are drawn per texture.
  double mean_grey_min = 70.0;
  double mean_grey_max = 185.0;
  double spread_grey_min = 55.0;
  double spread_grey_max = 90.0;
  double gradient_amplitude = 30.0;  ///< peak of the low-frequency shading [grey levels]
};

/// @brief A grey texture over a rectangle [0, width_m] x [0, height_m] of surface coordinates
/// (metres), with a box-filtered mip pyramid. Level 0 texel (i, j) covers
/// [i s, (i+1) s] x [j s, (j+1) s], s = texelSize(); level k texels are 2^k times larger.
class MipTexture {
 public:
  MipTexture() = default;
  /// @brief Takes level 0 (CV_8UC1) and builds the pyramid (2x2 box filter, odd sizes padded by
  /// edge replication) down to a level whose smaller side is at most 4 texels.
  MipTexture(const cv::Mat& level0, double texel_size_m);

  /// @brief Generates a procedural texture covering width_m x height_m from @p seed.
  static MipTexture procedural(double width_m, double height_m, uint64_t seed,
                               const TextureParams& params);

  /// @brief Trilinear sample at surface coordinates (u_m, v_m) for a footprint (the width of the
  /// area a sample stands for) of @p footprint_m; coordinates outside the rectangle are clamped.
  /// Returns a grey level in [0, 255].
  float sample(double u_m, double v_m, double footprint_m) const;
  /// @brief Bilinear sample of level @p level (no mip selection).
  float sampleLevel(double u_m, double v_m, int level) const;

  int numLevels() const { return static_cast<int>(levels_.size()); }
  const cv::Mat& level(int k) const { return levels_[static_cast<size_t>(k)]; }
  double texelSize() const { return texel_size_m_; }

 private:
  std::vector<cv::Mat> levels_;
  double texel_size_m_ = 1.0;
  double inv_texel_size_m_ = 1.0;
  std::vector<double> inv_texel_size_by_level_;
};

}  // namespace vins::render
