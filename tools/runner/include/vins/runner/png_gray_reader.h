#pragma once
// A reader for the PNG files of EuRoC ASL folders: 8-bit greyscale, not interlaced. Decoding
// them with cv::imread is 17 % of a vins_run over a folder (zlib's inflate and libpng's row
// handling); this reader inflates the image data in one call to libdeflate (a Debian package,
// about twice zlib's speed) and undoes the five PNG row filters itself.
//
// It reads only what it can read exactly as cv::imread(path, cv::IMREAD_GRAYSCALE) does: colour
// type 0, bit depth 8, no interlace, no transparency chunk, every CRC and the zlib checksum
// right, the data exactly rows * (1 + cols) bytes. Anything else (colour, 16 bits, a corrupt or
// truncated file, not a PNG) gives an empty image and a reason, and the caller falls back to
// cv::imread, so the result never differs from OpenCV's (test_png_gray_reader compares them).
#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace vins::runner {

class PngGrayReader {
 public:
  PngGrayReader();
  ~PngGrayReader();
  PngGrayReader(const PngGrayReader&) = delete;
  PngGrayReader& operator=(const PngGrayReader&) = delete;

  /// @brief The image in @p path (CV_8UC1), or empty with @p why (optional) saying why not.
  cv::Mat read(const std::string& path, std::string* why = nullptr);

  /// @brief The same from the file's bytes.
  cv::Mat decode(const std::vector<std::uint8_t>& file, std::string* why = nullptr);

  /// @brief Rows of the last decoded image per row filter (None, Sub, Up, Average, Paeth).
  const std::array<int, 5>& lastFilterCounts() const { return filter_counts_; }

 private:
  struct Decompressor;
  std::unique_ptr<Decompressor> inflater_;
  std::vector<std::uint8_t> file_;  ///< the last file read
  std::vector<std::uint8_t> idat_;  ///< the concatenated image data
  std::vector<std::uint8_t> raw_;   ///< inflated: per row a filter byte and the filtered row
  std::array<int, 5> filter_counts_{};
};

}  // namespace vins::runner
