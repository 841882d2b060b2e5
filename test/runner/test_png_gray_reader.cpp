// PngGrayReader against cv::imread(IMREAD_GRAYSCALE): the same pixels on every PNG it accepts
// (all five row filters, odd sizes, several compression settings, real EuRoC files), and an empty
// image with a reason on every file it declines (colour, 16 bits, corrupt, truncated, not a PNG),
// which vins_run then hands to cv::imread.
#include <gtest/gtest.h>
#include <libdeflate.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "vins/runner/png_gray_reader.h"
#include "vins/runner/png_unfilter.h"

namespace {

namespace fs = std::filesystem;
using vins::runner::PngGrayReader;

std::vector<std::uint8_t> encode(const cv::Mat& img, const std::vector<int>& params = {}) {
  std::vector<std::uint8_t> buf;
  EXPECT_TRUE(cv::imencode(".png", img, buf, params));
  return buf;
}

cv::Mat reference(const std::vector<std::uint8_t>& buf) {
  return cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
}

/// Smooth gradients, noise and flat areas: libpng's adaptive filtering picks every filter type.
cv::Mat mixedImage(int cols, int rows, std::uint32_t seed) {
  cv::Mat img(rows, cols, CV_8UC1);
  std::mt19937 rng(seed);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      int v = (x * 3 + y * 2) % 256;
      if ((y / 8) % 3 == 1) v = static_cast<int>(rng() % 256);
      if ((y / 8) % 3 == 2) v = (x / 16) % 2 == 0 ? 40 : 200;
      img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(v);
    }
  }
  cv::GaussianBlur(img(cv::Rect(0, 0, cols / 2 + 1, rows)), img(cv::Rect(0, 0, cols / 2 + 1, rows)),
                   cv::Size(5, 5), 1.5);
  return img;
}

void expectSameAsOpenCV(PngGrayReader& reader, const std::vector<std::uint8_t>& buf,
                        const std::string& what, std::array<int, 5>* filters) {
  std::string why;
  const cv::Mat ours = reader.decode(buf, &why);
  const cv::Mat ref = reference(buf);
  ASSERT_FALSE(ref.empty()) << what;
  ASSERT_FALSE(ours.empty()) << what << ": declined (" << why << ")";
  ASSERT_EQ(ours.size(), ref.size()) << what;
  EXPECT_EQ(cv::norm(ours, ref, cv::NORM_INF), 0.0) << what;
  for (int f = 0; f < 5; ++f) (*filters)[f] += reader.lastFilterCounts()[f];
}

/// A greyscale PNG written here, with the row filter bytes given (any filtered bytes are a valid
/// image: the decoder only undoes them), the filtered rows random.
std::vector<std::uint8_t> pngWithFilters(int cols, const std::vector<std::uint8_t>& filters,
                                         std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> raw;
  for (std::uint8_t f : filters) {
    raw.push_back(f);
    for (int x = 0; x < cols; ++x) raw.push_back(static_cast<std::uint8_t>(rng() % 256));
  }
  libdeflate_compressor* c = libdeflate_alloc_compressor(6);
  std::vector<std::uint8_t> z(libdeflate_zlib_compress_bound(c, raw.size()));
  z.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), z.data(), z.size()));
  libdeflate_free_compressor(c);
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const auto be32 = [&](std::uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) png.push_back(static_cast<std::uint8_t>(v >> s));
  };
  const auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    be32(static_cast<std::uint32_t>(data.size()));
    const std::size_t start = png.size();
    png.insert(png.end(), type, type + 4);
    png.insert(png.end(), data.begin(), data.end());
    be32(static_cast<std::uint32_t>(libdeflate_crc32(0, &png[start], png.size() - start)));
  };
  const std::uint32_t rows = static_cast<std::uint32_t>(filters.size());
  const std::uint32_t w = static_cast<std::uint32_t>(cols);
  chunk("IHDR", {static_cast<std::uint8_t>(w >> 24), static_cast<std::uint8_t>(w >> 16),
                 static_cast<std::uint8_t>(w >> 8), static_cast<std::uint8_t>(w),
                 static_cast<std::uint8_t>(rows >> 24), static_cast<std::uint8_t>(rows >> 16),
                 static_cast<std::uint8_t>(rows >> 8), static_cast<std::uint8_t>(rows), 8, 0, 0,
                 0, 0});
  chunk("IDAT", z);
  chunk("IEND", {});
  return png;
}

}  // namespace

TEST(PngGrayReader, SamePixelsAsOpenCV) {
  PngGrayReader reader;
  std::array<int, 5> filters{};
  for (const auto& [cols, rows] : std::vector<std::pair<int, int>>{
           {752, 480}, {1, 1}, {3, 7}, {17, 1}, {1, 33}, {640, 481}}) {
    const cv::Mat img = mixedImage(cols, rows, static_cast<std::uint32_t>(cols * rows));
    for (int level : {0, 1, 3, 6, 9}) {
      for (int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                           cv::IMWRITE_PNG_STRATEGY_RLE}) {
        const std::vector<std::uint8_t> buf =
            encode(img, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy});
        expectSameAsOpenCV(reader, buf,
                           std::to_string(cols) + "x" + std::to_string(rows) + " level " +
                               std::to_string(level) + " strategy " + std::to_string(strategy),
                           &filters);
      }
    }
  }
  // The data exercised every row filter (libpng's adaptive choice on mixed content).
  for (int f = 0; f < 5; ++f) EXPECT_GT(filters[f], 0) << "filter " << f;
  std::printf("rows per filter (None, Sub, Up, Average, Paeth): %d %d %d %d %d\n", filters[0],
              filters[1], filters[2], filters[3], filters[4]);
}

TEST(PngGrayReader, EveryPairOfRowFilters) {
  // The reader undoes two rows at a time, with a loop per pair of filters: rows 2k and 2k + 1
  // take every ordered pair once, an odd last row is undone alone (each filter in turn).
  PngGrayReader reader;
  for (std::uint8_t last = 0; last < 5; ++last) {
    std::vector<std::uint8_t> filters;
    for (std::uint8_t k = 0; k < 25; ++k) {
      filters.push_back(k / 5);
      filters.push_back(k % 5);
    }
    filters.push_back(last);
    for (int cols : {1, 2, 31, 752}) {
      const std::vector<std::uint8_t> png = pngWithFilters(cols, filters, 7u * cols + last);
      std::string why;
      const cv::Mat ours = reader.decode(png, &why);
      const cv::Mat ref = cv::imdecode(png, cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(ref.empty());
      ASSERT_FALSE(ours.empty()) << why;
      EXPECT_EQ(cv::norm(ours, ref, cv::NORM_INF), 0.0) << cols << " columns, last row " << +last;
      EXPECT_EQ(reader.lastFilterCounts(),
                (std::array<int, 5>{10 + (last == 0), 10 + (last == 1), 10 + (last == 2),
                                    10 + (last == 3), 10 + (last == 4)}));
    }
  }
  // A filter byte above 4 anywhere is refused.
  std::vector<std::uint8_t> bad = {4, 3, 5, 1};
  std::string why;
  EXPECT_TRUE(reader.decode(pngWithFilters(16, bad, 1), &why).empty());
  EXPECT_EQ(why, "has an unknown row filter");
}

TEST(PngUnfilter, BlocksOfSixteenRowsAsRowByRow) {
  // unfilterPng undoes 16 rows at once on a wavefront, one row per vector lane, each lane with
  // its own filter; the rest row by row. Random filters and bytes (the bytes decide which of
  // Paeth's three predictors wins and whether |a + b - 2c| passes 255), every width from 1 to
  // 40 and a few wide ones, heights across whole blocks and their remainders: the same bytes as
  // the row-by-row loop, and nothing written outside the image.
  std::mt19937 rng(11);
  for (const int cols : {1, 2, 3, 15, 16, 17, 31, 32, 33, 40, 97, 752}) {
    for (const int rows : {1, 15, 16, 17, 32, 33, 48, 50}) {
      std::vector<std::uint8_t> raw;
      for (int y = 0; y < rows; ++y) {
        raw.push_back(static_cast<std::uint8_t>(rng() % 5));
        // Bytes near 0 and 255 as often as the middle: the sums and differences Paeth compares
        // at their extremes.
        for (int x = 0; x < cols; ++x) {
          const std::uint32_t k = rng() % 4;
          raw.push_back(static_cast<std::uint8_t>(k == 0 ? rng() % 8 : k == 1 ? 248 + rng() % 8
                                                                              : rng() % 256));
        }
      }
      raw.resize(raw.size() + vins::runner::kUnfilterSlack, 0x5a);
      const std::size_t step = static_cast<std::size_t>(cols) + 3;  // not the row length
      std::vector<std::uint8_t> blocks(step * rows + 3, 0xa5);
      std::vector<std::uint8_t> by_rows(step * rows + 3, 0xa5);
      vins::runner::unfilterPng(raw.data(), cols, rows, blocks.data(), step);
      vins::runner::unfilterPngByRows(raw.data(), cols, rows, by_rows.data(), step);
      EXPECT_EQ(blocks, by_rows) << cols << " x " << rows;
      for (int y = 0; y < rows; ++y) {
        for (std::size_t x = static_cast<std::size_t>(cols); x < step; ++x) {
          ASSERT_EQ(blocks[step * y + x], 0xa5) << "written outside row " << y;
        }
      }
    }
  }
}

TEST(PngGrayReader, RealEurocImages) {
  const fs::path dir = fs::path(VINS_SHARED_DATA_DIR) / "euroc_micro_v1_01/mav0/cam0/data";
  if (!fs::exists(dir)) GTEST_SKIP() << "no shared EuRoC images at " << dir;
  PngGrayReader reader;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".png" || n >= 20) continue;
    std::string why;
    const cv::Mat ours = reader.read(e.path().string(), &why);
    const cv::Mat ref = cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(ours.empty()) << e.path() << ": " << why;
    EXPECT_EQ(cv::norm(ours, ref, cv::NORM_INF), 0.0) << e.path();
    ++n;
  }
  EXPECT_EQ(n, 20);
}

TEST(PngGrayReader, DeclinesWhatItCannotReadExactly) {
  PngGrayReader reader;
  const cv::Mat grey = mixedImage(64, 48, 5);
  const std::vector<std::uint8_t> good = encode(grey);
  std::string why;

  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  EXPECT_TRUE(reader.decode(encode(colour), &why).empty());
  EXPECT_EQ(why, "is not 8-bit greyscale");

  cv::Mat deep;
  grey.convertTo(deep, CV_16U, 256.0);
  EXPECT_TRUE(reader.decode(encode(deep), &why).empty());
  EXPECT_EQ(why, "is not 8-bit greyscale");

  std::vector<std::uint8_t> truncated(good.begin(), good.begin() + good.size() / 2);
  EXPECT_TRUE(reader.decode(truncated, &why).empty());
  EXPECT_EQ(why, "is truncated");

  std::vector<std::uint8_t> flipped = good;
  flipped[good.size() / 2] ^= 0x10;  // inside the image data: its chunk's CRC no longer matches
  EXPECT_TRUE(reader.decode(flipped, &why).empty());
  EXPECT_EQ(why, "has a chunk with a wrong CRC");

  EXPECT_TRUE(reader.decode(std::vector<std::uint8_t>{'G', 'I', 'F', '8', '9', 'a', 0, 0, 0},
                            &why).empty());
  EXPECT_EQ(why, "is not a PNG file");
  EXPECT_TRUE(reader.read("/nonexistent/vins.png", &why).empty());
  EXPECT_EQ(why, "cannot be opened");

  // And the good one still reads after all that (no state left behind).
  EXPECT_EQ(cv::norm(reader.decode(good), grey, cv::NORM_INF), 0.0);
}
