#pragma once
/// @file
/// @brief Strict reader for VINS-Mono style configuration files (OpenCV FileStorage YAML).
///
/// Every getter names the key and the file in its error, checks the type (an integer key given
/// "150.5" or a number given as a quoted string is an error) and, where asked, the range. Nothing
/// is ever silently read as zero, which is what cv::FileNode's conversion operators do.

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace vins {

/// @brief A configuration problem: the message names the file, the key and what was expected.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief Read-only view of one YAML configuration file.
///
/// Keys address nested maps with dots: "projection_parameters.fx".
class ConfigReader {
 public:
  /// @brief Opens and parses @p path; throws ConfigError if it is missing, unreadable or malformed.
  explicit ConfigReader(const std::string& path);
  ~ConfigReader();
  ConfigReader(ConfigReader&&) noexcept;
  ConfigReader& operator=(ConfigReader&&) noexcept;
  ConfigReader(const ConfigReader&) = delete;
  ConfigReader& operator=(const ConfigReader&) = delete;

  /// @brief The file as given.
  const std::string& path() const { return path_; }
  /// @brief The absolute folder holding the file: relative paths in it are resolved against this.
  const std::string& directory() const { return directory_; }

  /// @brief True when @p key exists (and is not an empty value).
  bool has(const std::string& key) const;

  /// @brief An integer in [min_value, max_value].
  int getInt(const std::string& key, int min_value = std::numeric_limits<int>::min(),
             int max_value = std::numeric_limits<int>::max()) const;
  /// @brief A finite real number (an integer literal is accepted) in [min_value, max_value].
  double getDouble(const std::string& key, double min_value = -std::numeric_limits<double>::max(),
                   double max_value = std::numeric_limits<double>::max()) const;
  /// @brief A finite real number strictly greater than zero.
  double getPositiveDouble(const std::string& key) const;
  /// @brief A 0/1 switch, as VINS-Mono writes its flags.
  bool getFlag(const std::string& key) const;
  /// @brief A string (must be present; may not be empty unless @p allow_empty).
  std::string getString(const std::string& key, bool allow_empty = false) const;
  /// @brief A path, resolved against directory() when relative, lexically normalized.
  std::string getPath(const std::string& key) const;
  /// @brief A rows x cols matrix written as `!!opencv-matrix` or as a flat sequence of numbers.
  Eigen::MatrixXd getMatrix(const std::string& key, int rows, int cols) const;

  /// @brief Expands a leading "~/" to $HOME, then resolves @p path against directory() when it
  /// is relative.
  std::string resolvePath(const std::string& path) const;

  /// @brief An error about @p key: "<file>: key '<key>': <what>".
  ConfigError error(const std::string& key, const std::string& what) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  std::string directory_;
};

}  // namespace vins
