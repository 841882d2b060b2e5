// vins_train_vocabulary: trains the pose graph's BRIEF vocabulary on folders of PNG images.
//
//   vins_train_vocabulary --out FILE [--k 10] [--levels 5] [--seed 1] [--max-per-folder N] DIR...
//
// Every PNG found under each DIR (recursively, sorted by path; at most N per folder, evenly
// spaced, when --max-per-folder is given) is described as a keyframe is: 150 Shi-Tomasi corners
// (quality 0.01, 30 px apart: what the feature tracker gives the estimator) plus the 500 strongest
// FAST corners (threshold 20), BRIEF on each. The vocabulary is trained on all the descriptors,
// one training image per PNG, and saved in the vins binary format.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "vins/pose_graph/keyframe_features.h"
#include "vins/pose_graph/vocabulary.h"

namespace fs = std::filesystem;
using vins::pose_graph::BriefDescriptor;

namespace {

void usage() {
  std::fprintf(stderr,
               "usage: vins_train_vocabulary --out FILE [--k 10] [--levels 5] [--seed 1]\n"
               "                             [--max-per-folder N] DIR...\n");
}

std::vector<fs::path> pngsUnder(const fs::path& dir, int max_count) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".png") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (max_count > 0 && static_cast<int>(files.size()) > max_count) {
    std::vector<fs::path> picked;
    for (int i = 0; i < max_count; ++i) {
      picked.push_back(files[static_cast<size_t>(i) * files.size() / max_count]);
    }
    files = picked;
  }
  return files;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  vins::pose_graph::VocabularyParams params;
  int max_per_folder = 0;
  std::vector<std::string> dirs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      out = next();
    } else if (a == "--k") {
      params.k = std::atoi(next().c_str());
    } else if (a == "--levels") {
      params.levels = std::atoi(next().c_str());
    } else if (a == "--seed") {
      params.seed = static_cast<uint32_t>(std::strtoul(next().c_str(), nullptr, 10));
    } else if (a == "--max-per-folder") {
      max_per_folder = std::atoi(next().c_str());
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      dirs.push_back(a);
    }
  }
  if (out.empty() || dirs.empty()) {
    usage();
    return 2;
  }
  try {
    params.validate();
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::vector<BriefDescriptor>> images;
    size_t num_descriptors = 0;
    for (const std::string& d : dirs) {
      if (!fs::is_directory(d)) {
        std::fprintf(stderr, "vins_train_vocabulary: %s is not a folder\n", d.c_str());
        return 1;
      }
      const std::vector<fs::path> files = pngsUnder(d, max_per_folder);
      for (const fs::path& f : files) {
        const cv::Mat img = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
        if (img.empty()) {
          std::fprintf(stderr, "vins_train_vocabulary: skipping unreadable %s\n", f.c_str());
          continue;
        }
        std::vector<cv::Point2f> window;
        cv::goodFeaturesToTrack(img, window, 150, 0.01, 30);
        const auto features = vins::pose_graph::extractKeyframeFeatures(img, window);
        images.push_back(features.allDescriptors());
        num_descriptors += images.back().size();
      }
      std::printf("%-60s %zu images\n", d.c_str(), files.size());
    }
    const auto t1 = std::chrono::steady_clock::now();
    std::printf("described %zu images, %zu descriptors in %.1f s\n", images.size(), num_descriptors,
                std::chrono::duration<double>(t1 - t0).count());
    const vins::pose_graph::Vocabulary voc = vins::pose_graph::Vocabulary::train(images, params);
    const auto t2 = std::chrono::steady_clock::now();
    voc.save(out);
    const auto t3 = std::chrono::steady_clock::now();
    const vins::pose_graph::Vocabulary check = vins::pose_graph::Vocabulary::load(out);
    const auto t4 = std::chrono::steady_clock::now();
    if (check != voc) {
      std::fprintf(stderr, "vins_train_vocabulary: the file read back differs\n");
      return 1;
    }
    std::printf(
        "trained k=%d L=%d: %zu nodes, %zu words in %.1f s; saved %s (%ju bytes) in "
        "%.3f s; loads in %.3f s\n",
        voc.branching(), voc.levels(), voc.numNodes(), voc.numWords(),
        std::chrono::duration<double>(t2 - t1).count(), out.c_str(),
        static_cast<uintmax_t>(fs::file_size(out)), std::chrono::duration<double>(t3 - t2).count(),
        std::chrono::duration<double>(t4 - t3).count());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vins_train_vocabulary: %s\n", e.what());
    return 1;
  }
  return 0;
}
