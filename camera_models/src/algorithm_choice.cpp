#include "vins/common/algorithm_choice.h"

namespace vins {

const char* algorithmName(Algorithm algorithm) {
  return algorithm == Algorithm::kOriginal ? "original" : "improved";
}

Algorithm readAlgorithm(const ConfigReader& reader) {
  return readChoice(reader, "algorithm", {"improved", "original"}, "improved") == "original"
             ? Algorithm::kOriginal
             : Algorithm::kImproved;
}

std::string readChoice(const ConfigReader& reader, const std::string& key,
                       std::initializer_list<const char*> choices, const std::string& fallback) {
  if (!reader.has(key)) return fallback;
  const std::string value = reader.getString(key);
  std::string names;
  for (const char* choice : choices) {
    if (value == choice) return value;
    names += names.empty() ? "" : ", ";
    names += choice;
  }
  throw reader.error(key, "expected one of " + names + ", got '" + value + "'");
}

bool readFlagOr(const ConfigReader& reader, const std::string& key, bool fallback) {
  return reader.has(key) ? reader.getFlag(key) : fallback;
}

}  // namespace vins
