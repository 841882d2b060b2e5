#include "vins/pose_graph/map_io.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "vins/pose_graph/brief.h"

namespace vins::pose_graph {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'V', 'I', 'N', 'S', 'P', 'G', 'K', 'F'};
constexpr size_t kHeaderBytes = 24;
constexpr size_t kWindowRecordBytes = 4 + 4 + 4 + 32;
constexpr size_t kFastRecordBytes = 4 + 4 + 32;
constexpr size_t kPointBytes = 3 * 8;
constexpr int kIndexFields = 28;

uint64_t fnv1a(const char* data, size_t n) {
  uint64_t h = 1469598103934665603ULL;
  for (size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ULL;
  }
  return h;
}

// ---- little-endian writer / reader ----

void putU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void putU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void putF32(std::string* out, float f) {
  uint32_t v;
  std::memcpy(&v, &f, 4);
  putU32(out, v);
}
void putF64(std::string* out, double d) {
  uint64_t v;
  std::memcpy(&v, &d, 8);
  putU64(out, v);
}
void putDescriptor(std::string* out, const BriefDescriptor& d) {
  for (uint64_t w : d) putU64(out, w);
}

class Reader {
 public:
  Reader(const std::string& data, size_t end, std::string file)
      : data_(data), end_(end), file_(std::move(file)) {}
  size_t remaining() const { return end_ - pos_; }
  void need(size_t n, const std::string& what) const {
    if (n > remaining()) {
      throw MapIoError(file_ + ": truncated: " + what + " needs " + std::to_string(n) +
                       " bytes at offset " + std::to_string(pos_) + ", " +
                       std::to_string(remaining()) + " left");
    }
  }
  uint32_t u32() {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(byte()) << (8 * i);
    return v;
  }
  uint64_t u64() {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(byte()) << (8 * i);
    return v;
  }
  int32_t i32() {
    const uint32_t u = u32();
    int32_t v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  float f32() {
    const uint32_t u = u32();
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  double f64() {
    const uint64_t u = u64();
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }
  BriefDescriptor descriptor() {
    BriefDescriptor d;
    for (uint64_t& w : d) w = u64();
    return d;
  }
  const char* raw(size_t n) {
    const char* p = data_.data() + pos_;
    pos_ += n;
    return p;
  }

 private:
  unsigned char byte() { return static_cast<unsigned char>(data_[pos_++]); }
  const std::string& data_;
  size_t end_;
  std::string file_;
  size_t pos_ = 0;
};

// ---- text index ----

void putPose(std::ostream& os, const Eigen::Isometry3d& T) {
  const Eigen::Vector3d p = T.translation();
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  char buf[512];
  std::snprintf(buf, sizeof(buf), " %.17g %.17g %.17g %.17g %.17g %.17g %.17g", p.x(), p.y(), p.z(),
                q.w(), q.x(), q.y(), q.z());
  os << buf;
}

std::string indexLine(const MapKeyframe& kf) {
  std::ostringstream os;
  const PoseGraphKeyframe& p = kf.pose;
  os << p.index << ' ' << p.t_ns << ' ' << p.sequence;
  putPose(os, p.T_w_b_vio);
  putPose(os, p.T_w_b);
  if (p.loop) {
    os << ' ' << p.loop->old_index;
    putPose(os, p.loop->T_old_query);
    char buf[64];
    std::snprintf(buf, sizeof(buf), " %.17g", p.loop->relative_yaw_deg);
    os << buf;
  } else {
    os << " -1 0 0 0 1 0 0 0 0";
  }
  os << ' ' << kf.features.numWindow() << ' ' << kf.features.numFast();
  return os.str();
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  std::string tok;
  while (is >> tok) out.push_back(tok);
  return out;
}

struct FieldParser {
  const std::string& file;
  int line_no;
  const std::vector<std::string>& f;
  [[noreturn]] void fail(size_t i, const std::string& what) const {
    throw MapIoError(file + ":" + std::to_string(line_no) + ": field " + std::to_string(i + 1) +
                     " ('" + (i < f.size() ? f[i] : std::string()) + "'): " + what);
  }
  double d(size_t i) const {
    const char* s = f[i].c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v)) fail(i, "not a number");
    return v;
  }
  long long ll(size_t i) const {
    const char* s = f[i].c_str();
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE) fail(i, "not an integer");
    return v;
  }
  int i32(size_t i) const {
    const long long v = ll(i);
    if (v < INT32_MIN || v > INT32_MAX) fail(i, "out of range");
    return static_cast<int>(v);
  }
  Eigen::Isometry3d pose(size_t i) const {
    Eigen::Quaterniond q(d(i + 3), d(i + 4), d(i + 5), d(i + 6));
    const double n = q.norm();
    if (!(std::abs(n - 1.0) < 1e-6)) fail(i + 3, "quaternion not of unit norm");
    q.normalize();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = Eigen::Vector3d(d(i), d(i + 1), d(i + 2));
    return T;
  }
};

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MapIoError(path + ": cannot be opened");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw MapIoError(path + ": read error");
  return data;
}

void writeFileAtomically(const std::string& path, const std::string& data) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw MapIoError(tmp + ": cannot be written");
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    out.flush();
    if (!out) throw MapIoError(tmp + ": write error");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw MapIoError(path + ": cannot be replaced (" + ec.message() + ")");
}

}  // namespace

std::string mapIndexPath(const std::string& folder) {
  return (fs::path(folder) / "pose_graph.txt").string();
}
std::string mapFeaturesPath(const std::string& folder) {
  return (fs::path(folder) / "keyframes.bin").string();
}

MapFormat detectMapFormat(const std::string& folder) {
  std::error_code ec;
  if (!fs::is_regular_file(mapIndexPath(folder), ec)) return MapFormat::kNone;
  // The original's lines start with the keyframe index (" %d ..."); ours with a '#' line.
  std::ifstream in(mapIndexPath(folder));
  std::string line;
  std::getline(in, line);
  const size_t first = line.find_first_not_of(" \t");
  if (first != std::string::npos) {
    const char c = line[first];
    const char next = first + 1 < line.size() ? line[first + 1] : '\0';
    if (std::isdigit(static_cast<unsigned char>(c)) ||
        (c == '-' && std::isdigit(static_cast<unsigned char>(next)))) {
      return MapFormat::kOriginal;
    }
  }
  return fs::is_regular_file(mapFeaturesPath(folder), ec) ? MapFormat::kVins : MapFormat::kNone;
}

bool mapExists(const std::string& folder) { return detectMapFormat(folder) != MapFormat::kNone; }

void saveMap(const std::string& folder, const std::vector<MapKeyframe>& keyframes,
             uint64_t pattern_checksum) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw MapIoError(folder + ": cannot be created (" + ec.message() + ")");

  std::string bin(kMagic, sizeof(kMagic));
  putU32(&bin, kMapFormatVersion);
  putU64(&bin, pattern_checksum);
  putU32(&bin, static_cast<uint32_t>(keyframes.size()));
  std::ostringstream txt;
  txt << "# vins pose graph " << kMapFormatVersion << ' ' << keyframes.size() << "\n"
      << "# index t_ns sequence vio_p(x y z) vio_q(w x y z) p(x y z) q(w x y z) loop_index "
         "loop_p(x y z) loop_q(w x y z) loop_yaw_deg num_window num_fast\n";
  int last_index = INT32_MIN;
  std::map<int, bool> saved;
  for (const MapKeyframe& kf : keyframes) {
    const KeyframeFeatures& f = kf.features;
    const std::string who = "saveMap: keyframe " + std::to_string(kf.pose.index);
    if (!keyframes.empty() && &kf != &keyframes.front() && kf.pose.index <= last_index) {
      throw MapIoError(who + ": indices not increasing");
    }
    last_index = kf.pose.index;
    if (f.window_ids.size() != f.window_px.size() ||
        f.window_descriptors.size() != f.window_px.size() ||
        f.fast_descriptors.size() != f.fast_px.size()) {
      throw MapIoError(who + ": feature vectors of different lengths");
    }
    if (!kf.window_points_w.empty() && kf.window_points_w.size() != f.window_px.size()) {
      throw MapIoError(who + ": " + std::to_string(kf.window_points_w.size()) +
                       " window points for " + std::to_string(f.window_px.size()) +
                       " window features");
    }
    if (kf.pose.loop && saved.count(kf.pose.loop->old_index) == 0) {
      throw MapIoError(who + ": loop to keyframe " + std::to_string(kf.pose.loop->old_index) +
                       " which is not saved before it");
    }
    saved[kf.pose.index] = true;
    txt << indexLine(kf) << "\n";

    putU32(&bin, static_cast<uint32_t>(kf.pose.index));
    putU32(&bin, static_cast<uint32_t>(f.window_px.size()));
    putU32(&bin, static_cast<uint32_t>(f.fast_px.size()));
    putU32(&bin, static_cast<uint32_t>(kf.window_points_w.size()));
    for (size_t i = 0; i < f.window_px.size(); ++i) {
      putF32(&bin, f.window_px[i].x);
      putF32(&bin, f.window_px[i].y);
      putU32(&bin, static_cast<uint32_t>(f.window_ids[i]));
      putDescriptor(&bin, f.window_descriptors[i]);
    }
    for (size_t i = 0; i < f.fast_px.size(); ++i) {
      putF32(&bin, f.fast_px[i].x);
      putF32(&bin, f.fast_px[i].y);
      putDescriptor(&bin, f.fast_descriptors[i]);
    }
    for (const Eigen::Vector3d& X : kf.window_points_w) {
      putF64(&bin, X.x());
      putF64(&bin, X.y());
      putF64(&bin, X.z());
    }
  }
  putU64(&bin, fnv1a(bin.data(), bin.size()));
  writeFileAtomically(mapFeaturesPath(folder), bin);
  writeFileAtomically(mapIndexPath(folder), txt.str());
}

std::vector<MapKeyframe> loadMap(const std::string& folder, uint64_t pattern_checksum) {
  if (detectMapFormat(folder) == MapFormat::kOriginal) return loadOriginalMap(folder);
  const std::string txt_path = mapIndexPath(folder);
  const std::string bin_path = mapFeaturesPath(folder);
  std::error_code ec;
  if (!fs::is_regular_file(txt_path, ec)) throw MapIoError(txt_path + ": no such file");
  if (!fs::is_regular_file(bin_path, ec)) throw MapIoError(bin_path + ": no such file");

  // ---- the text index ----
  std::vector<MapKeyframe> out;
  std::vector<std::pair<long long, long long>> counts;  // (window, FAST) per line
  {
    std::istringstream in(readFile(txt_path));
    std::string line;
    int line_no = 0;
    size_t declared = 0;
    bool header = false;
    std::map<int, size_t> position;
    while (std::getline(in, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line_no == 1) {
        const std::vector<std::string> f = splitFields(line);
        if (f.size() != 6 || f[0] != "#" || f[1] != "vins" || f[2] != "pose" || f[3] != "graph") {
          throw MapIoError(txt_path +
                           ":1: not a vins pose graph (expected '# vins pose graph "
                           "<version> <count>')");
        }
        const FieldParser p{txt_path, 1, f};
        const long long version = p.ll(4);
        if (version != kMapFormatVersion) {
          throw MapIoError(txt_path + ":1: format version " + std::to_string(version) +
                           ", this build reads " + std::to_string(kMapFormatVersion));
        }
        const long long count = p.ll(5);
        if (count < 0) throw MapIoError(txt_path + ":1: negative keyframe count");
        declared = static_cast<size_t>(count);
        header = true;
        continue;
      }
      if (line.empty() || line[0] == '#') continue;
      const std::vector<std::string> f = splitFields(line);
      if (f.size() != static_cast<size_t>(kIndexFields)) {
        throw MapIoError(txt_path + ":" + std::to_string(line_no) + ": " +
                         std::to_string(f.size()) + " fields, expected " +
                         std::to_string(kIndexFields));
      }
      const FieldParser p{txt_path, line_no, f};
      MapKeyframe kf;
      kf.pose.index = p.i32(0);
      kf.pose.t_ns = p.ll(1);
      kf.pose.sequence = p.i32(2);
      if (kf.pose.sequence < 0) p.fail(2, "negative sequence");
      if (!out.empty() && kf.pose.index <= out.back().pose.index) {
        p.fail(0, "index not above the previous line's");
      }
      kf.pose.T_w_b_vio = p.pose(3);
      kf.pose.T_w_b = p.pose(10);
      const int loop_index = p.i32(17);
      if (loop_index >= 0) {
        if (position.count(loop_index) == 0) {
          p.fail(17, "loop to keyframe " + std::to_string(loop_index) + " not listed before");
        }
        LoopEdge e;
        e.old_index = loop_index;
        e.T_old_query = p.pose(18);
        e.relative_yaw_deg = p.d(25);
        kf.pose.loop = e;
      } else if (loop_index != -1) {
        p.fail(17, "loop index below -1");
      }
      counts.emplace_back(p.ll(26), p.ll(27));  // checked against the binary below
      position[kf.pose.index] = out.size();
      out.push_back(std::move(kf));
    }
    if (!header) throw MapIoError(txt_path + ": empty file");
    if (out.size() != declared) {
      throw MapIoError(txt_path + ": header says " + std::to_string(declared) + " keyframes, " +
                       std::to_string(out.size()) + " listed");
    }
  }
  // ---- the binary features ----
  const std::string data = readFile(bin_path);
  if (data.size() < kHeaderBytes + 8) {
    throw MapIoError(bin_path + ": truncated (" + std::to_string(data.size()) + " bytes)");
  }
  if (std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) {
    throw MapIoError(bin_path + ": not a vins keyframe file (bad magic)");
  }
  Reader r(data, data.size() - 8, bin_path);
  r.raw(sizeof(kMagic));
  const uint32_t version = r.u32();
  if (version != kMapFormatVersion) {
    throw MapIoError(bin_path + ": format version " + std::to_string(version) +
                     ", this build reads " + std::to_string(kMapFormatVersion));
  }
  const uint64_t stored_sum = [&] {
    Reader tail(data, data.size(), bin_path);
    tail.raw(data.size() - 8);
    return tail.u64();
  }();
  if (stored_sum != fnv1a(data.data(), data.size() - 8)) {
    throw MapIoError(bin_path + ": checksum mismatch (corrupt or truncated file)");
  }
  if (r.u64() != pattern_checksum) {
    throw MapIoError(bin_path + ": descriptors made with another BRIEF pattern");
  }
  const uint32_t n = r.u32();
  if (n != out.size()) {
    throw MapIoError(bin_path + ": " + std::to_string(n) + " keyframes, " + txt_path + " lists " +
                     std::to_string(out.size()));
  }
  for (size_t k = 0; k < out.size(); ++k) {
    MapKeyframe& kf = out[k];
    const std::string who = bin_path + ": keyframe " + std::to_string(kf.pose.index);
    r.need(16, "a keyframe record");
    const int32_t index = r.i32();
    const uint32_t nw = r.u32(), nf = r.u32(), np = r.u32();
    if (index != kf.pose.index) {
      throw MapIoError(bin_path + ": record " + std::to_string(k) + " is keyframe " +
                       std::to_string(index) + ", " + txt_path + " has " +
                       std::to_string(kf.pose.index));
    }
    if (static_cast<long long>(nw) != counts[k].first ||
        static_cast<long long>(nf) != counts[k].second) {
      throw MapIoError(who + ": " + std::to_string(nw) + " window / " + std::to_string(nf) +
                       " FAST points, " + txt_path + " (the index) says " +
                       std::to_string(counts[k].first) + " / " + std::to_string(counts[k].second));
    }
    if (np != 0 && np != nw) {
      throw MapIoError(who + ": " + std::to_string(np) + " points for " + std::to_string(nw) +
                       " window features");
    }
    const size_t bytes = static_cast<size_t>(nw) * kWindowRecordBytes +
                         static_cast<size_t>(nf) * kFastRecordBytes +
                         static_cast<size_t>(np) * kPointBytes;
    r.need(bytes, "keyframe " + std::to_string(index) + "'s features");
    KeyframeFeatures& f = kf.features;
    f.window_px.reserve(nw);
    f.window_ids.reserve(nw);
    f.window_descriptors.reserve(nw);
    for (uint32_t i = 0; i < nw; ++i) {
      const float u = r.f32(), v = r.f32();
      f.window_px.emplace_back(u, v);
      f.window_ids.push_back(r.i32());
      f.window_descriptors.push_back(r.descriptor());
    }
    f.fast_px.reserve(nf);
    f.fast_descriptors.reserve(nf);
    for (uint32_t i = 0; i < nf; ++i) {
      const float u = r.f32(), v = r.f32();
      f.fast_px.emplace_back(u, v);
      f.fast_descriptors.push_back(r.descriptor());
    }
    kf.window_points_w.reserve(np);
    for (uint32_t i = 0; i < np; ++i) {
      const double x = r.f64(), y = r.f64(), z = r.f64();
      kf.window_points_w.emplace_back(x, y, z);
    }
  }
  if (r.remaining() != 0) {
    throw MapIoError(bin_path + ": " + std::to_string(r.remaining()) +
                     " bytes after the last keyframe");
  }
  return out;
}

}  // namespace vins::pose_graph
