#pragma once
/// @file
/// @brief Range checks used by the parameter structs' validate(): one message format everywhere,
/// "key '<key>': expected <what>, got <value>".

#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>

#include "vins/common/config_reader.h"

namespace vins {

/// @brief Throws ConfigError naming @p key unless @p ok.
template <typename T>
void requireParam(bool ok, const std::string& key, const std::string& expected, const T& value) {
  if (ok) return;
  std::ostringstream os;
  os << "key '" << key << "': expected " << expected << ", got " << value;
  throw ConfigError(os.str());
}

/// @brief @p value must be finite and > 0.
inline void requirePositive(const std::string& key, double value) {
  requireParam(std::isfinite(value) && value > 0.0, key, "a finite number > 0", value);
}

/// @brief @p value must be finite and >= 0.
inline void requireNonNegative(const std::string& key, double value) {
  requireParam(std::isfinite(value) && value >= 0.0, key, "a finite number >= 0", value);
}

/// @brief @p lo <= @p value <= @p hi (and finite, for floating point).
template <typename T>
void requireInRange(const std::string& key, T value, T lo, T hi) {
  std::ostringstream expected;
  expected << "a value in [" << lo << ", " << hi << "]";
  bool ok = value >= lo && value <= hi;
  if constexpr (std::is_floating_point_v<T>) ok = ok && std::isfinite(value);
  requireParam(ok, key, expected.str(), value);
}

/// @brief Runs @p validate and prefixes any ConfigError with the file it was read from.
template <typename F>
void validateFromFile(const ConfigReader& reader, F&& validate) {
  try {
    validate();
  } catch (const ConfigError& e) {
    throw ConfigError(reader.path() + ": " + e.what());
  }
}

}  // namespace vins
