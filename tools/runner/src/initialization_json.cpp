#include "vins/runner/initialization_json.h"

#include <cstdio>
#include <iomanip>
#include <sstream>

namespace vins::runner {

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

template <typename Vec>
void writeVector(std::ostream& o, const Vec& v) {
  o << "[";
  for (int i = 0; i < static_cast<int>(v.size()); ++i) o << (i ? ", " : "") << v(i);
  o << "]";
}

void writeWindow(std::ostream& o, const std::vector<estimator::NavState>& window) {
  o << "[";
  for (std::size_t i = 0; i < window.size(); ++i) {
    const estimator::NavState& s = window[i];
    const Eigen::Quaterniond q = s.q_w_b.normalized();
    o << (i ? ",\n      " : "\n      ") << "{\"t_ns\": " << s.t_ns << ", \"p\": ";
    writeVector(o, s.p_w_b);
    o << ", \"q_wxyz\": [" << q.w() << ", " << q.x() << ", " << q.y() << ", " << q.z()
      << "], \"v\": ";
    writeVector(o, s.v_w);
    o << ", \"ba\": ";
    writeVector(o, s.ba);
    o << ", \"bg\": ";
    writeVector(o, s.bg);
    o << "}";
  }
  o << "]";
}

void writeReport(std::ostream& o, const estimator::InitializationReport& r) {
  o << "    {\n      \"index\": " << r.index << ",\n      \"t_ns\": " << r.t_ns
    << ",\n      \"initializing_since_ns\": " << r.initializing_since_ns
    << ",\n      \"first_frame_ns\": " << r.first_frame_ns
    << ",\n      \"external\": " << (r.external ? "true" : "false")
    << ",\n      \"tries\": " << r.tries << ",\n      \"rejection_counts\": {";
  bool first = true;
  for (const auto& [reason, count] : r.rejection_counts) {
    o << (first ? "" : ", ") << quoted(estimator::initRejectionName(reason)) << ": " << count;
    first = false;
  }
  o << "},\n      \"rejections\": [";
  for (std::size_t i = 0; i < r.rejections.size(); ++i) {
    const auto& rej = r.rejections[i];
    o << (i ? ",\n        " : "\n        ") << "{\"t_ns\": " << rej.t_ns
      << ", \"reason\": " << quoted(estimator::initRejectionName(rej.reason))
      << ", \"detail\": " << quoted(rej.detail) << "}";
  }
  o << "],\n      \"scale\": " << r.scale << ",\n      \"scale_linear\": " << r.scale_linear
    << ",\n      \"gravity_norm_linear\": " << r.gravity_norm_linear
    << ",\n      \"imu_excitation\": " << r.imu_excitation
    << ",\n      \"scale_rel_std\": " << r.scale_rel_std
    << ",\n      \"first_solve_max_imu_chi2\": " << r.first_solve_max_imu_chi2 << ",\n      \"bg\": ";
  writeVector(o, r.bg);
  o << ",\n      \"sfm_reference_frame\": " << r.sfm_reference_frame
    << ",\n      \"alignment_frames\": " << r.alignment_frames << ",\n      \"R_b_c\": [";
  for (int i = 0; i < 9; ++i) o << (i ? ", " : "") << r.R_b_c(i / 3, i % 3);
  o << "],\n      \"p_b_c\": ";
  writeVector(o, r.p_b_c);
  o << ",\n      \"td_s\": " << r.td_s << ",\n      \"aligned\": ";
  writeWindow(o, r.aligned);
  o << ",\n      \"optimized\": ";
  writeWindow(o, r.optimized);
  o << "\n    }";
}

}  // namespace

std::string initializationJson(const std::vector<estimator::InitializationReport>& reports) {
  std::ostringstream o;
  o << std::setprecision(17);
  o << "{\n  \"format\": \"vins-initialization-1\",\n  \"initializations\": [";
  for (std::size_t i = 0; i < reports.size(); ++i) {
    o << (i ? ",\n" : "\n");
    writeReport(o, reports[i]);
  }
  o << (reports.empty() ? "]\n}\n" : "\n  ]\n}\n");
  return o.str();
}

}  // namespace vins::runner
