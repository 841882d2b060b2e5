#pragma once
/// @file
/// @brief Per-process temporary paths: ctest runs the cases of one suite as parallel processes,
/// so a fixed /tmp name would be shared (and deleted) by two of them at once.

#include <unistd.h>

#include <filesystem>
#include <string>

namespace vins_test {

/// @brief <temp dir>/<name>_<pid>.
inline std::filesystem::path uniqueTempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
}

}  // namespace vins_test
