#pragma once
/// @file
/// @brief The config's `algorithm` key and the keys of single choices that override it.
///
/// `algorithm: improved` (the default when the key is absent) runs this package's algorithm;
/// `algorithm: original` turns every deviation from the original VINS-Mono's algorithm back to
/// the original's. Each deviation also has a key of its own (each module's params list them),
/// which, when present, wins over `algorithm`.

#include <initializer_list>
#include <string>

#include "vins/common/config_reader.h"

namespace vins {

enum class Algorithm { kImproved, kOriginal };

/// @brief "improved" or "original".
const char* algorithmName(Algorithm algorithm);

/// @brief The `algorithm` key of @p reader; kImproved when absent. Throws ConfigError on any
/// other value.
Algorithm readAlgorithm(const ConfigReader& reader);

/// @brief The string key @p key of @p reader, which must be one of @p choices (ConfigError
/// naming them otherwise); @p fallback when the key is absent.
std::string readChoice(const ConfigReader& reader, const std::string& key,
                       std::initializer_list<const char*> choices, const std::string& fallback);

/// @brief The flag @p key of @p reader (0 or 1) when present, else @p fallback.
bool readFlagOr(const ConfigReader& reader, const std::string& key, bool fallback);

}  // namespace vins
