#pragma once
/// @file
/// @brief Contrast-limited adaptive histogram equalization of 8-bit images with the same pixels
/// as cv::CLAHE (clip limit, tile grid, clipping, redistribution and the bilinear blend of the
/// four nearest tiles' look-up tables, all in OpenCV's arithmetic), in about a third of its time.
///
/// The tracker equalizes every camera image (20 Hz on EuRoC) before KLT, as VINS-Mono does with
/// cv::createCLAHE(3.0, 8 x 8); cv::CLAHE's blend loads four table entries per pixel and
/// computes one pixel at a time. Here the four entries a pixel needs sit next to each other in
/// one 32-bit word (a table rebuilt per band of rows, 9 KB), and four pixels are blended at once
/// in float (GCC vector extensions: SSE2 on x86-64, NEON on arm64) with OpenCV's order of
/// operations, so the rounding, and therefore every output byte, is the same.

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace vins::tracker {

class Clahe {
 public:
  /// @param clip_limit as cv::createCLAHE: the histogram bin limit relative to a flat histogram
  ///        (<= 0: no clipping, plain adaptive equalization).
  /// @param tiles_x, tiles_y the tile grid (>= 1).
  Clahe(double clip_limit, int tiles_x, int tiles_y);

  /// @brief Equalizes @p mono8 (CV_8UC1, non-empty) into @p out (reallocated unless it already
  /// has the size and type; must not alias @p mono8).
  void apply(const cv::Mat& mono8, cv::Mat* out);

 private:
  void computeTileLuts(const cv::Mat& src_for_lut, cv::Size tile);
  void packRowBand(int ty1, int ty2);

  double clip_limit_;
  int tiles_x_;
  int tiles_y_;
  std::vector<std::uint8_t> lut_;        ///< tiles_y * tiles_x tables of 256 entries
  std::vector<std::uint32_t> packed_;    ///< (tiles_x + 1) * 256: one band's four-tile words
  std::vector<std::int32_t> col_base_;   ///< per column: its tile pair's offset into packed_
  std::vector<float> xa_;                ///< per column: weight of the right tile
  std::vector<float> xa1_;               ///< per column: weight of the left tile
  std::vector<std::uint32_t> hist_;      ///< tiles_x * 4 partial histograms of one tile row
  cv::Mat padded_;                       ///< the reflected image when the grid does not divide it
};

}  // namespace vins::tracker
