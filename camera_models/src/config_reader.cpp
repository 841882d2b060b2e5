#include "vins/common/config_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>

namespace vins {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> splitKey(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return parts;
}

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t subst = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, subst});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string typeName(const cv::FileNode& node) {
  if (node.isNone()) return "an empty value";
  if (node.isInt()) return "the integer " + std::to_string(static_cast<int>(node));
  if (node.isReal()) {
    std::ostringstream os;
    os << "the number " << static_cast<double>(node);
    return os.str();
  }
  if (node.isString()) return "the string '" + static_cast<std::string>(node) + "'";
  if (node.isSeq()) return "a sequence";
  if (node.isMap()) return "a map";
  return "a value of unknown type";
}

std::string formatNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

struct ConfigReader::Impl {
  cv::FileStorage storage;

  /// Walks the dotted key; on a missing component returns an empty node and fills @p missing_hint
  /// with a "did you mean" suggestion taken from the sibling keys.
  cv::FileNode find(const std::string& key, std::string* missing_hint) const {
    cv::FileNode node = storage.root();
    for (const std::string& part : splitKey(key)) {
      if (!node.isMap()) return cv::FileNode();
      cv::FileNode child = node[part];
      if (child.empty()) {
        if (missing_hint) {
          std::size_t best = 3;
          std::string best_key;
          for (const std::string& name : node.keys()) {
            const std::size_t d = editDistance(part, name);
            if (d < best) {
              best = d;
              best_key = name;
            }
          }
          if (!best_key.empty()) *missing_hint = " (the file has '" + best_key + "': misspelled?)";
        }
        return cv::FileNode();
      }
      node = child;
    }
    return node;
  }
};

ConfigReader::ConfigReader(const std::string& path) : impl_(std::make_unique<Impl>()), path_(path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw ConfigError(path + ": config file does not exist");
  if (fs::is_directory(path, ec)) throw ConfigError(path + ": is a folder, not a config file");
  std::ifstream probe(path);
  if (!probe) throw ConfigError(path + ": config file cannot be read (permissions?)");
  try {
    if (!impl_->storage.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML)) {
      throw ConfigError(path + ": cannot be parsed as an OpenCV YAML file");
    }
  } catch (const cv::Exception& e) {
    throw ConfigError(path + ": malformed YAML: " + e.msg);
  }
  if (!impl_->storage.root().isMap()) {
    throw ConfigError(path + ": the file is empty or its top level is not a map of keys");
  }
  directory_ = fs::absolute(fs::path(path)).parent_path().lexically_normal().string();
}

ConfigReader::~ConfigReader() = default;
ConfigReader::ConfigReader(ConfigReader&&) noexcept = default;
ConfigReader& ConfigReader::operator=(ConfigReader&&) noexcept = default;

ConfigError ConfigReader::error(const std::string& key, const std::string& what) const {
  return ConfigError(path_ + ": key '" + key + "': " + what);
}

bool ConfigReader::has(const std::string& key) const {
  const cv::FileNode node = impl_->find(key, nullptr);
  return !node.empty() && !node.isNone();
}

namespace {
cv::FileNode requireNode(const ConfigReader& reader, const cv::FileNode& node,
                         const std::string& key, const std::string& hint,
                         const std::string& expected) {
  if (node.empty() || node.isNone()) {
    throw reader.error(key, "missing; expected " + expected + hint);
  }
  return node;
}
}  // namespace

int ConfigReader::getInt(const std::string& key, int min_value, int max_value) const {
  std::string hint;
  const bool has_min = min_value != std::numeric_limits<int>::min();
  const bool has_max = max_value != std::numeric_limits<int>::max();
  std::string expected = "an integer";
  if (has_min && has_max) {
    expected += " in [" + std::to_string(min_value) + ", " + std::to_string(max_value) + "]";
  } else if (has_min) {
    expected += " >= " + std::to_string(min_value);
  } else if (has_max) {
    expected += " <= " + std::to_string(max_value);
  }
  const cv::FileNode node = requireNode(*this, impl_->find(key, &hint), key, hint, expected);
  if (!node.isInt()) throw error(key, "expected " + expected + ", got " + typeName(node));
  const int value = static_cast<int>(node);
  if (value < min_value || value > max_value) {
    throw error(key, "expected " + expected + ", got " + std::to_string(value));
  }
  return value;
}

double ConfigReader::getDouble(const std::string& key, double min_value, double max_value) const {
  std::string hint;
  const bool has_min = min_value != -std::numeric_limits<double>::max();
  const bool has_max = max_value != std::numeric_limits<double>::max();
  std::string expected = "a number";
  if (has_min && has_max) {
    expected += " in [" + formatNumber(min_value) + ", " + formatNumber(max_value) + "]";
  } else if (has_min) {
    expected += " >= " + formatNumber(min_value);
  } else if (has_max) {
    expected += " <= " + formatNumber(max_value);
  }
  const cv::FileNode node = requireNode(*this, impl_->find(key, &hint), key, hint, expected);
  if (!node.isInt() && !node.isReal()) {
    throw error(key, "expected " + expected + ", got " + typeName(node));
  }
  const double value = node.isInt() ? static_cast<double>(static_cast<int>(node))
                                    : static_cast<double>(node);
  if (!std::isfinite(value)) throw error(key, "expected a finite number, got " + formatNumber(value));
  if (value < min_value || value > max_value) {
    throw error(key, "expected " + expected + ", got " + formatNumber(value));
  }
  return value;
}

double ConfigReader::getPositiveDouble(const std::string& key) const {
  const double value = getDouble(key);
  if (!(value > 0.0)) throw error(key, "expected a number > 0, got " + formatNumber(value));
  return value;
}

bool ConfigReader::getFlag(const std::string& key) const {
  std::string hint;
  const cv::FileNode node =
      requireNode(*this, impl_->find(key, &hint), key, hint, "0 or 1");
  if (!node.isInt()) throw error(key, "expected 0 or 1, got " + typeName(node));
  const int value = static_cast<int>(node);
  if (value != 0 && value != 1) throw error(key, "expected 0 or 1, got " + std::to_string(value));
  return value == 1;
}

std::string ConfigReader::getString(const std::string& key, bool allow_empty) const {
  std::string hint;
  const cv::FileNode node = impl_->find(key, &hint);
  if (allow_empty && !node.empty() && node.isNone()) return std::string();
  requireNode(*this, node, key, hint, "a string");
  if (!node.isString()) throw error(key, "expected a string, got " + typeName(node));
  std::string value = static_cast<std::string>(node);
  if (value.empty() && !allow_empty) throw error(key, "expected a non-empty string");
  return value;
}

std::string ConfigReader::resolvePath(const std::string& path) const {
  fs::path p(path);
  const char* home = std::getenv("HOME");
  if (home != nullptr && (path == "~" || path.rfind("~/", 0) == 0)) {
    p = fs::path(home) / path.substr(path.size() > 1 ? 2 : 1);
  }
  if (p.is_relative()) p = fs::path(directory_) / p;
  return p.lexically_normal().string();
}

std::string ConfigReader::getPath(const std::string& key) const {
  return resolvePath(getString(key));
}

Eigen::MatrixXd ConfigReader::getMatrix(const std::string& key, int rows, int cols) const {
  std::string hint;
  const std::string shape = std::to_string(rows) + "x" + std::to_string(cols);
  const cv::FileNode node = requireNode(*this, impl_->find(key, &hint), key, hint,
                                        "a " + shape + " !!opencv-matrix");
  Eigen::MatrixXd out(rows, cols);
  std::vector<double> values;
  if (node.isMap()) {
    // cv::read allocates rows x cols before it looks at the data, so the shape is checked first
    // (a malformed `rows` made it ask for 48 GB: test/fuzz/regressions/fuzz_config/).
    const cv::FileNode n_rows = node["rows"], n_cols = node["cols"];
    if (!n_rows.isInt() || !n_cols.isInt()) {
      throw error(key, "expected a " + shape + " !!opencv-matrix (integer rows and cols)");
    }
    if (static_cast<int>(n_rows) != rows || static_cast<int>(n_cols) != cols) {
      throw error(key, "expected a " + shape + " matrix, got " +
                           std::to_string(static_cast<int>(n_rows)) + "x" +
                           std::to_string(static_cast<int>(n_cols)));
    }
    cv::Mat m;
    try {
      node >> m;
    } catch (const cv::Exception& e) {
      throw error(key, "expected a " + shape + " !!opencv-matrix: " + e.msg);
    }
    if (m.empty()) throw error(key, "expected a " + shape + " !!opencv-matrix (rows, cols, dt, data)");
    if (m.rows != rows || m.cols != cols || m.channels() != 1) {
      throw error(key, "expected a " + shape + " matrix, got " + std::to_string(m.rows) + "x" +
                           std::to_string(m.cols));
    }
    m.convertTo(m, CV_64F);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) values.push_back(m.at<double>(r, c));
  } else if (node.isSeq()) {
    for (const cv::FileNode& item : node) {
      if (!item.isInt() && !item.isReal()) {
        throw error(key, "expected numbers in the sequence, got " + typeName(item));
      }
      values.push_back(static_cast<double>(item));
    }
    if (static_cast<int>(values.size()) != rows * cols) {
      throw error(key, "expected " + std::to_string(rows * cols) + " numbers (" + shape + "), got " +
                           std::to_string(values.size()));
    }
  } else {
    throw error(key, "expected a " + shape + " !!opencv-matrix, got " + typeName(node));
  }
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double v = values[static_cast<std::size_t>(r * cols + c)];
      if (!std::isfinite(v)) throw error(key, "matrix holds a non-finite value");
      out(r, c) = v;
    }
  }
  return out;
}

}  // namespace vins
