// Import of a map saved by the original VINS-Mono (its pose graph's savePoseGraph()).
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "vins/pose_graph/map_io.h"

namespace vins::pose_graph {

// The original's saved map: a folder (its pose_graph_save_path) with, in text,
//
// pose_graph.txt, one line per keyframe in the order of its keyframe list (increasing index),
// written with printf " %d %f ... %d\n" (a leading space; every real with 6 decimals), 26 fields:
//    1      index                   int, the keyframe's index (loops refer to it)
//    2      time stamp              seconds (so only to the microsecond)
//    3-5    VIO position            x y z: vio_T_w_i, the body (IMU) in the world of the VIO
//                                   (after the shift of its sequence onto the map, if any)
//    6-8    corrected position      x y z: T_w_i, after the pose-graph optimization
//    9-12   VIO orientation         w x y z (unit quaternion, Hamilton, body to world)
//    13-16  corrected orientation   w x y z
//    17     loop index              int, the old keyframe's index; -1: no loop
//    18-20  loop relative position  x y z: the query body in the old body's frame
//    21-24  loop relative rotation  w x y z, same frames (the query's orientation in the old's)
//    25     loop relative yaw       degrees: ZYX yaw of the query minus that of the old keyframe
//                                   as PnP placed it (undefined near pitch +-90 deg)
//    26     keypoint count N        int
// (the loop fields hold whatever the keyframe's loop_info held, zeros when it never had a loop);
// the original reads it back with fscanf of the same 26 conversions until end of file.
//
// <index>_briefdes.dat, per keyframe, N lines: its keypoints' BRIEF descriptors, each written by
// boost::dynamic_bitset's operator<<, i.e. 256 characters '0'/'1', the most significant bit
// (bit 255) first and bit 0 last, then a newline (despite the name and the binary open mode it is
// text). Bit i is test i of the pattern.
//
// <index>_keypoints.txt, per keyframe, N lines "%f %f %f %f": the keypoint's pixel coordinates
// u v in the distorted image and its normalized coordinates x y (undistorted, z = 1), in the
// order of the descriptors. These are the keyframe's FAST corners (threshold 20), which the
// original's database and matching use; the window features the estimator tracked are not saved.
//
// The original's loader checks nothing (a missing file gives garbage keypoints). Here every line
// must have its 26 numbers, the indices must increase, the quaternions must be of unit norm to
// 1e-3 (6 printed decimals leave about 1e-6) and are then normalized, a loop must refer to a
// keyframe listed before, both files of a keyframe with N > 0 must hold exactly N entries, and
// each descriptor must be 256 binary digits; otherwise MapIoError names the file and line.

namespace fs = std::filesystem;

namespace {

constexpr int kOriginalFields = 26;
constexpr double kQuaternionNormTolerance = 1e-3;

std::vector<std::string> tokens(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  std::string t;
  while (is >> t) out.push_back(t);
  return out;
}

class LineParser {
 public:
  LineParser(std::string file, int line, const std::vector<std::string>& f)
      : file_(std::move(file)), line_(line), f_(f) {}
  [[noreturn]] void fail(size_t i, const std::string& what) const {
    throw MapIoError(file_ + ":" + std::to_string(line_) + ": field " + std::to_string(i + 1) +
                     " ('" + (i < f_.size() ? f_[i] : std::string()) + "'): " + what);
  }
  double d(size_t i) const {
    const char* s = f_[i].c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v)) fail(i, "not a number");
    return v;
  }
  int integer(size_t i) const {
    const char* s = f_[i].c_str();
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || v < INT32_MIN || v > INT32_MAX) {
      fail(i, "not an integer");
    }
    return static_cast<int>(v);
  }
  /// Seconds as printed by %f to nanoseconds, exactly (no binary rounding of the decimals).
  int64_t stampNs(size_t i) const {
    const std::string& s = f_[i];
    size_t pos = 0;
    const bool negative = !s.empty() && s[0] == '-';
    if (negative) ++pos;
    int64_t sec = 0;
    size_t digits = 0;
    for (; pos < s.size() && std::isdigit(static_cast<unsigned char>(s[pos])); ++pos, ++digits) {
      if (sec > (INT64_MAX / 1000000000LL - 9) / 10) fail(i, "stamp out of range");
      sec = sec * 10 + (s[pos] - '0');
    }
    int64_t frac = 0;
    int frac_digits = 0;
    if (pos < s.size() && s[pos] == '.') {
      for (++pos; pos < s.size() && std::isdigit(static_cast<unsigned char>(s[pos])); ++pos) {
        if (frac_digits < 9) {
          frac = frac * 10 + (s[pos] - '0');
          ++frac_digits;
        }
        ++digits;
      }
    }
    if (digits == 0 || pos != s.size()) {
      // Not plain %f output (an exponent, say): the nearest nanosecond of the double.
      const double v = d(i);
      if (!(std::abs(v) < 9.2e9)) fail(i, "stamp out of range");
      return std::llround(v * 1e9);
    }
    for (; frac_digits < 9; ++frac_digits) frac *= 10;
    const int64_t ns = sec * 1000000000LL + frac;
    return negative ? -ns : ns;
  }
  Eigen::Quaterniond quaternion(size_t i) const {
    Eigen::Quaterniond q(d(i), d(i + 1), d(i + 2), d(i + 3));
    if (!(std::abs(q.norm() - 1.0) < kQuaternionNormTolerance)) {
      fail(i, "quaternion (w x y z) of norm " + std::to_string(q.norm()) + ", not 1");
    }
    return q.normalized();
  }
  Eigen::Isometry3d pose(size_t p, size_t q) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = quaternion(q).toRotationMatrix();
    T.translation() = Eigen::Vector3d(d(p), d(p + 1), d(p + 2));
    return T;
  }

 private:
  std::string file_;
  int line_;
  const std::vector<std::string>& f_;
};

/// One descriptor line: 256 '0'/'1', bit 255 first.
bool parseBitsetText(const std::string& s, BriefDescriptor* out) {
  if (s.size() != static_cast<size_t>(kBriefBits)) return false;
  BriefDescriptor d{0, 0, 0, 0};
  for (size_t j = 0; j < s.size(); ++j) {
    const size_t bit = static_cast<size_t>(kBriefBits) - 1 - j;
    if (s[j] == '1') {
      d[bit / 64] |= uint64_t{1} << (bit % 64);
    } else if (s[j] != '0') {
      return false;
    }
  }
  *out = d;
  return true;
}

/// Calls @p row(line number, fields) for each non-blank line of the per-keyframe file @p path,
/// which must exist (the keyframe lists @p n entries).
template <typename Row>
void forEachRow(const std::string& path, size_t n, Row row) {
  std::ifstream in(path);
  if (!in) {
    throw MapIoError(path + ": cannot be opened (the keyframe lists " + std::to_string(n) +
                     " keypoints)");
  }
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::vector<std::string> t = tokens(line);
    if (!t.empty()) row(line_no, t);
  }
  if (in.bad()) throw MapIoError(path + ": read error");
}

[[noreturn]] void tooMany(const std::string& path, int line_no, size_t n, const char* what) {
  throw MapIoError(path + ":" + std::to_string(line_no) + ": more than the " + std::to_string(n) +
                   " " + what + " pose_graph.txt lists");
}

void expectCount(const std::string& path, size_t got, size_t n, const char* what) {
  if (got != n) {
    throw MapIoError(path + ": truncated: " + std::to_string(got) + " " + what + ", " +
                     std::to_string(n) + " listed in pose_graph.txt");
  }
}

void readDescriptors(const std::string& path, size_t n, std::vector<BriefDescriptor>* out) {
  forEachRow(path, n, [&](int line_no, const std::vector<std::string>& t) {
    for (const std::string& bits : t) {
      if (out->size() == n) tooMany(path, line_no, n, "descriptors");
      BriefDescriptor d;
      if (!parseBitsetText(bits, &d)) {
        throw MapIoError(path + ":" + std::to_string(line_no) + ": descriptor " +
                         std::to_string(out->size()) + " is not " + std::to_string(kBriefBits) +
                         " binary digits (" + std::to_string(bits.size()) + " characters)");
      }
      out->push_back(d);
    }
  });
  expectCount(path, out->size(), n, "descriptors");
}

void readKeypoints(const std::string& path, size_t n, std::vector<cv::Point2f>* px,
                   std::vector<cv::Point2f>* norm) {
  forEachRow(path, n, [&](int line_no, const std::vector<std::string>& t) {
    if (px->size() == n) tooMany(path, line_no, n, "keypoints");
    if (t.size() != 4) {
      throw MapIoError(path + ":" + std::to_string(line_no) + ": " + std::to_string(t.size()) +
                       " fields, expected 4 (u v x_normalized y_normalized)");
    }
    const LineParser p(path, line_no, t);
    px->emplace_back(static_cast<float>(p.d(0)), static_cast<float>(p.d(1)));
    norm->emplace_back(static_cast<float>(p.d(2)), static_cast<float>(p.d(3)));
  });
  expectCount(path, px->size(), n, "keypoints");
}

}  // namespace

std::vector<MapKeyframe> loadOriginalMap(const std::string& folder,
                                         std::vector<std::vector<cv::Point2f>>* normalized) {
  const std::string txt_path = mapIndexPath(folder);
  std::ifstream in(txt_path);
  if (!in) throw MapIoError(txt_path + ": cannot be opened");
  std::vector<MapKeyframe> out;
  if (normalized != nullptr) normalized->clear();
  std::map<int, size_t> position;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::vector<std::string> f = tokens(line);
    if (f.empty()) continue;
    if (f.size() != static_cast<size_t>(kOriginalFields)) {
      throw MapIoError(txt_path + ":" + std::to_string(line_no) + ": " + std::to_string(f.size()) +
                       " fields, the original's pose graph has " +
                       std::to_string(kOriginalFields) + " per keyframe" +
                       (f.size() < static_cast<size_t>(kOriginalFields) ? " (truncated?)" : ""));
    }
    const LineParser p(txt_path, line_no, f);
    MapKeyframe kf;
    kf.pose.index = p.integer(0);
    if (kf.pose.index < 0) p.fail(0, "negative index");
    if (!out.empty() && kf.pose.index <= out.back().pose.index) {
      p.fail(0, "index not above the previous line's");
    }
    kf.pose.t_ns = p.stampNs(1);
    kf.pose.sequence = 0;
    kf.pose.T_w_b_vio = p.pose(2, 8);
    kf.pose.T_w_b = p.pose(5, 12);
    const int loop_index = p.integer(16);
    if (loop_index >= 0) {
      if (position.count(loop_index) == 0) {
        p.fail(16, "loop to keyframe " + std::to_string(loop_index) + " not listed before");
      }
      LoopEdge e;
      e.old_index = loop_index;
      e.T_old_query = p.pose(17, 20);
      p.d(24);  // the original's ZYX relative yaw: only checked, ours is recomputed
      const Eigen::Matrix3d& R_q = kf.pose.T_w_b_vio.linear();
      e.relative_yaw_deg = normalizeAngleDeg(
          yawOfRotationDeg(R_q) - yawOfRotationDeg(R_q * e.T_old_query.linear().transpose()));
      kf.pose.loop = e;
    } else if (loop_index != -1) {
      p.fail(16, "loop index below -1");
    }
    const int n = p.integer(25);
    if (n < 0) p.fail(25, "negative keypoint count");
    const std::string stem = (fs::path(folder) / std::to_string(kf.pose.index)).string();
    std::vector<cv::Point2f> norm;
    if (n > 0) {
      readDescriptors(stem + "_briefdes.dat", static_cast<size_t>(n),
                      &kf.features.fast_descriptors);
      readKeypoints(stem + "_keypoints.txt", static_cast<size_t>(n), &kf.features.fast_px, &norm);
    }
    position[kf.pose.index] = out.size();
    out.push_back(std::move(kf));
    if (normalized != nullptr) normalized->push_back(std::move(norm));
  }
  if (in.bad()) throw MapIoError(txt_path + ": read error");
  return out;
}

}  // namespace vins::pose_graph
