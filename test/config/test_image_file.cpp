// image_file.h: readGrayImage (OpenCV's codecs opened at first use) gives cv::imread's pixels.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "vins/common/image_file.h"

namespace fs = std::filesystem;

namespace {

fs::path scratchDir() {
  const fs::path d = fs::temp_directory_path() / ("vins_image_file_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(ImageFile, GivesImreadsGreyPixelsForPngJpegAndColour) {
  const fs::path dir = scratchDir();
  cv::Mat grey(48, 64, CV_8UC1);
  cv::randu(grey, 0, 256);
  cv::Mat colour(48, 64, CV_8UC3);
  cv::randu(colour, 0, 256);
  const std::string png = (dir / "grey.png").string();
  const std::string jpg = (dir / "grey.jpg").string();
  const std::string rgb = (dir / "colour.png").string();
  ASSERT_TRUE(cv::imwrite(png, grey));
  ASSERT_TRUE(cv::imwrite(jpg, grey));
  ASSERT_TRUE(cv::imwrite(rgb, colour));
  for (const std::string& path : {png, jpg, rgb}) {
    std::string error;
    const cv::Mat ours = vins::common::readGrayImage(path, &error);
    const cv::Mat theirs = cv::imread(path, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(ours.empty()) << path << ": " << error;
    EXPECT_TRUE(error.empty());
    EXPECT_EQ(ours.type(), CV_8UC1);
    ASSERT_EQ(ours.size(), theirs.size());
    EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0.0) << path;
  }
  EXPECT_EQ(cv::norm(vins::common::readGrayImage(png), grey, cv::NORM_INF), 0.0);
  fs::remove_all(dir);
}

TEST(ImageFile, AMissingOrBrokenFileIsEmpty) {
  const fs::path dir = scratchDir();
  std::string error;
  EXPECT_TRUE(vins::common::readGrayImage((dir / "none.png").string(), &error).empty());
  EXPECT_TRUE(error.empty());  // the codecs loaded; the file is what is missing
  const fs::path broken = dir / "broken.png";
  {
    std::FILE* f = std::fopen(broken.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs("\x89PNG\r\n\x1a\n not a png", f);
    std::fclose(f);
  }
  EXPECT_TRUE(vins::common::readGrayImage(broken.string()).empty());
  fs::remove_all(dir);
}
