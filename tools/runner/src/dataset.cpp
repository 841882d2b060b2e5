#include "vins/runner/dataset.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <utility>

#include "vins/runner/euroc_dataset.h"
#ifdef VINS_RUNNER_WITH_ROSBAG
#include "vins/runner/bag_dataset.h"
#endif

namespace vins::runner {

namespace {

namespace fs = std::filesystem;

/// An ASL folder: the lists from EurocDataset, each image read when asked for
/// (cv::imread, IMREAD_GRAYSCALE).
class EurocFolderDataset final : public Dataset {
 public:
  explicit EurocFolderDataset(const std::string& folder) {
    EurocDataset d = EurocDataset::load(folder);
    image_t_ns_.reserve(d.images.size());
    paths_.reserve(d.images.size());
    for (ImageEntry& e : d.images) {
      image_t_ns_.push_back(e.t_ns);
      paths_.push_back(std::move(e.path));
    }
    imu_ = std::move(d.imu);
    skipped_imu_rows_ = d.skipped_imu_rows;
    skipped_image_rows_ = d.skipped_image_rows;
  }

  ImageRead readImage(std::size_t k) override {
    ImageRead r;
    const std::string& path = paths_.at(k);
    if (!fs::exists(path)) {
      r.status = ImageRead::Status::kMissing;
      r.error = "image " + path + " does not exist";
      return r;
    }
    r.image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (r.image.empty()) {
      r.status = ImageRead::Status::kUnreadable;
      r.error = "image " + path + " cannot be decoded";
    }
    return r;
  }

 private:
  std::vector<std::string> paths_;
};

}  // namespace

bool isBagPath(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return false;
  return fs::is_regular_file(path, ec) || fs::path(path).extension() == ".bag";
}

std::unique_ptr<Dataset> openDataset(const std::string& path, const std::string& image_topic,
                                     const std::string& imu_topic) {
  if (!isBagPath(path)) return std::make_unique<EurocFolderDataset>(path);
#ifdef VINS_RUNNER_WITH_ROSBAG
  return std::make_unique<BagDataset>(path, image_topic, imu_topic);
#else
  (void)image_topic;
  (void)imu_topic;
  throw std::runtime_error("this vins_run was built without ROS; it cannot read the bag " + path +
                           " (--dataset takes an EuRoC ASL folder here: use the vins_run of a ROS "
                           "build, or the sequence's ASL folder)");
#endif
}

}  // namespace vins::runner
