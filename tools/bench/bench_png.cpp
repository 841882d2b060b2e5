// vins_png_bench [--images CAM_DIR] [--passes N]
//
// Time to decode each PNG of an ASL camera folder (data/*.png) with cv::imread(IMREAD_GRAYSCALE)
// and with vins_run's PngGrayReader, side by side on the same file (the fastest of N passes each,
// alternating: the host's speed drifts), one thread. Prints median, 95th percentile and mean per
// image, and the images whose pixels differ (must be 0). Default: the shared EuRoC snippet.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "vins/common/sample_stats.h"
#include "vins/runner/png_gray_reader.h"

namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string cam_dir = std::string(VINS_SHARED_DATA_DIR) + "/euroc_micro_v1_01/mav0/cam0";
  int passes = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--images") == 0) {
      cam_dir = argv[i + 1];
    } else if (std::strcmp(argv[i], "--passes") == 0) {
      passes = std::max(1, std::atoi(argv[i + 1]));
    } else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  cv::setNumThreads(1);
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(cam_dir + "/data", ec)) {
    if (e.path().extension() == ".png") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "no PNG files in %s/data\n", cam_dir.c_str());
    return 1;
  }
  vins::runner::PngGrayReader reader;
  std::vector<double> t_cv, t_ours;
  int differing = 0, declined = 0;
  std::array<long, 5> filters{};
  for (const std::string& f : files) {
    double best_cv = 1e30, best_ours = 1e30;
    cv::Mat a, b;
    for (int p = 0; p < passes; ++p) {
      auto t0 = std::chrono::steady_clock::now();
      a = cv::imread(f, cv::IMREAD_GRAYSCALE);
      best_cv = std::min(best_cv, msSince(t0));
      t0 = std::chrono::steady_clock::now();
      b = reader.read(f);
      best_ours = std::min(best_ours, msSince(t0));
    }
    for (int k = 0; k < 5; ++k) filters[k] += reader.lastFilterCounts()[k];
    if (b.empty()) {
      ++declined;
    } else if (a.size() != b.size() || cv::norm(a, b, cv::NORM_INF) != 0.0) {
      ++differing;
    }
    t_cv.push_back(best_cv);
    t_ours.push_back(best_ours);
  }
  std::printf("vins_png_bench: %zu images in %s, fastest of %d passes, 1 thread; %d declined "
              "(cv::imread reads those), %d with other pixels\n",
              files.size(), cam_dir.c_str(), passes, declined, differing);
  const double rows = static_cast<double>(filters[0] + filters[1] + filters[2] + filters[3] +
                                          filters[4]);
  std::printf("row filters: None %.1f %%, Sub %.1f %%, Up %.1f %%, Average %.1f %%, Paeth %.1f %%\n",
              100.0 * filters[0] / rows, 100.0 * filters[1] / rows, 100.0 * filters[2] / rows,
              100.0 * filters[3] / rows, 100.0 * filters[4] / rows);
  std::printf("%-26s %10s %10s %10s\n", "decoder [ms per image]", "median", "p95", "mean");
  const vins::SampleStats a = vins::sampleStats(t_cv), b = vins::sampleStats(t_ours);
  std::printf("%-26s %10.3f %10.3f %10.3f\n", "cv::imread", a.median, a.p95, a.mean);
  std::printf("%-26s %10.3f %10.3f %10.3f\n", "PngGrayReader", b.median, b.p95, b.mean);
  return differing == 0 ? 0 : 1;
}
