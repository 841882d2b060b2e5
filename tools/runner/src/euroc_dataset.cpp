#include "vins/runner/euroc_dataset.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace vins::runner {

namespace {

namespace fs = std::filesystem;

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) {
    const auto b = field.find_first_not_of(" \t\r");
    const auto e = field.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? std::string() : field.substr(b, e - b + 1));
  }
  return out;
}

bool parseInt64(const std::string& s, int64_t* out) {
  if (s.empty()) return false;
  std::size_t pos = 0;
  try {
    *out = std::stoll(s, &pos);
  } catch (const std::exception&) {
    return false;
  }
  return pos == s.size();
}

/// Parses a number, "nan" and "inf" included: a non-finite IMU value is the ImuGuard's to drop
/// and count, like in the node.
/// strtod: an overflow gives +-HUGE_VAL (inf), an underflow a tiny value, neither an error.
bool parseDouble(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

}  // namespace

EurocDataset EurocDataset::load(const std::string& folder) {
  fs::path mav0 = fs::path(folder) / "mav0";
  if (!fs::is_directory(mav0)) mav0 = fs::path(folder);
  const fs::path cam_csv = mav0 / "cam0" / "data.csv";
  const fs::path imu_csv = mav0 / "imu0" / "data.csv";
  EurocDataset d;

  std::ifstream cam(cam_csv);
  if (!cam) throw std::runtime_error(cam_csv.string() + ": cannot be read (not an EuRoC ASL folder?)");
  std::string line;
  while (std::getline(cam, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = splitCsv(line);
    int64_t t = 0;
    if (f.size() < 2 || !parseInt64(f[0], &t) || f[1].empty()) {
      ++d.skipped_image_rows;
      continue;
    }
    d.images.push_back({t, (mav0 / "cam0" / "data" / f[1]).string()});
  }
  if (d.images.empty()) throw std::runtime_error(cam_csv.string() + ": no image rows");

  std::ifstream imu(imu_csv);
  if (!imu) throw std::runtime_error(imu_csv.string() + ": cannot be read");
  while (std::getline(imu, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = splitCsv(line);
    estimator::ImuSample s;
    double v[6];
    bool ok = f.size() >= 7 && parseInt64(f[0], &s.t_ns);
    for (int i = 0; ok && i < 6; ++i) ok = parseDouble(f[static_cast<std::size_t>(i + 1)], &v[i]);
    if (!ok) {
      ++d.skipped_imu_rows;
      continue;
    }
    s.gyr_radps = Eigen::Vector3d(v[0], v[1], v[2]);
    s.acc_mps2 = Eigen::Vector3d(v[3], v[4], v[5]);
    d.imu.push_back(s);
  }
  if (d.imu.empty()) throw std::runtime_error(imu_csv.string() + ": no IMU rows");
  return d;
}

}  // namespace vins::runner
