#include "vins/pose_graph/vocabulary_setup.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace vins::pose_graph {

namespace fs = std::filesystem;

namespace {

bool isVinsVocabulary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, sizeof(magic));
  return in.gcount() == static_cast<std::streamsize>(sizeof(magic)) &&
         std::memcmp(magic, "VINSVOC\0", sizeof(magic)) == 0;
}

}  // namespace

std::string VocabularySetup::describe() const {
  std::ostringstream os;
  os << "vocabulary " << vocabulary_path << " ("
     << (vocabulary && vocabulary->format() == VocabularyFormat::kOriginal ? "the original's format"
                                                                           : "vins format")
     << ", " << (vocabulary ? vocabulary->numWords() : 0) << " words), BRIEF pattern "
     << (pattern_path.empty() ? std::string("built-in") : pattern_path);
  return os.str();
}

std::string resolveVocabularyPath(const PoseGraphParams& params, const std::string& override_path,
                                  const std::vector<std::string>& default_paths) {
  if (!override_path.empty()) return override_path;
  if (!params.vocabulary_file.empty()) return params.vocabulary_file;
  std::error_code ec;
  std::string looked;
  for (const std::string& p : default_paths) {
    if (p.empty()) continue;
    if (fs::is_regular_file(p, ec)) return p;
    looked += (looked.empty() ? "" : ", ") + p;
  }
  throw VocabularyError("no vocabulary file: set vocabulary_file in " + params.config_file +
                        " (looked for " + (looked.empty() ? std::string("none") : looked) + ")");
}

VocabularySetup loadVocabularySetup(const PoseGraphParams& params,
                                    const std::string& override_path,
                                    const std::vector<std::string>& default_paths) {
  VocabularySetup setup;
  setup.vocabulary_path = resolveVocabularyPath(params, override_path, default_paths);
  std::error_code ec;
  if (!fs::is_regular_file(setup.vocabulary_path, ec)) {
    throw VocabularyError("vocabulary file " + setup.vocabulary_path + ": does not exist");
  }
  if (!params.brief_pattern_file.empty()) {
    setup.pattern_path = params.brief_pattern_file;
  } else if (!isVinsVocabulary(setup.vocabulary_path)) {
    const fs::path beside = fs::path(setup.vocabulary_path).parent_path() / "brief_pattern.yml";
    if (!fs::is_regular_file(beside, ec)) {
      throw VocabularyError("vocabulary file " + setup.vocabulary_path +
                            ": not a vins vocabulary, so the original's, whose words need the "
                            "original's BRIEF pattern: none at " +
                            beside.string() + "; set brief_pattern_file");
    }
    setup.pattern_path = beside.string();
  }
  std::shared_ptr<const BriefPattern> pattern;
  if (!setup.pattern_path.empty()) {
    pattern = std::make_shared<const BriefPattern>(loadBriefPattern(setup.pattern_path));
  }
  setup.vocabulary =
      std::make_shared<const Vocabulary>(Vocabulary::load(setup.vocabulary_path, pattern));
  return setup;
}

}  // namespace vins::pose_graph
