#include "vins/sim/io.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace vins::sim {

const char* const kEurocImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";

const char* const kEurocGroundTruthHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]";

namespace {

[[noreturn]] void fail(const std::string& path, size_t line, const std::string& what) {
  std::ostringstream os;
  os << path << ":" << line << ": " << what;
  throw std::runtime_error(os.str());
}

std::ifstream openIn(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path + " for reading");
  return in;
}

std::ofstream openOut(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot open " + path + " for writing");
  return out;
}

/// Splits on commas and whitespace, dropping empty fields.
std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == ',' || c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      if (!cur.empty()) f.push_back(cur), cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) f.push_back(cur);
  return f;
}

double toDouble(const std::string& s, const std::string& path, size_t line) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    fail(path, line, "not a finite number: '" + s + "'");
  }
  return v;
}

int64_t toInt64(const std::string& s, const std::string& path, size_t line) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE) {
    fail(path, line, "not an integer nanosecond stamp: '" + s + "'");
  }
  return static_cast<int64_t>(v);
}

/// Decimal seconds "1403636580.83856" -> ns, digit by digit (a double loses the last digits).
int64_t secondsStringToNs(const std::string& s, const std::string& path, size_t line) {
  const size_t dot = s.find('.');
  const std::string int_part = s.substr(0, dot);
  std::string frac = dot == std::string::npos ? std::string() : s.substr(dot + 1);
  const bool plain = !int_part.empty() &&
                     int_part.find_first_not_of("0123456789") == std::string::npos &&
                     frac.find_first_not_of("0123456789") == std::string::npos;
  if (!plain) {
    // Exponents or signs: fall back to a double.
    return std::llround(toDouble(s, path, line) * 1e9);
  }
  if (frac.size() > 9) frac.resize(9);
  while (frac.size() < 9) frac.push_back('0');
  return toInt64(int_part, path, line) * 1000000000LL + toInt64(frac, path, line);
}

bool skipLine(const std::string& line) {
  const size_t first = line.find_first_not_of(" \t\r\n");
  return first == std::string::npos || line[first] == '#';
}

void checkIncreasing(const std::vector<int64_t>& stamps, const std::string& path) {
  for (size_t i = 1; i < stamps.size(); ++i) {
    if (stamps[i] <= stamps[i - 1]) {
      std::ostringstream os;
      os << path << ": stamps not strictly increasing at row " << i << " (" << stamps[i - 1]
         << " then " << stamps[i] << ")";
      throw std::runtime_error(os.str());
    }
  }
}

Eigen::Quaterniond unitQuaternion(double w, double x, double y, double z, const std::string& path,
                                  size_t line) {
  Eigen::Quaterniond q(w, x, y, z);
  const double n = q.norm();
  if (!(std::abs(n - 1.0) < 1e-2)) fail(path, line, "quaternion is not unit-norm");
  q.normalize();
  return q;
}

}  // namespace

std::vector<PoseSample> readTumTrajectory(const std::string& path) {
  std::ifstream in = openIn(path);
  std::vector<PoseSample> out;
  std::vector<int64_t> stamps;
  std::string line;
  size_t ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (skipLine(line)) continue;
    const auto f = splitFields(line);
    if (f.size() != 8) fail(path, ln, "expected 8 fields `t tx ty tz qx qy qz qw`");
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = toDouble(f[i], path, ln);
    PoseSample s;
    s.t_ns = secondsStringToNs(f[0], path, ln);
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    s.q_w_b = unitQuaternion(v[7], v[4], v[5], v[6], path, ln);
    out.push_back(s);
    stamps.push_back(s.t_ns);
  }
  checkIncreasing(stamps, path);
  if (out.empty()) throw std::runtime_error(path + ": no poses");
  return out;
}

std::vector<PoseSample> readEurocGroundTruth(const std::string& path) {
  std::ifstream in = openIn(path);
  std::vector<PoseSample> out;
  std::vector<int64_t> stamps;
  std::string line;
  size_t ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (skipLine(line)) continue;
    const auto f = splitFields(line);
    if (f.size() != 8 && f.size() != 17) {
      fail(path, ln, "expected 8 or 17 fields (t[ns], p xyz, q wxyz[, v, b_w, b_a])");
    }
    PoseSample s;
    s.t_ns = toInt64(f[0], path, ln);
    double v[17];
    for (size_t i = 1; i < f.size(); ++i) v[i] = toDouble(f[i], path, ln);
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    s.q_w_b = unitQuaternion(v[4], v[5], v[6], v[7], path, ln);
    if (f.size() == 17) {
      s.has_velocity = s.has_biases = true;
      s.v_w = Eigen::Vector3d(v[8], v[9], v[10]);
      s.gyro_bias_rad_s = Eigen::Vector3d(v[11], v[12], v[13]);
      s.accel_bias_m_s2 = Eigen::Vector3d(v[14], v[15], v[16]);
    }
    out.push_back(s);
    stamps.push_back(s.t_ns);
  }
  checkIncreasing(stamps, path);
  if (out.empty()) throw std::runtime_error(path + ": no poses");
  return out;
}

std::vector<PoseSample> readGroundTruth(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  return ext == ".csv" ? readEurocGroundTruth(path) : readTumTrajectory(path);
}

void writeEurocImu(const std::string& path, const std::vector<ImuSample>& samples) {
  std::ofstream out = openOut(path);
  out << kEurocImuHeader << "\n";
  char buf[512];
  for (const auto& s : samples) {
    std::snprintf(buf, sizeof(buf), "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  static_cast<long long>(s.t_ns), s.gyro_rad_s.x(), s.gyro_rad_s.y(),
                  s.gyro_rad_s.z(), s.accel_m_s2.x(), s.accel_m_s2.y(), s.accel_m_s2.z());
    out << buf;
  }
  if (!out) throw std::runtime_error("error writing " + path);
}

std::vector<ImuSample> readEurocImu(const std::string& path) {
  std::ifstream in = openIn(path);
  std::vector<ImuSample> out;
  std::vector<int64_t> stamps;
  std::string line;
  size_t ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (skipLine(line)) continue;
    const auto f = splitFields(line);
    if (f.size() != 7) fail(path, ln, "expected 7 fields (t[ns], w xyz, a xyz)");
    ImuSample s;
    s.t_ns = toInt64(f[0], path, ln);
    for (int i = 0; i < 3; ++i) {
      s.gyro_rad_s[i] = toDouble(f[1 + i], path, ln);
      s.accel_m_s2[i] = toDouble(f[4 + i], path, ln);
    }
    out.push_back(s);
    stamps.push_back(s.t_ns);
  }
  checkIncreasing(stamps, path);
  return out;
}

void writeEurocImuSensorYaml(const std::string& path, const ImuNoiseParams& params) {
  std::ofstream out = openOut(path);
  char buf[2048];
  std::snprintf(buf, sizeof(buf),
                "%%YAML:1.0\n"
                "#Default imu sensor yaml file\n"
                "sensor_type: imu\n"
                "comment: vins_sim synthetic IMU (EuRoC ADIS16448 noise model)\n"
                "\n"
                "# Sensor extrinsics wrt. the body-frame.\n"
                "T_BS:\n"
                "  cols: 4\n"
                "  rows: 4\n"
                "  data: [1.0, 0.0, 0.0, 0.0,\n"
                "         0.0, 1.0, 0.0, 0.0,\n"
                "         0.0, 0.0, 1.0, 0.0,\n"
                "         0.0, 0.0, 0.0, 1.0]\n"
                "rate_hz: %.10g\n"
                "\n"
                "# inertial sensor noise model parameters (static)\n"
                "gyroscope_noise_density: %.6e     # [ rad / s / sqrt(Hz) ]   ( gyro \"white "
                "noise\" )\n"
                "gyroscope_random_walk: %.6e       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias "
                "diffusion )\n"
                "accelerometer_noise_density: %.6e  # [ m / s^2 / sqrt(Hz) ]   ( accel \"white "
                "noise\" )\n"
                "accelerometer_random_walk: %.6e    # [ m / s^3 / sqrt(Hz) ].  ( accel bias "
                "diffusion )\n"
                "# zero_noise: %s\n",
                params.rate_hz, params.gyroscope_noise_density, params.gyroscope_random_walk,
                params.accelerometer_noise_density, params.accelerometer_random_walk,
                params.zero_noise ? "true" : "false");
  out << buf;
  if (!out) throw std::runtime_error("error writing " + path);
}

void writeEurocGroundTruth(const std::string& path, const CubicBSplineTrajectory& traj,
                           const ImuSimulation& imu) {
  if (imu.gyro_bias_rad_s.size() != imu.measured.size() ||
      imu.accel_bias_m_s2.size() != imu.measured.size()) {
    throw std::invalid_argument("writeEurocGroundTruth: bias and sample counts differ");
  }
  std::ofstream out = openOut(path);
  out << kEurocGroundTruthHeader << "\n";
  char buf[1024];
  for (size_t k = 0; k < imu.measured.size(); ++k) {
    const TrajectoryState s = traj.evaluateNs(imu.measured[k].t_ns);
    Eigen::Quaterniond q = s.q_w_b;
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d& bg = imu.gyro_bias_rad_s[k];
    const Eigen::Vector3d& ba = imu.accel_bias_m_s2[k];
    std::snprintf(buf, sizeof(buf),
                  "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
                  "%.17g,%.17g,%.17g,%.17g\n",
                  static_cast<long long>(imu.measured[k].t_ns), s.p_w_b.x(), s.p_w_b.y(),
                  s.p_w_b.z(), q.w(), q.x(), q.y(), q.z(), s.v_w.x(), s.v_w.y(), s.v_w.z(),
                  bg.x(), bg.y(), bg.z(), ba.x(), ba.y(), ba.z());
    out << buf;
  }
  if (!out) throw std::runtime_error("error writing " + path);
}

void writeEurocImuFolder(const std::string& dir, const CubicBSplineTrajectory& traj,
                         const ImuSimulation& imu, const ImuNoiseParams& params) {
  namespace fs = std::filesystem;
  const fs::path imu_dir = fs::path(dir) / "mav0" / "imu0";
  const fs::path gt_dir = fs::path(dir) / "mav0" / "state_groundtruth_estimate0";
  fs::create_directories(imu_dir);
  fs::create_directories(gt_dir);
  writeEurocImu((imu_dir / "data.csv").string(), imu.measured);
  writeEurocImuSensorYaml((imu_dir / "sensor.yaml").string(), params);
  writeEurocGroundTruth((gt_dir / "data.csv").string(), traj, imu);
}

}  // namespace vins::sim
